#pragma once
// Time-step check (paper Eq. 9 and each integrator's stability limit) over the stiffest contact
// present: grain-grain (smallest pair), grain-wall, or tip-grain (k scaled by Body::k_factor, 100x).
#include <string>
#include <vector>

#include "granular/model.hpp"

namespace molesim::granular {

enum class Integrator { RK4, Verlet };

struct TimeStepLimits {
  std::string contact;     // which contact is the stiffest
  double k = 0.0, m_r = 0.0;
  double t_contact_eq9 = 0.0;  // Eq. 9: t_c = pi / sqrt(k/m_r + eta_n^2)
  double dt_max_rk4 = 0.0;     // largest dt with spectral radius <= 1, loading and unloading phases
  double dt_max_verlet = 0.0;
};

TimeStepLimits time_step_limits(const BedModel& model, const std::vector<Species>& species,
                                const std::vector<Body>& bodies);
// Throws std::invalid_argument naming the limit if dt is not below t_c (Eq. 9) or is unstable.
void check_time_step(Integrator integ, double dt, const TimeStepLimits& lim);
// Spectral radius of one step of the integrator for x'' = -w2 x - c x' (exposed for tests).
double amplification(Integrator integ, double h, double w2, double c);

}  // namespace molesim::granular
