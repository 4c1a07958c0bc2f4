#pragma once
// Pinning: a lateral load pressing the casing's hull (in Oct 2019 the InSight team pressed the mole
// sideways with the robotic arm's scoop to add normal load on the hull, ../shared/reference/literature.md
// 1b).  The casing, whose motion along its axis the mole prescribes (mole_coupler.hpp), gets ONE extra
// degree of freedom, its lateral position x:
//   m_tot x'' = F_L + F_bed,x,
// m_tot = hammer + casing + suppressor slice masses (the inner bodies are guided by the casing and move
// sideways with it), F_L = f x mole.lateral_load along +x (f the slice fraction, as for the tether
// force), F_bed,x the grains' step-averaged force on the casing.  The hull is then pressed against the
// grains on its +x side, and the DEM's own hull friction (mole.hull_mu) resists the axial motion there.
// The casing's ROTATION stays fixed (angle 0, omega 0): the scoop presses a mole held upright, so the
// load's height along the casing (mole.lateral_load_height) sets no moment and is informational; a free
// tilt (InSight's mole precessed about a point midway along its hull) would need the angle as a third
// degree of freedom and the contact moments, which this model leaves out.
// Integration, semi-implicit (symplectic) Euler with the bed's dt in the coupling's staggered order: the
// bed moves the casing over step k at v_k (x_{k+1} = x_k + v_k dt, the bed's own prescribed motion) and
// returns F_bed,x averaged over that motion; then v_{k+1} = v_k + dt (F_L + F_bed,x) / m_tot.  It is
// stable while dt sqrt(K / m_tot) < 2, K the hull contacts' stiffness (k_factor k per contact:
// 10 contacts of 1.5e5 N/m on 0.3 kg give 0.045 at dt = 20 us).  The state (x, v_x) lives in the bed's
// pose of the casing, so checkpoints carry it.
// The scoop as a position-controlled arm (mole.lateral_load_stiffness k_s > 0).  The arm does not push
// with a constant force wherever the mole goes: it is commanded to a position and presses with its own
// compliance.  It is set so that it presses with F_L when the hull touches the +x wall of the hole,
// i.e. when the casing has moved the clearance c beside the hull (x_wall = x_0 + c):
//   F_scoop(x) = max(0, F_L - k_s (x - x_wall)),
// so a mole that gives way into the wall unloads the scoop (contact lost after F_L / k_s), and one pushed
// back towards the scoop meets a growing force.  The mole is held between the scoop and the wall, as on
// Mars in Oct 2019, instead of ploughing sideways through the bed under a force that follows it
// (k_s = 0: that constant load, F_scoop = F_L).  The displacement x - x_wall is taken through the
// periodic sides (width > 0).  Stability of the symplectic step adds k_s: dt sqrt((K + k_s) / m_tot) < 2.
// The scoop's own contact: Coulomb friction at the scoop along the axis, -mu_s F_L sign(v_c),
// regularised as the tether drag (granular/effect_tether_drag.hpp): -mu_s F_L tanh(v_c / v_reg),
// continuous through rest; its near-rest damping rate dt mu_s F_L / (m_c v_reg) must stay below 2
// (checked by the hammering run).
#include <algorithm>

#include "granular/effect_tether_drag.hpp"
#include "granular/forces.hpp"

namespace molesim::coupling {

struct LateralLoad {
  double force = 0.0;   // N (slice), F_L along +x; 0: off (the casing's x is held, as without pinning)
  double mass = 0.0;    // kg (slice), m_tot
  double mu = 0.0;      // friction coefficient at the scoop's contact
  double v_reg = 1e-3;  // m/s, smoothing speed of the scoop's friction
  double stiffness = 0.0;  // N/m (slice), k_s of the arm; 0: a constant load F_L wherever the casing is
  double x_wall = 0.0;     // m, the casing's x where the hull touches the hole's +x wall (x_0 + clearance)
  double width = 0.0;      // m, the bed's periodic width (x - x_wall taken through it); 0: not periodic
  bool on() const { return force > 0.0; }
  // F_scoop(x) = max(0, F_L - k_s (x - x_wall)) along +x; F_L when k_s = 0
  double load_at(double x) const {
    if (stiffness <= 0.0) return force;
    const double d = width > 0.0 ? granular::wrap_dx(x - x_wall, width) : x - x_wall;
    return std::max(0.0, force - stiffness * d);
  }
  // v_{k+1} = v_k + dt (F_scoop(x_{k+1}) + F_bed,x) / m_tot
  double velocity_after(double vx, double x, double f_bed_x, double dt) const { return vx + dt * (load_at(x) + f_bed_x) / mass; }
  // The scoop's friction on the casing along +z (N, slice) at casing velocity v_c (+z: into the ground),
  // under the scoop's present load (N, slice).
  double scoop_friction(double v_c, double load) const { return -granular::tether_drag_magnitude(mu * load, v_reg, v_c); }
};

}  // namespace molesim::coupling
