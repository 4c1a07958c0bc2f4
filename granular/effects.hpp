#pragma once
// Switchable physics "effects" (LAMMPS-style units selected by name in the scenario file under
// [effects.<name>]).  Each is off by default, as in the reference paper, and tested on its own.
// The sim-to-real diagnosis switches them on one at a time.

namespace molesim::granular {

// Eq. 8 with the rotational relative velocity of Eq. 2: discs get an angle and angular velocity,
// the contact velocity includes omega x r, and tangential forces exert torques T = r x F_t.
// Off in the paper ("we neglect the equation of rotational motion", Sec. 3.2).
struct RotationEffect {
  bool enabled = false;
  double inertia_factor = 0.5;  // I = inertia_factor * m * r^2 (0.5: uniform disc)
};

struct Effects {
  RotationEffect rotation;
};

}  // namespace molesim::granular
