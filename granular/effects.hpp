#pragma once
// Switchable physics "effects" (LAMMPS-style units selected by name in the scenario file under
// [effects.<name>]).  Each is off by default, as in the reference paper, and tested on its own
// (tests/granular/test_effects.cpp).  The sim-to-real diagnosis switches them on one at a time.
// Effects that live outside the granular contact law: reflecting_bottom (BottomWall::kind and
// k_factor), hull_friction (Body::edge_mu / circle_mu), tether_drag (Body::drag_force) and
// hammer_restitution (mole::MoleParams::e_hammer), all set in scenarios/setup.cpp.
// Equations: docs/physics.md, section "Effects".

namespace molesim::granular {

// Eq. 8 with the rotational relative velocity of Eq. 2: discs get an angle and angular velocity,
// the contact velocity includes omega x r, and tangential forces exert torques T = r x F_t.
// Off in the paper ("we neglect the equation of rotational motion", Sec. 3.2).
struct RotationEffect {
  bool enabled = false;
  double inertia_factor = 0.5;  // I = inertia_factor * m * r^2 (0.5: uniform disc)
};

// Rolling resistance (granular/effect_rolling.hpp): a torque of magnitude
// M_r = r_eff * min(mu_r F_n, m_r eta_t r_eff |w_rel|) opposing the relative rolling w_rel = w_i - w_j
// (r_eff = r_i r_j / (r_i + r_j); for the bottom wall r_eff = r_i, w_rel = w_i).  The viscous branch
// is Eq. 4's own regularisation, so a disc at rest does not chatter.  Needs rotation (switched on
// by the Simulation when this is on).
struct RollingResistanceEffect {
  bool enabled = false;
  double mu_r = 0.1;
};

// Hertzian normal spring (granular/effect_hertz.hpp): k*delta of Eq. 3 becomes
// k d_ref (delta/d_ref)^n, d_ref = ref_overlap * min(r_i, r_j) (the disc radius at the wall), so the
// two laws agree at delta = d_ref.  Grain-grain and grain-standard-wall contacts; the penetrator
// contact (k scaled by Body::k_factor, a numerical rigid-body law) stays Hookean.
struct HertzEffect {
  bool enabled = false;
  double exponent = 1.5;
  double ref_overlap = 0.02;
};

// Cohesion (granular/effect_cohesion.hpp): a constant attraction `force` between two discs while
// they touch and while their gap is below range * min(r_i, r_j).  Eq. 4's Coulomb cap uses the
// repulsive part of the normal force only (mu * F_rep = mu * (F_net + F_c)): the bond presses the
// contact.  Grain-grain only (no adhesion to walls or bodies).
struct CohesionEffect {
  bool enabled = false;
  double force = 0.0;  // N (scenario: bond_number * mean disc weight)
  double range = 0.05; // fraction of the smaller radius
};

// Overburden (Simulation::refresh_surface_load): a line load (N/m) on the free surface.  The box is
// cut into columns one large-disc diameter wide; the highest disc of each column carries
// load * column width, downwards.  The surface discs are found again at every neighbour-list rebuild.
struct OverburdenEffect {
  bool enabled = false;
  double load = 0.0;  // N/m
};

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
