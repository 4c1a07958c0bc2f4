#pragma once
// Rolling-resistance effect: a torque opposing the relative rolling of two touching discs, a proxy
// for the shape (angularity) of real grains that round discs lack.
//   M_r = r_eff * min(mu_r F_n, m_r eta_t r_eff |w_rel|),  directed against w_rel = w_i - w_j,
//   r_eff = r_i r_j / (r_i + r_j)   (contact with the bottom wall: r_eff = r_i, w_rel = w_i).
// mu_r r_eff F_n is the classical constant-torque model (type A of Ai et al. 2011); the viscous branch
// with Eq. 4's eta_t regularises it at w_rel -> 0 the way Eq. 4 regularises Coulomb friction (no
// chatter of a disc at rest).  The torque on i is +M (returned, signed), on j -M: no net force, the
// pair's angular momentum about the contact changes only by these internal couples.
// Needs rotation (switched on by the Simulation when this is on).  Not applied at penetrator contacts.
// Hook: the effect branch (Fx) of the pair kernel and the bottom wall (granular/forces.cpp).  Energy:
// none (dissipative).  Scenario side: scenarios/effects/rolling_resistance.cpp.
#include <algorithm>
#include <cmath>

namespace molesim::granular {

struct RollingResistanceEffect {
  bool enabled = false;
  double mu_r = 0.1;
};

inline double rolling_torque(double mu_r, double eta_t, double m_r, double r_eff, double f_n, double w_rel) {
  const double cap = mu_r * std::max(f_n, 0.0);
  const double visc = m_r * eta_t * r_eff * std::abs(w_rel);
  const double mag = r_eff * std::min(cap, visc);
  return w_rel > 0.0 ? -mag : (w_rel < 0.0 ? mag : 0.0);
}

}  // namespace molesim::granular
