#pragma once
// Hertz effect: the spring of Eq. 3 as F_s = k d_ref (delta/d_ref)^n (n = 1.5: Hertz's law for
// elastic spheres; n = 1 is Hooke's k delta).  The damping term of Eq. 3 is unchanged.
// d_ref = ref_overlap * min(r_i, r_j) (the disc radius at the wall), so the two laws agree at
// delta = d_ref.  Grain-grain and grain-standard-wall contacts; the penetrator contact (k scaled by
// Body::k_factor, a numerical rigid-body law) stays Hookean.
// Hook: the effect branch (Fx) of the pair kernel and the standard bottom wall (granular/forces.cpp),
// the frozen wall preload (Simulation::freeze_wall_preload) and the time-step check (tangent
// stiffness).  Energy: hertz_energy, in elastic_energy.  Scenario side: scenarios/effects/hertz.cpp.
#include <cmath>

#include "granular/contact_law.hpp"

namespace molesim::granular {

struct HertzEffect {
  bool enabled = false;
  double exponent = 1.5;
  double ref_overlap = 0.02;
};

inline double hertz_spring(double k, double delta, double d_ref, double n) {
  const double x = delta / d_ref;
  return k * d_ref * (n == 1.5 ? x * std::sqrt(x) : std::pow(x, n));
}

// Eq. 3 with the Hertz spring: F_n = k d_ref (delta/d_ref)^n + m_r eta_n v_n theta(v_n).
inline double normal_force_hertz(const ContactLaw& c, const HertzEffect& h, double k, double m_r, double delta,
                                 double v_n, double r_min) {
  const double damp = (c.phase == DampingPhase::Always || v_n > 0.0) ? m_r * c.eta_n * v_n : 0.0;
  return hertz_spring(k, delta, h.ref_overlap * r_min, h.exponent) + damp;
}

// Elastic energy of the Hertz spring: k d_ref^(1-n) delta^(n+1) / (n+1).
inline double hertz_energy(double k, double delta, double d_ref, double n) {
  return hertz_spring(k, delta, d_ref, n) * delta / (n + 1.0);
}

// Tangent stiffness n k (delta/d_ref)^(n-1) (for the time-step check).
inline double hertz_stiffness(double k, double delta, double d_ref, double n) {
  return n * k * std::pow(delta / d_ref, n - 1.0);
}

}  // namespace molesim::granular
