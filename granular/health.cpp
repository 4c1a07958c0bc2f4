#include "granular/health.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "granular/body_contact.hpp"

namespace molesim::granular {

namespace {

std::string disc_name(const BedState& s, std::size_t i) {
  std::ostringstream os;
  os.precision(4);
  os << "disc " << s.id[i];
  if (std::isfinite(s.x()[i]) && std::isfinite(s.y()[i])) os << " (x = " << s.x()[i] << " m, y = " << s.y()[i] << " m)";
  return os.str();
}

std::string pct(double f) {
  std::ostringstream os;
  os.precision(3);
  os << 100.0 * f << " %";
  return os.str();
}

// One parallel pass over the discs for the disc tests of find_blow_up (non-finite values, runaway
// speed, runaway grain-grain and wall overlaps): true when none fails.  The serial passes that name
// the culprit then run only when something is wrong; serial, the whole check was the largest serial
// stage of a 2-thread step (perf: 2.5 % of the samples, all on thread 0), and with a sqrt and
// branches per pair it was still 2.6 % of a 1-thread step.
bool discs_clean(const BedModel& model, const BedState& s, const NeighborList& nl, const HealthLimits& lim,
                 double vlim, bool pairs, int threads) {
  const std::size_t n = s.n;
  const double* q = s.q.data();
  const double* r = s.r.data();
  const double W = model.width, yb = model.bottom.y, fmax = lim.max_overlap_fraction, vl2 = vlim * vlim;
  const bool with_pairs = pairs && nl.start.size() == n + 1 && nl.i.size() == nl.j.size();
  const std::size_t m = with_pairs ? nl.j.size() : 0;
  const std::uint32_t* ni = nl.i.data();
  const std::uint32_t* nj = nl.j.data();
  const std::int8_t* nsh = nl.shift.data();
  int bad = 0;
  // branch-free tests (vector lanes): |v| >= inf is false for finite v and for NaN, so "finite" is
  // written as |v| < inf; an overlap above fmax * min(r_i, r_j) is a distance below rs - fmax * min
#pragma omp parallel num_threads(std::max(1, threads))
  {
#pragma omp for simd schedule(static) reduction(| : bad) nowait
    for (std::size_t i = 0; i < n; ++i) {
      int b = 0;
      for (std::size_t blk = 0; blk < 6; ++blk) b |= std::abs(q[blk * n + i]) < HUGE_VAL ? 0 : 1;
      const double vx = q[2 * n + i], vy = q[3 * n + i];
      b |= vx * vx + vy * vy <= vl2 ? 0 : 1;
      b |= (r[i] - (q[n + i] - yb)) > fmax * r[i] ? 1 : 0;
      bad |= b;
    }
#pragma omp for simd schedule(static) reduction(| : bad) nowait
    for (std::size_t k = 0; k < m; ++k) {
      const std::uint32_t i = ni[k], j = nj[k];
      const double dx = q[j] + nsh[k] * W - q[i], dy = q[n + j] - q[n + i];
      // <= 0 when fmax * min >= r_i + r_j (the default fmax = 2 with equal radii): never reached
      const double lim_d = r[i] + r[j] - fmax * std::min(r[i], r[j]);
      bad |= (lim_d > 0.0 && dx * dx + dy * dy < lim_d * lim_d) ? 1 : 0;
    }
  }
  return bad == 0;
}

}  // namespace

std::optional<std::string> find_blow_up(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                                        const NeighborList& nl, const ForceWork& w, double dt,
                                        const HealthLimits& lim, bool pairs) {
  const double* q = s.q.data();
  double rmin = 1e300;
  const double* rr = s.r.data();
#pragma omp parallel for num_threads(std::max(1, w.threads)) schedule(static) reduction(min : rmin)
  for (std::size_t i = 0; i < s.n; ++i) rmin = std::min(rmin, rr[i]);
  const double vlim = lim.max_step_travel * rmin / dt;
  // the disc passes below run only when the parallel scan finds something (then they name it)
  const std::size_t n = s.n;
  const std::size_t nscan = discs_clean(model, s, nl, lim, vlim, pairs, w.threads) ? 0 : n;
  // 1. non-finite values (the six per-disc blocks, then the bodies)
  for (std::size_t k = 0; k < 6 * nscan; ++k)
    if (!std::isfinite(q[k])) {
      static const char* what[] = {"x", "y", "vx", "vy", "angle", "spin"};
      return disc_name(s, k % n) + " has a non-finite " + what[k / n];
    }
  for (std::size_t b = 0; b < bodies.size(); ++b)
    for (std::size_t k = 0; k < kBodyBlock; ++k)
      if (!std::isfinite(s.body(b)[k])) return "body '" + bodies[b].name + "' has a non-finite state";
  // 2. runaway speed: |v| dt > max_step_travel * r_min
  {
    double v2max = 0.0;
    std::size_t worst = 0;
    for (std::size_t i = 0; i < nscan; ++i) {
      const double v2 = q[2 * n + i] * q[2 * n + i] + q[3 * n + i] * q[3 * n + i];
      if (v2 > v2max) { v2max = v2; worst = i; }
    }
    if (v2max > vlim * vlim) {
      std::ostringstream os;
      os.precision(4);
      os << disc_name(s, worst) << " moves at " << std::sqrt(v2max) << " m/s (> r_min/dt = " << vlim << " m/s)";
      return os.str();
    }
  }
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const double* bq = s.body(b);
    const double v = std::hypot(bq[BVX], bq[BVY]) + std::abs(bq[BW]) * bodies[b].bounding_radius();
    if (v > vlim) {
      std::ostringstream os;
      os.precision(4);
      os << "body '" << bodies[b].name << "' moves at " << v << " m/s (> r_min/dt = " << vlim << " m/s)";
      return os.str();
    }
  }
  // 3. runaway overlaps: grain-grain over the Verlet list (valid while the list is: it is rebuilt
  // before any pair can close its skin gap), the bottom wall, and each body's candidate discs
  if (nscan > 0 && pairs && nl.start.size() == n + 1) {
    const double W = model.width;
    double worst = 0.0;
    std::size_t wi = 0, wj = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        const std::uint32_t j = nl.j[k];
        const double dx = q[j] + nl.shift[k] * W - q[i], dy = q[n + j] - q[n + i];
        const double rs = s.r[i] + s.r[j];
        const double d2 = dx * dx + dy * dy;
        if (d2 >= rs * rs) continue;
        const double f = (rs - std::sqrt(d2)) / std::min(s.r[i], s.r[j]);
        if (f > worst) { worst = f; wi = i; wj = j; }
      }
    if (worst > lim.max_overlap_fraction)
      return disc_name(s, wi) + " overlaps disc " + std::to_string(s.id[wj]) + " by " + pct(worst) + " of the smaller radius";
  }
  for (std::size_t i = 0; i < nscan; ++i) {
    const double f = (s.r[i] - (q[n + i] - model.bottom.y)) / s.r[i];
    if (f > lim.max_overlap_fraction) return disc_name(s, i) + " overlaps the bottom wall by " + pct(f) + " of its radius";
  }
  std::vector<EdgeGeom> edges;  // once per body: disc_vs_body(b, px, py, r) would allocate them per disc
  for (std::size_t b = 0; b < bodies.size() && b < w.body_candidates.size(); ++b) {
    const double* bq = s.body(b);
    const double cs = std::cos(bq[BTH]), sn = std::sin(bq[BTH]);
    body_edges(bodies[b], edges);
    for (std::uint32_t i : w.body_candidates[b]) {
      if (i >= n) continue;
      const double dx = wrap_dx(q[i] - bq[BX], model.width), dy = q[n + i] - bq[BY];
      const SurfaceContact c = disc_vs_body(bodies[b], edges, cs * dx + sn * dy, -sn * dx + cs * dy, s.r[i]);
      if (c.touching && c.delta > lim.max_overlap_fraction * s.r[i])
        return disc_name(s, i) + " overlaps body '" + bodies[b].name + "' by " + pct(c.delta / s.r[i]) + " of its radius";
    }
  }
  return std::nullopt;
}

bool velocities_sane(const BedState& s, double v_limit) {
  const double* vx = s.vx();
  const double* vy = s.vy();
  const double l2 = v_limit * v_limit;
  bool ok = true;
  for (std::size_t i = 0; i < s.n; ++i) ok &= vx[i] * vx[i] + vy[i] * vy[i] <= l2;
  return ok;
}

std::string likely_cause(Integrator integ, double dt, const TimeStepLimits& lim) {
  const double stab = integ == Integrator::RK4 ? lim.dt_max_rk4 : lim.dt_max_verlet;
  const char* iname = integ == Integrator::RK4 ? "RK4" : "velocity-Verlet";
  std::ostringstream os;
  os.precision(3);
  const double limit = std::min(stab, lim.t_contact_eq9);
  os << "dt = " << dt << " s is " << dt / limit << "x the limit of the stiffest contact (" << lim.contact << ", k = " << lim.k
     << " N/m: " << iname << " stability " << stab << " s, Eq. 9 t_c = " << lim.t_contact_eq9 << " s)";
  if (dt >= limit)
    os << ": the time step is too large, reduce run.dt below " << limit << " s";
  else
    os << ": the step is within the limits, so suspect the input (impact speed, masses, stiffness, geometry) far outside the model's range";
  return os.str();
}

BlowUp::BlowUp(double t_, std::string what_, std::string cause_)
    : std::runtime_error([&] {
        std::ostringstream os;
        os.precision(6);
        os << "blow-up at t = " << t_ << " s: " << what_ << "; likely cause: " << cause_;
        return os.str();
      }()),
      t(t_), where(std::move(what_)), cause(std::move(cause_)) {}

}  // namespace molesim::granular
