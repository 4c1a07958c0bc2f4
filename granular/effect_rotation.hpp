#pragma once
// Rotation effect: Eq. 8 with the rotational relative velocity of Eq. 2.  Discs get an angle and an
// angular velocity, the contact velocity includes omega x r (slip v_t += w_i r_i + w_j r_j between two
// discs, + w r at the bottom wall and at a body), and tangential forces exert torques T = r x F_t.
// Off in the paper ("we neglect the equation of rotational motion", Sec. 3.2).
// Hook: the Rot template parameter of the pair kernel (granular/forces.cpp) and the rot switch of the
// wall/body contacts and of the integrators (granular/simulation.cpp): with rotation off the loop
// carries no per-pair test and no torque traffic.  Energy: the rotational kinetic energy
// I w^2 / 2 in Simulation::kinetic_energy.  Scenario side: scenarios/effects/rotation.cpp.
namespace molesim::granular {

struct RotationEffect {
  bool enabled = false;
  double inertia_factor = 0.5;  // I = inertia_factor * m * r^2 (0.5: uniform disc)
};

}  // namespace molesim::granular
