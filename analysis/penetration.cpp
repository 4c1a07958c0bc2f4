#include "analysis/penetration.hpp"

namespace molesim::analysis {

std::optional<PenetrationFit> penetration_fit(const io::ImpactResult& r) {
  if (r.velocity.empty()) return std::nullopt;
  const double v0 = r.velocity.front();
  double n = 0, st = 0, sv = 0, stt = 0, stv = 0, svv = 0, t0 = -1, t1 = -1;
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    const double v = r.velocity[k];
    if (v <= 0.2 * v0) break;   // arrest reached: what follows is rebound or creep
    if (v >= 0.8 * v0) continue;  // still the first contact transient
    if (t0 < 0) t0 = r.t[k];
    t1 = r.t[k];
    n += 1; st += r.t[k]; sv += v; stt += r.t[k] * r.t[k]; stv += r.t[k] * v; svv += v * v;
  }
  if (n < 3) return std::nullopt;
  const double cov = stv - st * sv / n, vt = stt - st * st / n, vv = svv - sv * sv / n;
  PenetrationFit f;
  f.from_s = t0;
  f.to_s = t1;
  f.deceleration = -cov / vt;
  f.r_squared = vv > 0 ? cov * cov / (vt * vv) : 1.0;
  return f;
}

}  // namespace molesim::analysis
