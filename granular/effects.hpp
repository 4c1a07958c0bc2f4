#pragma once
// The bed's switchable physics "effects" (LAMMPS-style units selected by name in the scenario file
// under [effects.<name>]).  Each is off by default, as in the reference paper, and lives in its own
// unit granular/effect_<name>.hpp (parameters, inline hook into the kernel, energy term); its scenario
// side (keys, translation, whether it changes the bed's equilibrium) is scenarios/effects/<name>.cpp,
// listed in scenarios/effects/registry.cpp.  Effects outside this struct: tether_drag (Body::drag_force,
// granular/effect_tether_drag.hpp), hull_friction (Body::edge_mu / circle_mu), reflecting_bottom
// (BottomWall::kind and k_factor) and hammer_restitution (mole/effect_hammer_restitution.hpp).
// Equations: docs/physics.md, section "Effects".
#include "granular/effect_cohesion.hpp"
#include "granular/effect_hertz.hpp"
#include "granular/effect_overburden.hpp"
#include "granular/effect_rolling_resistance.hpp"
#include "granular/effect_rotation.hpp"

namespace molesim::granular {

struct Effects {
  RotationEffect rotation;
  RollingResistanceEffect rolling;
  HertzEffect hertz;
  CohesionEffect cohesion;
  OverburdenEffect overburden;
  // Largest distance beyond contact at which any effect acts (cohesion), for the neighbour list.
  double reach(double r_max) const { return cohesion.enabled ? cohesion.range * r_max : 0.0; }
};

}  // namespace molesim::granular
