#include "granular/timestep.hpp"

#include "granular/effect_hertz.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace molesim::granular {

double amplification(Integrator integ, double h, double w2, double c) {
  Eigen::Matrix2d A;
  if (integ == Integrator::RK4) {
    Eigen::Matrix2d J;
    J << 0.0, 1.0, -w2, -c;
    const Eigen::Matrix2d Z = h * J;
    const Eigen::Matrix2d Z2 = Z * Z;
    A = Eigen::Matrix2d::Identity() + Z + Z2 / 2.0 + Z2 * Z / 6.0 + Z2 * Z2 / 24.0;
  } else {
    // Leapfrog on (x_{n+1}, v_{n+1/2}) with the force evaluated at (x_{n+1}, v_{n+1/2}):
    // v' = (1 - h c) v - h w2 x ;  x' = x + h v'
    A << 1.0 - h * h * w2, h * (1.0 - h * c), -h * w2, 1.0 - h * c;
  }
  const auto ev = A.eigenvalues();
  return std::max(std::abs(ev(0)), std::abs(ev(1)));
}

namespace {
double stable_limit(Integrator integ, double w2, double eta) {
  // both phases of Eq. 3: damped loading (c = eta) and undamped unloading (c = 0)
  auto ok = [&](double h) {
    return amplification(integ, h, w2, eta) <= 1.0 + 1e-12 && amplification(integ, h, w2, 0.0) <= 1.0 + 1e-12;
  };
  double lo = 0.0, hi = 10.0 / std::sqrt(w2);
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? lo : hi) = mid;
  }
  return lo;
}
}  // namespace

TimeStepLimits time_step_limits(const BedModel& model, const std::vector<Species>& species,
                                const std::vector<Body>& bodies) {
  double m_min = 1e300;
  for (const auto& s : species) m_min = std::min(m_min, s.mass);
  struct Cand { std::string name; double k, mr; };
  std::vector<Cand> cands;
  cands.push_back({"grain-grain", model.grain.k, 0.5 * m_min});
  cands.push_back({"grain-wall", model.grain.k * (model.bottom.kind == BottomKind::Standard ? model.bottom.k_factor : 1.0), m_min});
  if (model.effects.hertz.enabled) {
    // Hertz stiffens with the overlap: its tangent stiffness at an overlap of 10% of the radius
    // (beyond anything a grain contact reaches here) stands for the grain contacts' stiffest state.
    const HertzEffect& h = model.effects.hertz;
    const double kt = hertz_stiffness(model.grain.k, 0.1, h.ref_overlap, h.exponent);
    cands.push_back({"grain-grain (Hertz at 10% overlap)", kt, 0.5 * m_min});
    cands.push_back({"grain-wall (Hertz at 10% overlap)", kt * model.bottom.k_factor, m_min});
  }
  if (model.grain.spring()) {
    // the tangential spring k_t = kt_factor k; with free spins a disc's contact point moves against it
    // with the effective mass m_r / (1 + m_r r^2 / I_i + m_r r^2 / I_j) = m_r / 3 for two equal solid
    // discs (I = m r^2 / 2), i.e. a 3x stiffer oscillator
    const double rot = model.effects.rotation.enabled ? 3.0 : 1.0;
    cands.push_back({"grain-grain tangential spring", rot * model.grain.kt_factor * model.grain.k, 0.5 * m_min});
  }
  if (model.bottom.kind == BottomKind::Absorbing)  // beyond the backstop, Eq. 10's k_w and the backstop's k act together
    cands.push_back({"grain-absorbing wall", model.bottom.k_absorb + model.grain.k, m_min});
  for (const auto& b : bodies) {
    const double mb = b.motion == BodyMotion::Prescribed ? 1e300 : b.mass;
    cands.push_back({"body '" + b.name + "'-grain", b.k_factor * model.grain.k, 1.0 / (1.0 / m_min + 1.0 / mb)});
  }
  const Cand* worst = &cands[0];
  for (const auto& c : cands)
    if (c.k / c.mr > worst->k / worst->mr) worst = &c;
  TimeStepLimits lim;
  lim.contact = worst->name;
  lim.k = worst->k;
  lim.m_r = worst->mr;
  const double w2 = worst->k / worst->mr;
  const double eta = model.grain.eta_n;
  lim.t_contact_eq9 = std::numbers::pi / std::sqrt(w2 + eta * eta);
  lim.dt_max_rk4 = stable_limit(Integrator::RK4, w2, eta);
  lim.dt_max_verlet = stable_limit(Integrator::Verlet, w2, eta);
  return lim;
}

void check_time_step(Integrator integ, double dt, const TimeStepLimits& lim) {
  const double stab = integ == Integrator::RK4 ? lim.dt_max_rk4 : lim.dt_max_verlet;
  const char* iname = integ == Integrator::RK4 ? "RK4" : "velocity-Verlet";
  std::ostringstream os;
  os.precision(4);
  if (!(dt > 0.0)) {
    os << "run.dt = " << dt << " s: must be > 0";
    throw std::invalid_argument(os.str());
  }
  if (dt >= stab) {
    os << "run.dt = " << dt << " s exceeds the " << iname << " stability limit " << stab
       << " s of the stiffest contact (" << lim.contact << ", k = " << lim.k << " N/m, m_r = " << lim.m_r
       << " kg); allowed: dt < " << stab << " s";
    throw std::invalid_argument(os.str());
  }
  if (dt >= lim.t_contact_eq9) {
    os << "run.dt = " << dt << " s is not below the contact time of Eq. 9, t_c = " << lim.t_contact_eq9
       << " s (" << lim.contact << "); allowed: dt < " << lim.t_contact_eq9 << " s";
    throw std::invalid_argument(os.str());
  }
}

}  // namespace molesim::granular
