#include "diagnosis/diagnose.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "diagnosis/lm.hpp"
#include "diagnosis/model_runs.hpp"
#include "scenarios/effects_catalog.hpp"

namespace molesim::diagnosis {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using scenarios::InputError;
using scenarios::Scenario;

namespace {

const char* kImpactPhase[] = {"approach", "entry", "penetration", "arrest", "rebound/collapse"};
const char* kHammerPhase[] = {"early strokes", "middle strokes", "late strokes"};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Noise of a smooth signal sampled with white noise: second differences have variance 6 sigma^2;
// the median absolute value (x 1.4826) ignores the few samples where the signal itself bends hard.
double estimate_noise(const std::vector<double>& v) {
  std::vector<double> d2;
  for (std::size_t k = 1; k + 1 < v.size(); ++k) d2.push_back(std::abs(v[k + 1] - 2.0 * v[k] + v[k - 1]));
  return 1.4826 * median(d2) / std::sqrt(6.0);
}

// Velocity from depth by a local least-squares line over +-m samples.
std::vector<double> smooth_velocity(const std::vector<double>& t, const std::vector<double>& d, int m) {
  std::vector<double> v(t.size(), 0.0);
  for (std::size_t k = 0; k < t.size(); ++k) {
    const std::size_t a = k >= static_cast<std::size_t>(m) ? k - m : 0, b = std::min(t.size() - 1, k + m);
    double st = 0, sd = 0, stt = 0, std_ = 0, n = 0;
    for (std::size_t i = a; i <= b; ++i) { st += t[i]; sd += d[i]; stt += t[i] * t[i]; std_ += t[i] * d[i]; n += 1; }
    const double den = stt - st * st / n;
    v[k] = den > 0 ? (std_ - st * sd / n) / den : 0.0;
  }
  return v;
}

// The velocity and acceleration rows of sample k, when the run has them (after its depth row `row`).
// Their noise: the run's own (acceleration_noise_sigma, velocity from the data), else estimated as for depth, with a floor.
void add_rate_rows(Problem& p, const MeasuredRun& r, std::size_t k, const Row& row) {
  if (!r.velocity.empty()) {
    Row rv = row;
    rv.obs = kVelocity;
    rv.value = r.velocity[k];
    rv.sigma = std::max(estimate_noise(r.velocity), 1e-4);
    p.rows.push_back(rv);
  }
  if (!r.acceleration.empty()) {
    Row ra = row;
    ra.obs = kAcceleration;
    ra.value = r.acceleration[k];
    ra.sigma = r.acceleration_noise_sigma >= 0 ? std::max(r.acceleration_noise_sigma, 1e-6) : std::max(estimate_noise(r.acceleration), 1e-3);
    // half the sampling interval around sample k (one-sided at the ends)
    const std::size_t a = k > 0 ? k - 1 : k, b = std::min(r.t.size() - 1, k + 1);
    ra.h = 0.5 * (r.t[b] - r.t[a]) / static_cast<double>(std::max<std::size_t>(1, b - a));
    p.rows.push_back(ra);
  }
}

Problem build_problem(const Dataset& data, std::size_t max_samples) {
  Problem p;
  p.command = data.runs.front().command;
  for (const auto& r : data.runs)
    if (r.command != p.command) throw InputError("--data: runs mix commands ('" + p.command + "' and '" + r.command + "'): diagnose one kind at a time");
  for (const auto& r : data.runs) {
    for (const double z : r.depth) p.max_depth = std::max(p.max_depth, z);
    for (const double z : r.stroke_depth) p.max_depth = std::max(p.max_depth, z);
  }
  if (!(p.max_depth > 0)) throw InputError("--data: the penetrator never goes below the surface (depth <= 0 everywhere)");
  for (std::size_t c = 0; c < data.runs.size(); ++c) {
    const MeasuredRun& r = data.runs[c];
    p.cond_names.push_back(r.name);
    p.cond_sets.push_back(r.set);
    // a hammer condition with a stroke log runs as many strokes as it logs, unless its sets say otherwise
    if (p.command == "hammer" && !r.stroke_depth.empty() &&
        std::none_of(r.set.begin(), r.set.end(), [](const std::string& s) { return s.rfind("hammer.strokes=", 0) == 0; }))
      p.cond_sets.back().push_back("hammer.strokes=" + std::to_string(r.stroke_depth.size()));
    // a stroke log has no time series: its noise from the strokes' own depths
    const double sd = r.noise_sigma >= 0 ? r.noise_sigma : estimate_noise(r.depth.empty() ? r.stroke_depth : r.depth);
    p.noise_estimated.push_back(r.noise_sigma < 0);
    // a floor: one micrometre (the data's own resolution is never better in practice)
    p.noise.push_back(std::max(sd, 1e-6));
    const std::size_t stride = std::max<std::size_t>(1, (r.t.size() + max_samples - 1) / max_samples);
    std::array<double, 4> pt{0, 0, 0, 0};
    if (p.command == "impact") {
      const std::vector<double> v = r.velocity.empty() ? smooth_velocity(r.t, r.depth, 3) : r.velocity;
      std::size_t kc = 0;
      while (kc < r.t.size() && r.depth[kc] < 0.0) ++kc;
      if (kc == r.t.size()) kc = 0;
      double v0 = 0.0;
      for (std::size_t k = kc; k < std::min(r.t.size(), kc + 5); ++k) v0 = std::max(v0, v[k]);
      // arrest ends at the first stop (v <= 0 after the penetration phase), else at the deepest point;
      // what follows is rebound (v < 0) or the slow collapse/creep of the bed
      std::size_t kmax = static_cast<std::size_t>(std::max_element(r.depth.begin(), r.depth.end()) - r.depth.begin());
      std::size_t k8 = kc, k2 = kc;
      while (k8 < kmax && v[k8] >= 0.8 * v0) ++k8;
      k2 = k8;
      while (k2 < kmax && v[k2] >= 0.2 * v0) ++k2;
      for (std::size_t k = k2; k < kmax; ++k)
        if (v[k] <= 0.0) { kmax = k; break; }
      pt = {r.t[kc], r.t[k8], r.t[k2], r.t[kmax]};
      for (std::size_t k = 0; k < r.t.size(); k += stride) {
        Row row;
        row.cond = static_cast<int>(c);
        row.t = r.t[k];
        row.phase = k < kc ? 0 : k < k8 ? 1 : k < k2 ? 2 : k <= kmax ? 3 : 4;
        row.band = std::clamp(static_cast<int>(std::floor(r.depth[k] / p.max_depth * p.nbands)), 0, p.nbands - 1);
        row.obs = kDepth;
        row.value = r.depth[k];
        row.sigma = p.noise.back();
        p.rows.push_back(row);
        add_rate_rows(p, r, k, row);
      }
    } else {
      const double T = r.t.empty() ? 0.0 : r.t.back();  // (a stroke log: no time series)
      pt = {0.0, T / 3, 2 * T / 3, T};
      for (std::size_t k = 0; k < r.t.size(); k += stride) {
        Row row;
        row.cond = static_cast<int>(c);
        row.t = r.t[k];
        row.phase = std::min(2, static_cast<int>(3.0 * r.t[k] / std::max(T, 1e-12)));
        row.band = std::clamp(static_cast<int>(std::floor(r.depth[k] / p.max_depth * p.nbands)), 0, p.nbands - 1);
        row.obs = kDepth;
        row.value = r.depth[k];
        row.sigma = p.noise.back();
        p.rows.push_back(row);
        add_rate_rows(p, r, k, row);
      }
      const std::size_t ns = r.stroke_depth.size();
      for (std::size_t k = 0; k < ns; ++k) {
        Row row;
        row.cond = static_cast<int>(c);
        row.obs = kStroke;
        row.t = static_cast<double>(k);
        row.phase = std::min(2, static_cast<int>(3 * k / std::max<std::size_t>(ns, 1)));
        row.band = std::clamp(static_cast<int>(std::floor(r.stroke_depth[k] / p.max_depth * p.nbands)), 0, p.nbands - 1);
        row.value = r.stroke_depth[k];
        row.sigma = p.noise.back();
        p.rows.push_back(row);
      }
    }
    p.phase_times.push_back(pt);
  }
  const long N = static_cast<long>(p.rows.size());
  const std::size_t C = p.cond_names.size();
  p.value.resize(N);
  p.sigma.resize(N);
  p.rows_in.assign(C, {});
  for (long i = 0; i < N; ++i) {
    const Row& row = p.rows[static_cast<std::size_t>(i)];
    p.value(i) = row.value;
    p.sigma(i) = row.sigma;
    p.rows_in[static_cast<std::size_t>(row.cond)].push_back(i);
  }
  // leave one condition out: fold c holds condition c out (its rows are the test rows)
  p.every.resize(p.rows.size());
  std::iota(p.every.begin(), p.every.end(), 0L);
  p.in_sample = C == 1;
  for (std::size_t c = 0; c < C; ++c) {
    std::vector<long> tr, te;
    for (long i = 0; i < N; ++i) (p.rows[static_cast<std::size_t>(i)].cond == static_cast<int>(c) ? te : tr).push_back(i);
    p.train.push_back(p.in_sample ? p.every : tr);  // one condition: in sample (Problem::in_sample)
    p.test.push_back(te);
  }
  return p;
}

// The model's value of one observable at one time (or stroke) of a trace; h: the half-window of an
// acceleration row (Row::h), whose model value is the velocity's mean slope over t +- h.
double sample_obs(const Trace& t, int obs, double tq, double h = 0.0) {
  if (obs == kDepth) return sample_at(t.t, t.depth, tq);
  if (obs == kVelocity) return sample_at(t.t, t.velocity, tq);
  if (obs == kAcceleration) return (sample_at(t.t, t.velocity, tq + h) - sample_at(t.t, t.velocity, tq - h)) / (2.0 * h);
  const std::size_t k = static_cast<std::size_t>(tq);
  return t.stroke_depth.empty() ? 0.0 : t.stroke_depth[std::min(k, t.stroke_depth.size() - 1)];
}

// ---- the model's parameters and effects as --set strings ------------------------------------------

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  std::string s = os.str();
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // a float for TOML
  return s;
}

Candidate make_candidate(const scenarios::EffectInfo& e, const Scenario& model) {
  Candidate f;
  f.name = e.name;
  f.key = e.params.front();
  const auto* k = scenarios::find_key(f.key);
  f.lo = k->min;
  f.hi = k->max;
  f.def = std::get<double>(k->def);
  if (e.name == "hertz") f.null_value = 1.0;
  else if (e.name == "hull_friction") f.null_value = model.f("material.mu");
  else if (e.name == "rotation" || e.name == "reflecting_bottom") f.null_value = std::nan("");
  else f.null_value = 0.0;
  return f;
}

std::vector<std::string> effect_sets(const Candidate& e, double s) {
  return {"effects." + e.name + ".enabled=true", e.key + "=" + fmt(std::clamp(s, e.lo, e.hi))};
}

// ---- linear algebra of the held-out check ---------------------------------------------------------

// Least squares with a tiny ridge (keeps a column that the training rows do not see bounded).
VectorXd lsq(const MatrixXd& X, const VectorXd& r) {
  if (X.cols() == 0) return VectorXd();
  MatrixXd A = X.transpose() * X;
  const double ridge = 1e-8 * std::max(1e-300, A.trace() / static_cast<double>(A.cols()));
  A.diagonal().array() += ridge;
  return A.ldlt().solve(X.transpose() * r);
}

// A linear refit step b around a fitted point p* (columns of J: the fitted parameters, the first
// `offset.size()` of them log calibration parameters), with the calibration's Gaussian prior centred
// on the MODEL's values: minimise |r - J b|^2 + |theta* + b - theta_0|^2 / sigma_p^2 over those, the rest
// (an effect's strength, a fingerprint's amplitude) free.  A fold can therefore move the parameters
// back from where the fit to all conditions put them.  b is clamped to [lo, hi] where given.
struct Prior {
  VectorXd offset;  // theta* - theta_0 (one per prior'd column)
  VectorXd lo, hi;  // bounds of b (p's bounds minus p*), for the first lo.size() columns
  double sigma = 0.25;
};

VectorXd recal(const MatrixXd& J, const VectorXd& r, const Prior& pr) {
  if (J.cols() == 0) return VectorXd();
  MatrixXd A = J.transpose() * J;
  const double ridge = 1e-8 * std::max(1e-300, A.trace() / static_cast<double>(A.cols()));
  VectorXd rhs = J.transpose() * r;
  const double ip = 1.0 / (pr.sigma * pr.sigma);
  for (long j = 0; j < A.cols(); ++j) {
    if (j < pr.offset.size()) {
      A(j, j) += ip;
      rhs(j) -= ip * pr.offset(j);
    } else {
      A(j, j) += ridge;
    }
  }
  VectorXd b = A.ldlt().solve(rhs);
  for (long j = 0; j < b.size() && j < pr.lo.size(); ++j) b(j) = std::clamp(b(j), pr.lo(j), pr.hi(j));
  return b;
}

MatrixXd rows_of(const MatrixXd& X, const std::vector<long>& idx) {
  MatrixXd out(static_cast<long>(idx.size()), X.cols());
  for (std::size_t k = 0; k < idx.size(); ++k) out.row(static_cast<long>(k)) = X.row(idx[k]);
  return out;
}
VectorXd rows_of(const VectorXd& x, const std::vector<long>& idx) {
  VectorXd out(static_cast<long>(idx.size()));
  for (std::size_t k = 0; k < idx.size(); ++k) out(static_cast<long>(k)) = x(idx[k]);
  return out;
}

// Held-out residuals of r (weighted) after fitting the columns X on the other conditions.
VectorXd heldout(const Problem& f, const MatrixXd& X, const VectorXd& r, const Prior& pr) {
  VectorXd e = r;
  for (std::size_t c = 0; c < f.test.size(); ++c) {
    if (X.cols() == 0 || f.train[c].empty()) continue;
    const VectorXd b = recal(rows_of(X, f.train[c]), rows_of(r, f.train[c]), pr);
    for (long i : f.test[c]) e(i) = r(i) - X.row(i).dot(b);
  }
  return e;
}

double rms(const VectorXd& e, const std::vector<long>& idx) {
  if (idx.empty()) return 0.0;
  double s = 0.0;
  for (long i : idx) s += e(i) * e(i);
  return std::sqrt(s / static_cast<double>(idx.size()));
}

// ---- correlated residuals ---------------------------------------------------------------------------

// A least-squares covariance s^2 (J^T J)^-1 assumes independent rows; the rows of one trajectory are
// not (a model-reality difference is a smooth curve, not white noise).  For residuals with lag-1
// autocorrelation rho along each (condition, observable) series and a regressor as smooth as they
// are, the variance of a fitted parameter is (1 + rho) / (1 - rho) times the independent-rows value
// (the AR(1) variance inflation; the same rho gives the gap map's n_eff = n (1 - rho) / (1 + rho)).
double lag1_rho(const Problem& p, const VectorXd& r) {
  std::map<std::pair<int, int>, long> prev;  // (cond, obs) -> last row of that series
  double s2 = 0, lag = 0;
  for (long i = 0; i < r.size(); ++i) {
    const Row& row = p.rows[static_cast<std::size_t>(i)];
    s2 += r(i) * r(i);
    auto it = prev.find({row.cond, row.obs});
    if (it != prev.end()) lag += r(i) * r(it->second);
    prev[{row.cond, row.obs}] = i;
  }
  return s2 > 0 ? std::clamp(lag / s2, 0.0, 0.99) : 0.0;
}

// The bed-to-bed ("chaos") covariance of the parameters of a linear fit with normal matrix A and
// weighted columns X: reality is one more realisation of the packing, so the residual carries one
// bed's deviation d (sampled by the scatter beds, Noise::dev) on top of the mean's 1/M, and the
// parameters move by A^-1 X^T d.  Cov = (1 + 1/M) sum_q b_q b_q^T / (K - 1), b_q = A^-1 X^T d_q: the
// sandwich estimator with the sampled bed-to-bed covariance across rows, which a diagonal weight
// misses (rows of one trajectory move together).
MatrixXd chaos_covariance(const MatrixXd& A, const MatrixXd& X, const Noise& nz) {
  const long p = A.cols();
  MatrixXd cov = MatrixXd::Zero(p, p);
  const std::size_t K = nz.dev.size();
  if (K < 2 || p == 0) return cov;
  const Eigen::LDLT<MatrixXd> solve(A);
  for (const VectorXd& d : nz.dev) {
    const VectorXd b = solve.solve(X.transpose() * d);
    cov += b * b.transpose();
  }
  return (1.0 + 1.0 / nz.ensemble) / static_cast<double>(K - 1) * cov;
}

double correlation_inflation(const Problem& p, const VectorXd& r) {
  const double rho = lag1_rho(p, r);
  return (1.0 + rho) / (1.0 - rho);
}

// ---- the gap map -----------------------------------------------------------------------------------

std::vector<GapCell> map_cells(const Problem& p, const VectorXd& rw, const VectorXd& r_si, double zcut) {
  std::map<std::tuple<int, int, int>, GapCell> cells;
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    const Row& r = p.rows[i];
    auto& c = cells[{r.obs, r.phase, r.band}];
    c.obs = r.obs; c.phase = r.phase; c.band = r.band;
    c.idx.push_back(static_cast<long>(i));
  }
  std::vector<GapCell> out;
  for (auto& [k, c] : cells) {
    const double n = static_cast<double>(c.idx.size());
    double s2 = 0, ssi = 0, ssi2 = 0, lag = 0, t0 = 1e300, t1 = -1e300;
    for (std::size_t a = 0; a < c.idx.size(); ++a) {
      const long i = c.idx[a];
      s2 += rw(i) * rw(i);
      ssi += r_si(i);
      ssi2 += r_si(i) * r_si(i);
      if (a > 0 && p.rows[static_cast<std::size_t>(c.idx[a - 1])].cond == p.rows[static_cast<std::size_t>(i)].cond) lag += rw(i) * rw(c.idx[a - 1]);
      t0 = std::min(t0, p.rows[static_cast<std::size_t>(i)].t);
      t1 = std::max(t1, p.rows[static_cast<std::size_t>(i)].t);
    }
    // residuals are correlated in time: the effective number of independent samples from the lag-1
    // autocorrelation rho, n_eff = n (1 - rho) / (1 + rho)
    const double rho = s2 > 0 ? std::clamp(lag / s2, 0.0, 0.99) : 0.0;
    c.neff = std::max(1.0, n * (1 - rho) / (1 + rho));
    c.chi2n = s2 / n;
    c.z = (c.chi2n - 1.0) / std::sqrt(2.0 / c.neff);
    c.rms_si = std::sqrt(ssi2 / n);
    c.bias_si = ssi / n;
    c.t0 = t0;
    c.t1 = t1;
    // significant: beyond the noise by zcut standard errors AND an RMS of at least twice the noise
    c.significant = c.z > zcut && c.chi2n > 4.0;
    out.push_back(c);
  }
  return out;
}

}  // namespace

// ---- the weights as a whitening (diagnose.hpp Noise) -------------------------------------------------

VectorXd Noise::white(const VectorXd& x) const {
  if (!covariance) return w.cwiseProduct(x);
  VectorXd out(x.size());
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    const auto& idx = blocks[b];
    VectorXd xb(static_cast<long>(idx.size()));
    for (std::size_t k = 0; k < idx.size(); ++k) xb(static_cast<long>(k)) = x(idx[k]);
    chol[b].triangularView<Eigen::Lower>().solveInPlace(xb);
    for (std::size_t k = 0; k < idx.size(); ++k) out(idx[k]) = xb(static_cast<long>(k));
  }
  return out;
}

MatrixXd Noise::white(const MatrixXd& x) const {
  MatrixXd out(x.rows(), x.cols());
  for (long j = 0; j < x.cols(); ++j) out.col(j) = white(VectorXd(x.col(j)));
  return out;
}

VectorXd Noise::white_on(const std::vector<long>& rows, const VectorXd& x) const {
  if (!covariance) {
    VectorXd out(x.size());
    for (std::size_t k = 0; k < rows.size(); ++k) out(static_cast<long>(k)) = w(rows[k]) * x(static_cast<long>(k));
    return out;
  }
  VectorXd full = VectorXd::Zero(w.size());
  for (std::size_t k = 0; k < rows.size(); ++k) full(rows[k]) = x(static_cast<long>(k));
  const VectorXd wf = white(full);  // blocks outside `rows` are zero in and out (block-diagonal)
  VectorXd out(x.size());
  for (std::size_t k = 0; k < rows.size(); ++k) out(static_cast<long>(k)) = wf(rows[k]);
  return out;
}

// ---- names of what the rows are grouped by ---------------------------------------------------------

const char* observable_name(int obs) {
  static const char* const kName[] = {"depth", "velocity", "stroke_depth", "acceleration"};
  return kName[obs];
}

std::string phase_name(const Problem& p, int phase) {
  return p.command == "impact" ? kImpactPhase[phase] : kHammerPhase[phase];
}

std::array<double, 2> depth_band(const Problem& p, int band) {
  const double w = p.max_depth / p.nbands;
  return {band * w, (band + 1) * w};
}

namespace {

// ---- model predictions: the mean over an ensemble of beds -------------------------------------------
// A DEM trajectory is chaotic: any change of a parameter moves one run by about the bed-to-bed
// scatter, so a finite difference, a fingerprint or a strength scan made of single runs is largely
// chaos.  Every prediction is therefore the mean over M = opt.ensemble beds (seeds s, s+1, ...,
// s+M-1, s the model's bed.seed), the SAME beds at every parameter point (common random numbers: the
// chaos in the difference of two points falls as 1/sqrt(M)).  A bed read from a file (bed.file) has
// no seed: M = 1.
struct Point {
  std::vector<std::string> extra;  // sets on top of each condition's
  std::vector<int> conds;          // the conditions run (empty: all); rows of the others stay 0
};
struct Eval {
  VectorXd y;                      // the ensemble mean on the rows
  std::vector<VectorXd> members;   // each bed's prediction
  std::vector<std::array<double, 2>> nuisance;  // per condition: the profiled depth offset (m) and time origin (s)
  std::string refused;             // a run the model refused (tolerant batches): no prediction
};

class Predictor {
 public:
  Predictor(const Scenario& model, const Problem& P, const DiagnoseOptions& opt)
      : P_(P), runner_(model, opt.workers > 0 ? opt.workers : omp_get_max_threads()), progress_(opt.progress) {
    runner_.on_progress = [this](long done, long total) {  // counts the runs not taken from memory
      if (progress_) progress_(stage_, done - stage_base_, total - stage_base_);
    };
    // validate every condition's overrides before any run (one-line error naming the run)
    const int C = static_cast<int>(P_.cond_names.size());
    for (int c = 0; c < C; ++c) {
      try {
        runner_.resolve(specs_for({}, c));
      } catch (const InputError& e) {
        throw InputError("--data run '" + P_.cond_names[static_cast<std::size_t>(c)] + "': " + e.what());
      }
    }
    const Scenario first = runner_.resolve(specs_for({}, 0));
    seed0_ = first.i("bed.seed");
    M_ = first.s("bed.file").empty() ? std::max(1, opt.ensemble) : 1;
    nuisance_ = opt.nuisance;
    w_ = P_.sigma.cwiseInverse();
  }
  // The weights the nuisance is profiled with: 1 / measurement noise until the bed-to-bed scatter is known.
  void set_weights(const VectorXd& w) { w_ = w; }
  Predictor(const Predictor&) = delete;  // the runner's progress callback points at this object
  Predictor& operator=(const Predictor&) = delete;

  int beds() const { return M_; }
  long runs_done() const { return runner_.runs_done(); }
  // runs per stage, the iteration suffix " i/n" of a fit's batches dropped ("refit cohesion 2/5" -> "refit cohesion")
  const std::vector<std::pair<std::string, long>>& runs_by_stage() const { return by_stage_; }
  double sim_wall_s() const { return runner_.sim_wall_s(); }

  // The model at every point (`members` beds each, default M), as one batch of runs named `name`.
  std::vector<Eval> evaluate(const std::string& name, const std::vector<Point>& pts, bool tolerate, int members = -1) {
    if (members < 0) members = M_;
    const int C = static_cast<int>(P_.cond_names.size());
    const long N = static_cast<long>(P_.rows.size());
    std::vector<RunSpec> specs;
    std::vector<std::vector<int>> cs;
    for (const Point& pt : pts) {
      std::vector<int> c = pt.conds;
      if (c.empty())
        for (int q = 0; q < C; ++q) c.push_back(q);
      for (int cond : c)
        for (int q = 0; q < members; ++q) {
          RunSpec s = specs_for(pt.extra, cond);
          if (M_ > 1 || members > 1) s.sets.push_back("bed.seed=" + std::to_string(seed0_ + q));
          specs.push_back(s);
        }
      cs.push_back(c);
    }
    stage_ = name;
    stage_base_ = runner_.runs_done();
    const std::vector<Trace> tr = runner_.run(specs, tolerate);
    tally(name, runner_.runs_done() - stage_base_);
    std::vector<Eval> out(pts.size());
    std::size_t k = 0;
    for (std::size_t p = 0; p < pts.size(); ++p) {
      Eval& e = out[p];
      e.members.assign(static_cast<std::size_t>(members), VectorXd::Zero(N));
      e.nuisance.assign(static_cast<std::size_t>(C), {0.0, 0.0});
      for (int cond : cs[p]) {
        const std::size_t k0 = k;
        k += static_cast<std::size_t>(members);
        std::vector<Trace> mine;  // this condition's beds that ran (a refused one leaves its rows at 0)
        std::vector<std::size_t> which;
        for (std::size_t q = k0; q < k; ++q) {
          if (!tr[q].error.empty()) {
            if (e.refused.empty()) e.refused = tr[q].error;
            continue;
          }
          mine.push_back(tr[q]);
          which.push_back(q - k0);
        }
        if (mine.empty()) continue;
        const std::array<double, 2> nu = profile_nuisance(cond, mine);
        sample_condition(cond, mine, which, nu, e.members);
        e.nuisance[static_cast<std::size_t>(cond)] = nu;
      }
      e.y = VectorXd::Zero(N);
      for (const auto& m : e.members) e.y += m / static_cast<double>(members);
    }
    return out;
  }

 private:
  void tally(std::string name, long runs) {
    const auto sp = name.rfind(' ');
    if (sp != std::string::npos && name.find('/', sp) != std::string::npos) name.resize(sp);
    for (auto& [k, v] : by_stage_)
      if (k == name) {
        v += runs;
        return;
      }
    by_stage_.emplace_back(name, runs);
  }
  std::vector<std::pair<std::string, long>> by_stage_;
  // one condition with extra sets
  RunSpec specs_for(const std::vector<std::string>& extra, int c) const {
    RunSpec r;
    r.command = P_.command;
    r.sets = P_.cond_sets[static_cast<std::size_t>(c)];
    r.sets.insert(r.sets.end(), extra.begin(), extra.end());
    return r;
  }
  // Condition c's rows of the member beds `which`, with the nuisance nu = (depth offset, time origin):
  // the model read at t + tau (not stroke rows: their "time" is a stroke index), delta added to depths.
  void sample_condition(int c, const std::vector<Trace>& tr, const std::vector<std::size_t>& which,
                        const std::array<double, 2>& nu, std::vector<VectorXd>& members) const {
    for (std::size_t q = 0; q < tr.size(); ++q)
      for (long i : P_.rows_in[static_cast<std::size_t>(c)]) {
        const Row& r = P_.rows[static_cast<std::size_t>(i)];
        const double tq = r.obs == kStroke ? r.t : r.t + nu[1];
        const double off = r.obs == kDepth || r.obs == kStroke ? nu[0] : 0.0;
        members[which[q]](i) = sample_obs(tr[q], r.obs, tq, r.h) + off;
      }
  }
  // The mean of the beds of condition c at time origin tau (no offset), on its rows in order.
  VectorXd mean_at(int c, const std::vector<Trace>& tr, double tau) const {
    const auto& idx = P_.rows_in[static_cast<std::size_t>(c)];
    VectorXd m = VectorXd::Zero(static_cast<long>(idx.size()));
    for (const Trace& t : tr)
      for (std::size_t j = 0; j < idx.size(); ++j) {
        const Row& r = P_.rows[static_cast<std::size_t>(idx[j])];
        m(static_cast<long>(j)) += sample_obs(t, r.obs, r.obs == kStroke ? r.t : r.t + tau, r.h) / static_cast<double>(tr.size());
      }
    return m;
  }
  // The nuisance of condition c (diagnose.hpp NuisanceSpec) that minimises
  // |w (z - y(t + tau) - delta m)|^2 + delta^2 / sd^2 + tau^2 / st^2 over its rows (m = 1 on depth and
  // stroke-depth rows): Gauss-Newton in (delta, tau), dy/dtau by a central difference over st / 20,
  // each kept within 4 prior widths (as the calibration has bounds); a parameter whose prior width is 0 stays 0.
  std::array<double, 2> profile_nuisance(int c, const std::vector<Trace>& tr) const {
    const double sd = nuisance_.depth_offset_sigma, st = nuisance_.time_origin_sigma;
    if (!(sd > 0) && !(st > 0)) return {0.0, 0.0};
    const auto& idx = P_.rows_in[static_cast<std::size_t>(c)];
    const long n = static_cast<long>(idx.size());
    VectorXd z(n), w2(n), mk(n);
    for (long j = 0; j < n; ++j) {
      const long i = idx[static_cast<std::size_t>(j)];
      const Row& r = P_.rows[static_cast<std::size_t>(i)];
      z(j) = P_.value(i);
      w2(j) = w_(i) * w_(i);
      mk(j) = r.obs == kDepth || r.obs == kStroke ? 1.0 : 0.0;
    }
    const double md = w2.dot(mk);  // mk^2 = mk
    double delta = 0.0, tau = 0.0;
    const double eps = st / 20.0;
    for (int it = 0; it < (st > 0 ? 8 : 1); ++it) {
      const VectorXd rho = z - mean_at(c, tr, tau);
      VectorXd g = VectorXd::Zero(n);
      if (st > 0) g = (mean_at(c, tr, tau + eps) - mean_at(c, tr, tau - eps)) / (2.0 * eps);
      Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
      Eigen::Vector2d b = Eigen::Vector2d::Zero();
      if (sd > 0) { A(0, 0) = md + 1.0 / (sd * sd); b(0) = w2.dot(mk.cwiseProduct(rho)); }
      if (st > 0) { A(1, 1) = w2.dot(g.cwiseProduct(g)) + 1.0 / (st * st); b(1) = w2.dot(g.cwiseProduct(rho)) - tau / (st * st); }
      if (sd > 0 && st > 0) A(0, 1) = A(1, 0) = w2.dot(mk.cwiseProduct(g));
      const Eigen::Vector2d x = A.ldlt().solve(b);
      delta = x(0);
      const double tau_new = std::clamp(tau + x(1), -4.0 * st, 4.0 * st);
      const double moved = std::abs(tau_new - tau);
      tau = tau_new;
      if (!(st > 0) || moved < 1e-3 * st) break;
    }
    if (sd > 0 && st > 0)  // the offset at the final time origin (linear in delta: exact)
      delta = w2.dot(mk.cwiseProduct(z - mean_at(c, tr, tau))) / (md + 1.0 / (sd * sd));
    return {std::clamp(delta, -4.0 * sd, 4.0 * sd), tau};
  }

  const Problem& P_;
  NuisanceSpec nuisance_;
  VectorXd w_;
  ModelRunner runner_;
  std::function<void(const std::string&, long, long)> progress_;
  std::string stage_;
  long stage_base_ = 0;
  long seed0_ = 0;
  int M_ = 1;
};

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// ---- the calibration parameters (fitted in log, within a factor calib_range of the model's) --------

Parameters parameter_space(const Scenario& model, const DiagnoseOptions& opt) {
  Parameters par;
  par.names = opt.calibrate;
  par.prior_sigma = opt.prior_sigma;
  const long np = static_cast<long>(opt.calibrate.size());
  par.theta0.resize(np);
  par.lo.resize(np);
  par.hi.resize(np);
  for (long j = 0; j < np; ++j) {
    const std::string& name = opt.calibrate[static_cast<std::size_t>(j)];
    const auto* k = scenarios::find_key(name);
    if (!k || k->type != scenarios::KType::Float) throw InputError("--calibrate '" + name + "': not a float scenario key");
    if (!(model.f(name) > 0)) throw InputError("--calibrate '" + name + "': its model value must be > 0 (fitted in log)");
    par.theta0(j) = std::log(model.f(name));
    // the calibration stays within a factor calib_range of the model's value (and the key's range)
    par.lo(j) = std::max(std::log(std::max(k->min, 1e-300)), par.theta0(j) - std::log(opt.calib_range));
    par.hi(j) = std::min(std::log(k->max), par.theta0(j) + std::log(opt.calib_range));
  }
  return par;
}

std::vector<std::string> theta_sets(const Parameters& par, const VectorXd& th) {
  std::vector<std::string> s;
  for (std::size_t j = 0; j < par.names.size(); ++j) {
    const long q = static_cast<long>(j);
    s.push_back(par.names[j] + "=" + fmt(std::exp(std::clamp(th(q), par.lo(q), par.hi(q)))));
  }
  return s;
}

// the calibration values of a (log) parameter vector by name (the leading ones of a longer vector)
std::vector<std::pair<std::string, double>> named(const Parameters& par, const VectorXd& q) {
  std::vector<std::pair<std::string, double>> d;
  for (std::size_t j = 0; j < par.names.size(); ++j) d.emplace_back(par.names[j], std::exp(q(static_cast<long>(j))));
  return d;
}

// finite-difference steps of the log calibration parameters: 10 %, backwards at the upper bound
void theta_steps(const Parameters& par, const VectorXd& q, VectorXd& hs) {
  const double h = 0.1;
  for (long j = 0; j < par.theta0.size(); ++j) hs(j) = q(j) + h > par.hi(j) ? -h : h;
}

// The linear refits around the calibration: the prior centred on the model's values, the bounds.
Prior base_prior(const Parameters& par, const Calibration& cal) {
  Prior p;
  p.sigma = par.prior_sigma;
  p.offset = cal.theta - par.theta0;
  p.lo = par.lo - cal.theta;
  p.hi = par.hi - cal.theta;
  return p;
}

// ---- Levenberg-Marquardt with real (ensemble) runs (diagnosis/lm.hpp) --------------------------------
// cost = |w (z - y(p))|^2 + |theta - theta_0|^2 / sigma_p^2 on p = [log theta | an effect's strength]:
// the prior acts on the calibration part only.  A Gaussian prior on the log-parameters around the
// model's values (prior_sigma 0.25: +-28 %): the calibration must not absorb an unmodelled effect into
// an unphysical stiffness or friction (Brynjarsdottir & O'Hagan 2014: parameters and discrepancy are
// confounded without realistic priors).
using SetsOf = std::function<std::vector<std::string>(const VectorXd&)>;

// The cost's noise at a prediction y, an ensemble mean of M beds (DiagnoseOptions::noise_stop, lm.hpp
// cost_noise).  y carries a chaotic error e (which packing the M beds happen to be) whose whitened
// covariance Sigma = W S W^T / M, S the bed-to-bed covariance across rows, is sampled by the scatter
// beds' whitened deviations d_q from their mean (Noise::dev, K of them): Sigma ~ sum_q d_q d_q^T / ((K - 1) M).
// With r = W (z - y), cost = |r - W e|^2 = |r|^2 - 2 r^T W e + |W e|^2, so for Gaussian e
//   Var(cost) = 4 r^T Sigma r + 2 tr(Sigma^2),
// with r^T Sigma r = sum_q (r . d_q)^2 / ((K - 1) M) and tr(Sigma^2) = sum_{q,q'} (d_q . d_q')^2 / ((K - 1) M)^2.
// The measurement noise is the same at every point (the same data), so it is not in it.
double cost_noise(const Problem& P, const Noise& nz, const VectorXd& y) {
  const std::size_t K = nz.dev.size();
  if (K < 2) return 0.0;
  const VectorXd r = nz.white(VectorXd(P.value - y));
  const double c = 1.0 / ((static_cast<double>(K) - 1.0) * static_cast<double>(std::max(1, nz.ensemble)));
  double lin = 0, quad = 0;
  for (std::size_t a = 0; a < K; ++a) {
    const double rd = r.dot(nz.dev[a]);
    lin += rd * rd;
    for (std::size_t b = 0; b < K; ++b) {
      const double dd = nz.dev[a].dot(nz.dev[b]);
      quad += dd * dd;
    }
  }
  return std::sqrt(4.0 * c * lin + 2.0 * c * c * quad);
}

LmProblem lm_problem(const Problem& P, const Parameters& par, const Noise& nz, const DiagnoseOptions& opt,
                     const VectorXd& max_step) {
  LmProblem pb;
  pb.data = P.value;
  pb.weight = nz.w;
  if (nz.covariance) pb.whiten = [&nz](const MatrixXd& x) { return nz.white(x); };
  pb.prior_centre = par.theta0;
  pb.prior_sigma = par.prior_sigma;
  pb.iterations = std::max(1, opt.calib_iterations);
  pb.broyden = opt.broyden;
  pb.final_fd = opt.broyden;  // the intervals from finite differences at the end point (lm.hpp)
  if (opt.noise_stop) pb.cost_noise = [&P, &nz](const VectorXd& y) { return cost_noise(P, nz, y); };
  pb.max_step = max_step;
  // converged: the next step moves no parameter by 1/70 of its cap (1 % in log theta)
  pb.tolerance.resize(max_step.size());
  for (long j = 0; j < max_step.size(); ++j) pb.tolerance(j) = max_step(j) / 70.0;
  return pb;
}

// Every LM point run at sets_of(p), one batch per iteration.  A point the model refuses (e.g. a
// contact stiffer than run.dt allows) rejects the step; the model refusing its own start is the
// user's scenario, not a trial step: that error goes up.
std::function<LmEvaluation(int, const std::vector<VectorXd>&)> lm_model(Predictor& predict, const std::string& name, int iters,
                                                                         SetsOf sets_of, bool tolerate) {
  return [&predict, name, iters, sets_of = std::move(sets_of), tolerate](int it, const std::vector<VectorXd>& points) {
    std::vector<Point> pts;
    for (const VectorXd& p : points) pts.push_back({sets_of(p), {}});
    LmEvaluation out;
    try {
      const std::vector<Eval> ev = predict.evaluate(name + " " + std::to_string(it + 1) + "/" + std::to_string(iters), pts, tolerate);
      for (const auto& e : ev) {
        if (!e.refused.empty()) {
          out.refused = e.refused;
          break;
        }
      }
      for (const auto& e : ev) out.y.push_back(e.y);
    } catch (const InputError& e) {
      if (it == 0) throw;
      out.refused = e.what();
    }
    return out;
  };
}

std::vector<FitStep> fit_log(const LmResult& f, const std::function<std::vector<std::pair<std::string, double>>(const VectorXd&)>& describe) {
  std::vector<FitStep> log;
  for (const LmStep& s : f.log) {
    FitStep st;
    st.iteration = s.iteration;
    st.rejected = s.rejected;
    if (s.rejected.empty()) {
      st.values = describe(s.p);
      st.cost = s.cost;
    }
    log.push_back(st);
  }
  return log;
}

// ---- 2. the model's own scatter: the same model on max(M, 4) beds (seeds s, s+1, ...) ---------------
// That scatter, not only the measurement noise, is the resolution of any comparison.
// sigma_model^2 = the sample variance over the beds, pooled over the rows of one observable x phase;
// a residual (data - the mean of M realisations) then has the variance
// sigma_noise^2 + (1 + 1/M) sigma_model^2 (reality is one more realisation about the same mean).
// The bed-to-bed covariance across rows (step 1, DiagnoseOptions::bed_covariance).  A packing moves a
// whole trajectory, so the rows of one condition and observable move together.  K = max(M, 4) beds
// cannot estimate a covariance of ~100 rows; a stationary correlation by lag can: per observable, the
// standardised deviations u_qi = (y_qi - mean_i) / sigma_m,i of every block (condition x observable, rows
// in time order) and bed give rho(l) = sum u_i u_{i+l} / sum u_i^2 (the biased estimator, positive
// semi-definite as a Toeplitz matrix), tapered by the Bartlett window 1 - l / n_max (a Schur product of
// positive semi-definite matrices stays so).  Then per block C_b = diag(sigma_n^2) + (1 + 1/M) S_b,
// S_b(i, j) = sigma_m,i sigma_m,j rho(|i - j|), and its Cholesky factor (a block whose factorisation
// fails keeps the diagonal weights).  Rows without bed-to-bed scatter (sigma_m = 0) add nothing.
void bed_covariance(const Problem& P, const std::vector<VectorXd>& ys, const VectorXd& mean, Noise& nz) {
  const long N = static_cast<long>(P.rows.size());
  std::map<std::pair<int, int>, std::vector<long>> by;  // (cond, obs) -> rows in order
  for (long i = 0; i < N; ++i) by[{P.rows[static_cast<std::size_t>(i)].cond, P.rows[static_cast<std::size_t>(i)].obs}].push_back(i);
  std::map<int, std::vector<double>> num;
  std::map<int, double> den;
  std::map<int, std::size_t> nmax;
  for (const auto& [key, idx] : by) {
    auto& nu = num[key.second];
    nmax[key.second] = std::max(nmax[key.second], idx.size());
    if (nu.size() < idx.size()) nu.resize(idx.size(), 0.0);
    for (const VectorXd& y : ys)
      for (std::size_t a = 0; a < idx.size(); ++a) {
        const double sa = nz.sig_model(idx[a]);
        if (!(sa > 0)) continue;
        const double ua = (y(idx[a]) - mean(idx[a])) / sa;
        den[key.second] += ua * ua;
        for (std::size_t b = a; b < idx.size(); ++b) {
          const double sb = nz.sig_model(idx[b]);
          if (sb > 0) nu[b - a] += ua * (y(idx[b]) - mean(idx[b])) / sb;
        }
      }
  }
  std::map<int, std::vector<double>> rho;
  for (auto& [obs, nu] : num) {
    std::vector<double> r(nu.size(), 0.0);
    const double d = den[obs];
    for (std::size_t l = 0; l < nu.size(); ++l)
      r[l] = d > 0 ? nu[l] / d * (1.0 - static_cast<double>(l) / static_cast<double>(nmax[obs])) : (l == 0 ? 1.0 : 0.0);
    if (d > 0) r[0] = 1.0;
    rho[obs] = r;
  }
  nz.rho.assign(4, {});
  for (const auto& [obs, r] : rho) nz.rho[static_cast<std::size_t>(obs)] = std::vector<double>(r.begin(), r.begin() + static_cast<long>(std::min<std::size_t>(r.size(), 20)));
  const double f = 1.0 + 1.0 / nz.ensemble;
  for (const auto& [key, idx] : by) {
    const long n = static_cast<long>(idx.size());
    const std::vector<double>& r = rho[key.second];
    MatrixXd C(n, n);
    for (long a = 0; a < n; ++a)
      for (long b = 0; b < n; ++b) {
        const long ia = idx[static_cast<std::size_t>(a)], ib = idx[static_cast<std::size_t>(b)];
        C(a, b) = f * nz.sig_model(ia) * nz.sig_model(ib) * r[static_cast<std::size_t>(std::abs(a - b))];
        if (a == b) C(a, b) += P.sigma(ia) * P.sigma(ia);
      }
    Eigen::LLT<MatrixXd> llt(C);
    MatrixXd L;
    if (llt.info() == Eigen::Success) {
      L = llt.matrixL();
    } else {  // keep this block's diagonal weights
      L = MatrixXd::Zero(n, n);
      for (long a = 0; a < n; ++a) L(a, a) = nz.sig_tot(idx[static_cast<std::size_t>(a)]);
    }
    nz.blocks.push_back(idx);
    nz.chol.push_back(L);
  }
  nz.covariance = true;
}

Noise bed_to_bed_scatter(const Problem& P, const Parameters& par, Predictor& predict, bool covariance) {
  const long N = static_cast<long>(P.rows.size());
  Noise nz;
  nz.ensemble = predict.beds();
  const int M = nz.ensemble;
  nz.sig_model = VectorXd::Zero(N);
  const int nbeds = std::max(M, 4);
  const std::vector<VectorXd> ys = predict.evaluate("bed-to-bed scatter", {{theta_sets(par, par.theta0), {}}}, false, nbeds).front().members;
  // pooled over the conditions of one observable x phase: (nbeds - 1) C degrees of freedom (9 for
  // three conditions), enough for a point estimate (a 90 % upper bound, x2.2 in variance, made every
  // clearly detectable effect of the self-check vanish into the scatter)
  std::map<std::pair<int, int>, std::pair<double, int>> pool;
  for (long i = 0; i < N; ++i) {
    double m = 0;
    for (int q = 0; q < nbeds; ++q) m += ys[static_cast<std::size_t>(q)](i) / nbeds;
    double v = 0;
    for (int q = 0; q < nbeds; ++q) v += (ys[static_cast<std::size_t>(q)](i) - m) * (ys[static_cast<std::size_t>(q)](i) - m);
    const Row& r = P.rows[static_cast<std::size_t>(i)];
    auto& e = pool[{r.obs, r.phase}];
    e.first += v / (nbeds - 1);
    e.second += 1;
  }
  for (long i = 0; i < N; ++i) {
    const Row& r = P.rows[static_cast<std::size_t>(i)];
    const auto& e = pool[{r.obs, r.phase}];
    nz.sig_model(i) = std::sqrt(e.first / std::max(1, e.second));
  }
  nz.sig_tot = (P.sigma.array().square() + (1.0 + 1.0 / M) * nz.sig_model.array().square()).sqrt();
  nz.w = nz.sig_tot.cwiseInverse();
  VectorXd mean = VectorXd::Zero(N);
  for (const VectorXd& y : ys) mean += y / static_cast<double>(ys.size());
  if (covariance) bed_covariance(P, ys, mean, nz);
  for (const VectorXd& y : ys) nz.dev.push_back(nz.white(VectorXd(y - mean)));
  return nz;
}

// ---- 3. calibration (weights 1/sigma_tot; docs/diagnosis.md, step 2) ---------------------------------
Calibration calibrate(const Problem& P, const Parameters& par, const Noise& nz, Predictor& predict, const DiagnoseOptions& opt) {
  const long np = par.theta0.size();
  LmProblem pb = lm_problem(P, par, nz, opt, VectorXd::Constant(np, 0.7));
  pb.lo = par.lo;
  pb.hi = par.hi;
  pb.fd_step = [&par](const VectorXd& q) {
    VectorXd hs(q.size());
    theta_steps(par, q, hs);
    return hs;
  };
  pb.model = lm_model(predict, "calibration", pb.iterations, [&par](const VectorXd& q) { return theta_sets(par, q); }, false);
  const LmResult f = lm_fit(pb, par.theta0);
  Calibration cal;
  cal.theta = f.p;
  cal.y = f.y;
  cal.J = f.J;
  cal.log = fit_log(f, [&par](const VectorXd& q) { return named(par, q); });
  cal.end = {f.stopped, f.predicted_gain, f.noise_floor};
  cal.r_si = P.value - cal.y;
  cal.r = nz.white(cal.r_si);
  cal.Jw = nz.white(cal.J);
  // one standard deviation of each log parameter, as the refits' intervals are made (step 4):
  // Cov = s^2 (J_w^T J_w + I / sigma_p^2)^-1, s^2 = max(1, chi^2 / dof) (1 + rho) / (1 - rho)
  cal.theta_sd = VectorXd::Zero(np);
  if (np > 0) {
    const long N = static_cast<long>(P.rows.size());
    MatrixXd A = cal.Jw.transpose() * cal.Jw;
    A.diagonal().array() += 1.0 / (par.prior_sigma * par.prior_sigma);
    const double dof = std::max(1.0, static_cast<double>(N - np));
    const double s2 = std::max(1.0, cal.r.squaredNorm() / dof) * correlation_inflation(P, cal.r);
    const MatrixXd cov = s2 * A.inverse();
    const MatrixXd cov_chaos = chaos_covariance(A, cal.Jw, nz);
    // delete-one-condition jackknife of the linear refits without each condition (as the refits')
    const int C = static_cast<int>(P.cond_names.size());
    std::vector<VectorXd> folds;
    if (C >= 2 && !P.in_sample) {
      const Prior pr = base_prior(par, cal);
      for (int c = 0; c < C; ++c) {
        const auto& trn = P.train[static_cast<std::size_t>(c)];
        folds.push_back(recal(rows_of(cal.Jw, trn), rows_of(cal.r, trn), pr));
      }
    }
    for (long j = 0; j < np; ++j) {
      double jk = 0;
      if (!folds.empty()) {
        double mean = 0;
        for (const VectorXd& b : folds) mean += b(j) / C;
        for (const VectorXd& b : folds) jk += (b(j) - mean) * (b(j) - mean);
        jk *= (C - 1.0) / C;
      }
      cal.theta_sd(j) = std::sqrt(std::max({0.0, cov(j, j), cov_chaos(j, j), jk}));
    }
  }
  return cal;
}

// ---- 4. where is the gap (step 3) -------------------------------------------------------------------
// The map is judged against the noise, the bed-to-bed scatter AND what the calibration leaves
// uncertain: sigma_cal_i^2 = (J Cov J^T)_ii, Cov = s^2 (J_w^T J_w)^-1, s^2 = max(1, chi^2 / dof) (a
// parameter the data barely constrain must not show up as a gap).
GapMap map_gaps(const Problem& P, const Parameters& par, const Calibration& cal, const DiagnoseOptions& opt) {
  const long N = static_cast<long>(P.rows.size());
  const long np = par.theta0.size();
  const VectorXd& r0 = cal.r;
  const MatrixXd& Jw = cal.Jw;
  VectorXd r_map = r0;
  if (np > 0) {
    const double dof = std::max(1.0, static_cast<double>(N - np));
    const double s2 = std::max(1.0, r0.squaredNorm() / dof);
    const MatrixXd cov = s2 * (Jw.transpose() * Jw + 1e-12 * MatrixXd::Identity(np, np)).inverse();
    for (long i = 0; i < N; ++i) {
      const double var_cal = Jw.row(i) * cov * Jw.row(i).transpose();  // in units of sig_tot^2
      r_map(i) = r0(i) / std::sqrt(1.0 + var_cal);
    }
  }
  GapMap g;
  g.cells = map_cells(P, r_map, cal.r_si, opt.significance);
  for (std::size_t q = 0; q < g.cells.size(); ++q) {
    const GapCell& c = g.cells[q];
    if (!c.significant) continue;
    g.region.insert(g.region.end(), c.idx.begin(), c.idx.end());
    if (g.worst < 0 || c.z > g.cells[static_cast<std::size_t>(g.worst)].z) g.worst = static_cast<int>(q);
  }
  std::sort(g.region.begin(), g.region.end());
  // held-out baseline: calibration refitted (linearly, around the joint fit) without the held-out condition
  g.e_base = heldout(P, Jw, r0, base_prior(par, cal));
  g.base_gap = rms(g.e_base, P.every);
  g.base_gap_region = rms(g.e_base, g.region);
  for (const auto& idx : P.test) g.condition_gap.push_back(rms(g.e_base, idx));
  return g;
}

// ---- 5. screening: each candidate's fingerprint against the residual (step 4) -------------------------
Screening screen(const Scenario& model, const Problem& P, const Parameters& par, const Noise& nz, const Calibration& cal,
                 const GapMap& g, Predictor& predict, const DiagnoseOptions& opt) {
  const long N = static_cast<long>(P.rows.size());
  Screening s;
  for (const auto& e : scenarios::effects_catalog()) {
    if (!opt.effects.empty() && std::find(opt.effects.begin(), opt.effects.end(), e.name) == opt.effects.end()) continue;
    if (P.command == "impact" ? !e.acts_on_impact : !e.acts_on_hammer) continue;
    s.candidates.push_back(make_candidate(e, model));
  }
  for (const auto& n : opt.effects)
    if (!scenarios::find_effect(n)) {
      std::string all;
      for (const auto& e : scenarios::effects_catalog()) all += (all.empty() ? "" : ", ") + e.name;
      throw InputError("--effects '" + n + "': unknown effect; allowed " + all);
    }
  // no significant gap: nothing to attribute (verdict none)
  s.ran = g.worst >= 0 && !s.candidates.empty();
  if (!s.ran) return s;
  const std::vector<std::string> calib_sets = theta_sets(par, cal.theta);
  const VectorXd& r0 = cal.r;
  const MatrixXd& Jw = cal.Jw;
  const Prior prior = base_prior(par, cal);
  std::vector<Point> fpts;
  for (const auto& e : s.candidates) fpts.push_back({concat(calib_sets, effect_sets(e, e.def)), {}});
  const std::vector<Eval> fev = predict.evaluate("fingerprints", fpts, true);
  // residual after the calibration directions are projected out
  for (std::size_t k = 0; k < s.candidates.size(); ++k) {
    Screen sc;
    sc.k = k;
    sc.refused = fev[k].refused;
    if (!sc.refused.empty()) {
      sc.fp = VectorXd::Zero(N);
      sc.y = cal.y;
      sc.gap_after = g.base_gap;
      sc.gap_after_region = g.base_gap_region;
      s.screens.push_back(sc);
      continue;
    }
    sc.y = fev[k].y;
    sc.fp = nz.white(VectorXd(sc.y - cal.y));
    VectorXd fperp = sc.fp, rperp = r0;
    if (par.theta0.size() > 0) {
      fperp -= Jw * lsq(Jw, sc.fp);
      rperp -= Jw * lsq(Jw, r0);
    }
    sc.fp_norm = fperp.norm() / std::sqrt(static_cast<double>(N));
    const double ff = fperp.squaredNorm(), rr = rperp.squaredNorm(), fr = fperp.dot(rperp);
    sc.cos2 = ff > 0 && rr > 0 ? fr * fr / (ff * rr) : 0.0;
    sc.beta = ff > 0 ? fr / ff : 0.0;
    MatrixXd X(N, Jw.cols() + 1);
    X << Jw, sc.fp;
    const VectorXd e = heldout(P, X, r0, prior);
    sc.gap_after = rms(e, P.every);
    sc.gap_after_region = rms(e, g.region);
    sc.shrink = g.base_gap > 0 ? 1.0 - sc.gap_after / g.base_gap : 0.0;
    s.screens.push_back(sc);
  }
  s.order.resize(s.screens.size());
  std::iota(s.order.begin(), s.order.end(), 0);
  std::sort(s.order.begin(), s.order.end(), [&](std::size_t a, std::size_t b) { return s.screens[a].shrink > s.screens[b].shrink; });
  return s;
}

// held-out residuals e (weighted) against the baseline gaps b, br: the gaps after and the shrinks
void score(Refit& rf, const VectorXd& e, const std::vector<long>& all, const std::vector<long>& reg, double b, double br) {
  rf.gap_after = rms(e, all);
  rf.gap_after_region = rms(e, reg);
  rf.shrink = b > 0 ? 1.0 - rf.gap_after / b : 0.0;
  rf.shrink_region = br > 0 ? 1.0 - rf.gap_after_region / br : 0.0;
  rf.base = b;
  rf.base_region = br;
}

// ---- 6. refit the most likely ones properly (step 4) --------------------------------------------------
// The calibration parameters and the effect's main strength together (Levenberg-Marquardt with real
// ensemble runs, the calibration's prior on theta), from the screen's linear estimate; then, per
// held-out condition, a linear refit of both around that point on the other conditions.  The strength
// is fitted as u, s = s_null + u (s_default - s_null) (u = 1 at the default; a switch, e.g. rotation:
// s = u s_default).  Refitting from the baseline's calibration instead let the calibration keep what it
// had absorbed: a hidden tether drag of 0.85 N with k x 0.86 was calibrated to k x 1.5, mu x 1.5 (both
// bounds) and the drag then fitted to 0.28 N.
Refits refit(const Problem& P, const Parameters& par, const Noise& nz, const Calibration& cal, const GapMap& g,
             const Screening& s, Predictor& predict, const DiagnoseOptions& opt) {
  Refits out;
  if (!s.ran) return out;
  const long N = static_cast<long>(P.rows.size());
  const int C = static_cast<int>(P.cond_names.size());
  const MatrixXd& Jw = cal.Jw;
  const Prior prior = base_prior(par, cal);
  const int ntop = std::min<int>(opt.refit_top, static_cast<int>(s.order.size()));
  const long npl = par.theta0.size();
  for (int q = 0; q < ntop; ++q) {
    const Screen& sc = s.screens[s.order[static_cast<std::size_t>(q)]];
    if (sc.fp_norm < 1e-9) continue;  // no fingerprint in these data
    const Candidate& e = s.candidates[sc.k];
    const bool sw = std::isnan(e.null_value);
    const double s_null = sw ? 0.0 : e.null_value, s_unit = sw ? e.def : e.def - e.null_value;
    double ulo = (e.lo - s_null) / s_unit, uhi = (e.hi - s_null) / s_unit;
    if (ulo > uhi) std::swap(ulo, uhi);
    auto s_of = [&](double u) { return std::clamp(s_null + u * s_unit, e.lo, e.hi); };
    // start: the linear joint fit of the recalibration and the fingerprint's amplitude to all rows
    VectorXd p0(npl + 1);
    {
      MatrixXd X(N, Jw.cols() + 1);
      X << Jw, sc.fp;
      const VectorXd c = recal(X, cal.r, prior);
      p0.head(npl) = cal.theta + c.head(npl);
      p0(npl) = sw ? 1.0 : std::clamp(c(npl), ulo, uhi);
    }
    VectorXd maxstep(npl + 1);
    maxstep << VectorXd::Constant(npl, 0.7), std::max(2.0, std::abs(p0(npl)));
    LmProblem pb = lm_problem(P, par, nz, opt, maxstep);
    pb.lo.resize(npl + 1);
    pb.hi.resize(npl + 1);
    pb.lo << par.lo, ulo;
    pb.hi << par.hi, uhi;
    pb.fd_step = [&](const VectorXd& p) {
      VectorXd hs(p.size());
      theta_steps(par, p, hs);
      const double hu = 0.1 * std::max(1.0, std::abs(p(npl)));
      hs(npl) = p(npl) + hu > uhi ? -hu : hu;
      return hs;
    };
    pb.model = lm_model(predict, "refit " + e.name, pb.iterations,
                        [&](const VectorXd& p) { return concat(theta_sets(par, p.head(npl)), effect_sets(e, s_of(p(npl)))); }, true);
    if (pb.broyden) {
      // what is already run: the calibrated point (u = 0: the effect at its null) and the
      // fingerprint (u = 1, the default strength), so dy/dp = [the calibration's J | y_def - y_cal]
      pb.J0.resize(N, npl + 1);
      pb.J0 << cal.J, VectorXd(sc.y - cal.y);
      VectorXd at0(npl + 1), at1(npl + 1);
      at0 << cal.theta, 0.0;
      at1 << cal.theta, 1.0;
      pb.known = {{at1, sc.y}};
      if (!sw) pb.known.push_back({at0, cal.y});  // a switch's u = 0 is its weakest setting, not "off" (cal.y)
    }
    const LmResult f = lm_fit(pb, p0);
    if (!f.refused.empty()) {
      out.refused[sc.k] = f.refused;
      continue;
    }
    Refit rf;
    rf.k = sc.k;
    rf.theta = f.p.head(npl);
    rf.s_all = s_of(f.p(npl));
    rf.y_all = f.y;
    rf.fit_end = {f.stopped, f.predicted_gain, f.noise_floor};
    rf.fit_log = fit_log(f, [&](const VectorXd& p) {
      auto d = named(par, p);
      d.emplace_back(e.key, s_of(p(npl)));
      return d;
    });
    const MatrixXd Jc = nz.white(f.J);
    const VectorXd rc = nz.white(VectorXd(P.value - f.y));
    Prior pc;
    pc.sigma = par.prior_sigma;
    pc.offset = rf.theta - par.theta0;
    pc.lo = pb.lo - f.p;
    pc.hi = pb.hi - f.p;
    // interval of the strength, one standard deviation in u, the larger of two estimates:
    //  - model-based: Cov = s^2 (J^T J + prior)^-1, s^2 = max(1, chi^2 / dof) (1 + rho) / (1 - rho)
    //    (rho: lag-1 autocorrelation of the refit's residual, correlation_inflation);
    //  - delete-one-condition jackknife over the folds' strengths u_c (fitted without condition c):
    //    var = (C - 1) / C sum_c (u_c - mean u)^2.  It needs no model of the residual: what the data
    //    of one condition pull the strength to, against the others, is the model-reality mismatch
    //    that a least-squares interval assumes away (the conditions are the independent units).
    double sd_model = 0;
    bool chaos_wins = false;
    VectorXd theta_sd_model(npl);
    {
      MatrixXd A = Jc.transpose() * Jc;
      for (long j = 0; j < npl; ++j) A(j, j) += 1.0 / (par.prior_sigma * par.prior_sigma);
      A.diagonal().array() += 1e-12 * (1.0 + A.trace());
      const double dof = std::max(1.0, static_cast<double>(N) - static_cast<double>(npl) - 1.0);
      rf.residual_rho = lag1_rho(P, rc);
      const double s2 = std::max(1.0, rc.squaredNorm() / dof) * correlation_inflation(P, rc);
      const MatrixXd cov = s2 * A.inverse();
      const MatrixXd cov_chaos = chaos_covariance(A, Jc, nz);  // reality is one more packing
      sd_model = std::sqrt(std::max({0.0, cov(npl, npl), cov_chaos(npl, npl)}));
      for (long j = 0; j < npl; ++j) theta_sd_model(j) = std::sqrt(std::max({0.0, cov(j, j), cov_chaos(j, j)}));
      if (cov_chaos(npl, npl) > cov(npl, npl)) chaos_wins = true;
    }
    VectorXd eh = cal.r;
    std::vector<double> u_fold;
    for (int c = 0; c < C; ++c) {
      const std::vector<long>& trn = P.train[static_cast<std::size_t>(c)];
      const VectorXd b = recal(rows_of(Jc, trn), rows_of(rc, trn), pc);
      rf.theta_fold.push_back(rf.theta + b.head(npl));
      u_fold.push_back(f.p(npl) + b(npl));
      rf.s_fold.push_back(s_of(u_fold.back()));
      for (long i : P.test[static_cast<std::size_t>(c)]) eh(i) = rc(i) - Jc.row(i).dot(b);
    }
    double sd_jk = 0;
    if (C >= 2) {
      const double mean = std::accumulate(u_fold.begin(), u_fold.end(), 0.0) / C;
      for (double u : u_fold) sd_jk += (u - mean) * (u - mean);
      sd_jk = std::sqrt((C - 1.0) / C * sd_jk);
    }
    const double sd = std::max(sd_model, sd_jk);
    rf.interval_from = sd_jk > sd_model ? "jackknife" : chaos_wins ? "bed-to-bed" : "model";
    rf.s_lo = std::min(s_of(f.p(npl) - sd), s_of(f.p(npl) + sd));
    rf.s_hi = std::max(s_of(f.p(npl) - sd), s_of(f.p(npl) + sd));
    rf.s_lo2 = std::min(s_of(f.p(npl) - 2 * sd), s_of(f.p(npl) + 2 * sd));
    rf.s_hi2 = std::max(s_of(f.p(npl) - 2 * sd), s_of(f.p(npl) + 2 * sd));
    // the calibration fitted with it: the same two estimates per log parameter
    rf.theta_sd = theta_sd_model;
    if (C >= 2)
      for (long j = 0; j < npl; ++j) {
        double mean = 0, v = 0;
        for (const VectorXd& t : rf.theta_fold) mean += t(j) / C;
        for (const VectorXd& t : rf.theta_fold) v += (t(j) - mean) * (t(j) - mean);
        rf.theta_sd(j) = std::max(rf.theta_sd(j), std::sqrt((C - 1.0) / C * v));
      }
    rf.e_heldout = eh;
    rf.heldout_rho = lag1_rho(P, eh);
    score(rf, eh, P.every, g.region, g.base_gap, g.base_gap_region);
    out.refits.push_back(rf);
  }
  std::sort(out.refits.begin(), out.refits.end(), [](const Refit& a, const Refit& b) { return a.shrink > b.shrink; });
  return out;
}

// ---- 7. held-out verification with real runs (step 4) ---------------------------------------------
// Every refitted candidate: each held-out condition at the parameters fitted without it (baseline:
// calibration refitted on the other conditions; effect: its strength and the recalibration fitted on
// the other conditions), no linearisation left in these numbers; the ranking is then by these
// verified shrinks (the linearised held-out baseline is optimistic, so a verified entry and an
// unverified one are not comparable: verifying only the first let a candidate whose linear numbers
// were best win over a better one, e.g. hull friction over a hidden overburden).  Then the best pair,
// at their joint-fit strengths.
Verification verify(const Problem& P, const Parameters& par, const Noise& nz, const Calibration& cal, const GapMap& g,
                    const Screening& s, const Refits& rfs, Predictor& predict) {
  Verification v;
  v.base = g.base_gap;
  v.base_region = g.base_gap_region;
  v.refits = rfs.refits;
  if (!s.ran) return v;
  const int C = static_cast<int>(P.cond_names.size());
  const std::size_t np = par.names.size();
  const Prior prior = base_prior(par, cal);
  std::vector<Refit>& refits = v.refits;
  if (!refits.empty()) {
    std::vector<Point> vpts;  // C points per entry (baseline first), each one held-out condition
    for (int c = 0; c < C; ++c) {
      const std::vector<long>& trn = P.train[static_cast<std::size_t>(c)];
      const VectorXd b0 = np ? recal(rows_of(cal.Jw, trn), rows_of(cal.r, trn), prior) : VectorXd();
      vpts.push_back({theta_sets(par, np ? VectorXd(cal.theta + b0) : cal.theta), {c}});
    }
    for (const Refit& rf : refits)
      for (int c = 0; c < C; ++c) {
        vpts.push_back({concat(theta_sets(par, rf.theta_fold[static_cast<std::size_t>(c)]),
                               effect_sets(s.candidates[rf.k], rf.s_fold[static_cast<std::size_t>(c)])),
                        {c}});
      }
    const std::vector<Eval> vev = predict.evaluate("held-out check", vpts, true);
    auto refused_in = [&](std::size_t from) {
      for (int c = 0; c < C; ++c)
        if (!vev[from + static_cast<std::size_t>(c)].refused.empty()) return true;
      return false;
    };
    // held-out residuals of the points [from, from + C), one per held-out condition
    auto heldout_runs = [&](std::size_t from) {
      VectorXd e = cal.r;
      for (int c = 0; c < C; ++c) {
        const VectorXd wr = nz.white(VectorXd(P.value - vev[from + static_cast<std::size_t>(c)].y));  // block-diagonal: c's rows are c's own
        for (long i : P.test[static_cast<std::size_t>(c)]) e(i) = wr(i);
      }
      return e;
    };
    if (!refused_in(0)) {
      const VectorXd eb = heldout_runs(0);
      v.e_base = eb;
      v.base = rms(eb, P.every);
      v.base_region = rms(eb, g.region);
      for (std::size_t q = 0; q < refits.size(); ++q) {
        const std::size_t from = static_cast<std::size_t>(C) * (q + 1);
        if (refused_in(from)) continue;
        Refit& rf = refits[q];
        const VectorXd ea = heldout_runs(from);
        rf.verified = true;
        rf.e_heldout = ea;
        rf.heldout_rho = lag1_rho(P, ea);
        score(rf, ea, P.every, g.region, v.base, v.base_region);
      }
      std::stable_sort(refits.begin(), refits.end(), [](const Refit& a, const Refit& b) {
        return a.verified != b.verified ? a.verified : a.shrink > b.shrink;
      });
    }
  }
  // the best pair, at their joint-fit strengths (with the best entry's calibration)
  if (refits.size() >= 2 && refits[0].shrink > 0 && refits[1].shrink > 0) {
    const Candidate &a = s.candidates[refits[0].k], &b = s.candidates[refits[1].k];
    const Eval ep = predict.evaluate("pair", {{concat(concat(theta_sets(par, refits[0].theta), effect_sets(a, refits[0].s_all)), effect_sets(b, refits[1].s_all)), {}}}, true).front();
    if (ep.refused.empty()) {
      const VectorXd e = heldout(P, cal.Jw, nz.white(VectorXd(P.value - ep.y)), prior);
      const double gap = rms(e, P.every);
      Pair pr;
      pr.a = refits[0].k;
      pr.b = refits[1].k;
      pr.s_a = refits[0].s_all;
      pr.s_b = refits[1].s_all;
      pr.gap_before = g.base_gap;
      pr.gap_after = gap;
      pr.shrink = g.base_gap > 0 ? 1 - gap / g.base_gap : 0.0;
      pr.better_than_best_single = gap < refits[0].gap_after;
      v.pair = pr;
    }
  }
  return v;
}

// ---- 8. the nested held-out check (step 5; diagnose.hpp NestedCheck) --------------------------------
// The ranking above chooses its best entry with every condition in view: the held-out numbers of that
// entry are those of a choice that saw the held-out condition.  Here the choice itself is made inside
// each fold.  What stays outside: the point every linear fold fit is made around (the fit to all
// conditions), as in steps 3 and 4; the verification runs remove that linearisation from the
// prediction, not from the fitted values.
namespace {
// the rows of the conditions in `conds`
std::vector<long> rows_of_conds(const Problem& P, const std::vector<int>& conds) {
  std::vector<long> out;
  for (int c : conds) out.insert(out.end(), P.rows_in[static_cast<std::size_t>(c)].begin(), P.rows_in[static_cast<std::size_t>(c)].end());
  std::sort(out.begin(), out.end());
  return out;
}

// The held-out gap of the linear model r ~ X b within the conditions `conds` only: each of them
// predicted from the others (in sample when there is one).
double inner_gap(const Problem& P, const MatrixXd& X, const VectorXd& r, const std::vector<int>& conds, const Prior& pr) {
  const std::vector<long> all = rows_of_conds(P, conds);
  VectorXd e = r;
  if (conds.size() < 2) {
    const VectorXd b = recal(rows_of(X, all), rows_of(r, all), pr);
    for (long i : all) e(i) = r(i) - X.row(i).dot(b);
    return rms(e, all);
  }
  for (int d : conds) {
    std::vector<int> others;
    for (int c : conds)
      if (c != d) others.push_back(c);
    const std::vector<long> trn = rows_of_conds(P, others);
    const VectorXd b = recal(rows_of(X, trn), rows_of(r, trn), pr);
    for (long i : P.rows_in[static_cast<std::size_t>(d)]) e(i) = r(i) - X.row(i).dot(b);
  }
  return rms(e, all);
}
}  // namespace

NestedCheck nested_check(const Problem& P, const Parameters& par, const Noise& nz, const Calibration& cal, const GapMap& g,
                         const Screening& s, const Verification& v, Predictor& predict, const DiagnoseOptions& opt) {
  NestedCheck out;
  const int C = static_cast<int>(P.cond_names.size());
  if (!s.ran || P.in_sample || C < 2 || !opt.nested) return out;
  out.ran = true;
  const long N = static_cast<long>(P.rows.size());
  const long np = par.theta0.size();
  const Prior prior = base_prior(par, cal);
  const VectorXd& r0 = cal.r;
  const VectorXd e_base = v.e_base.size() == N ? v.e_base : g.e_base;
  out.before = rms(e_base, P.every);
  VectorXd e = e_base;
  std::vector<Point> pts;             // folds whose choice no verification run covers
  std::vector<int> pts_fold;
  for (int c = 0; c < C; ++c) {
    std::vector<int> others;
    for (int q = 0; q < C; ++q)
      if (q != c) others.push_back(q);
    FoldChoice fc;
    fc.cond = c;
    fc.inner_before = inner_gap(P, cal.Jw, r0, others, prior);
    double best = 1e300;
    std::size_t kbest = s.screens.size();
    for (std::size_t k = 0; k < s.screens.size(); ++k) {
      const Screen& sc = s.screens[k];
      if (!sc.refused.empty() || sc.fp_norm < 1e-9) continue;
      MatrixXd X(N, cal.Jw.cols() + 1);
      X << cal.Jw, sc.fp;
      const double gk = inner_gap(P, X, r0, others, prior);
      if (gk < best) { best = gk; kbest = k; }
    }
    fc.inner_after = kbest < s.screens.size() ? best : fc.inner_before;
    // the fold's choice is the alternative with the smallest inner held-out gap, the baseline among them
    // (model selection by cross-validation); the verdict's bars then judge the outer result once.  A bar
    // inside as well (shrink >= min_shrink) judged twice: a tether drag of twice its smallest detectable
    // strength, named with an outer shrink of 0.49, had inner shrinks 0.28 and 0.27 in two folds and so
    // came out "unexplained"
    const bool closes = kbest < s.screens.size() && best < fc.inner_before;
    if (closes) {
      const Candidate& cand = s.candidates[kbest];
      fc.effect = cand.name;
      const Refit* rf = nullptr;
      for (const Refit& x : v.refits)
        if (x.k == kbest && x.verified) rf = &x;
      if (rf) {  // its verification run of condition c, at the strength and calibration fitted without c
        fc.from_verification = true;
        fc.strength = rf->s_fold[static_cast<std::size_t>(c)];
        for (long i : P.rows_in[static_cast<std::size_t>(c)]) e(i) = rf->e_heldout(i);
      } else {   // the fold's own linear fit of (calibration, amplitude) on the other conditions, run at c
        MatrixXd X(N, cal.Jw.cols() + 1);
        X << cal.Jw, s.screens[kbest].fp;
        const std::vector<long> trn = rows_of_conds(P, others);
        const VectorXd b = recal(rows_of(X, trn), rows_of(r0, trn), prior);
        fc.strength = std::isnan(cand.null_value) ? cand.def
                                                  : std::clamp(cand.null_value + b(np) * (cand.def - cand.null_value), cand.lo, cand.hi);
        pts.push_back({concat(theta_sets(par, VectorXd(cal.theta + b.head(np))), effect_sets(cand, fc.strength)), {c}});
        pts_fold.push_back(c);
      }
    }
    out.folds.push_back(fc);
  }
  if (!pts.empty()) {
    const std::vector<Eval> ev = predict.evaluate("nested held-out check", pts, true);
    for (std::size_t q = 0; q < pts.size(); ++q) {
      const int c = pts_fold[q];
      FoldChoice& fc = out.folds[static_cast<std::size_t>(c)];
      if (!ev[q].refused.empty()) {  // the model refused the fold's choice: that fold predicts with the baseline
        fc.effect += " (refused by the model: " + ev[q].refused + ")";
        continue;
      }
      const VectorXd wr = nz.white(VectorXd(P.value - ev[q].y));
      for (long i : P.rows_in[static_cast<std::size_t>(c)]) e(i) = wr(i);
    }
  }
  out.after = rms(e, P.every);
  out.shrink = out.before > 0 ? 1.0 - out.after / out.before : 0.0;
  const std::string top = !v.refits.empty() && v.refits.front().verified ? s.candidates[v.refits.front().k].name : "";
  for (const FoldChoice& fc : out.folds) out.agree += !top.empty() && fc.effect == top;
  return out;
}

// ---- 8. the verdict and the ranking it is judged on (step 5) ------------------------------------------
std::string short_key(const std::string& key) { return key.substr(key.rfind('.') + 1); }

Verdict judge(const Problem& P, const Parameters& par, const GapMap& g, const Screening& s, const Refits& rfs, const Verification& v,
              const NestedCheck& nested, const DiagnoseOptions& opt) {
  Verdict out;
  out.significance = opt.significance;
  out.min_shrink = opt.min_shrink;
  out.max_gap_after = opt.max_gap_after;
  out.ambiguity_dchi2 = opt.ambiguity_dchi2;
  if (!s.ran) return out;  // no significant gap (or no candidate): none
  auto entry = [&](const Candidate& e, double strength, const HeldOutGaps& gaps, double fp_rms, std::string method) {
    RankedEffect r;
    r.effect = e.name;
    r.param = short_key(e.key);
    r.strength = strength;
    r.gaps = gaps;
    r.fingerprint_rms = fp_rms;
    r.method = std::move(method);
    return r;
  };
  for (const Refit& rf : v.refits) {
    RankedEffect r = entry(s.candidates[rf.k], rf.s_all,
                           {rf.base, rf.gap_after, rf.shrink, rf.base_region, rf.gap_after_region, rf.shrink_region},
                           s.screens[rf.k].fp_norm, "refit");
    r.refitted = true;
    r.interval = {rf.s_lo, rf.s_hi, rf.s_lo2, rf.s_hi2, rf.residual_rho, rf.interval_from};
    r.fold_strengths = rf.s_fold;
    r.calibration = named(par, rf.theta);
    for (std::size_t q = 0; q < par.names.size(); ++q) {
      const long j = static_cast<long>(q);
      r.calibration_interval.push_back({par.names[q], {std::exp(rf.theta(j) - rf.theta_sd(j)), std::exp(rf.theta(j) + rf.theta_sd(j))}});
    }
    r.fit_iterations = rf.fit_log;
    r.fit_end = rf.fit_end;
    r.verified_with_runs = rf.verified;
    out.ranking.push_back(r);
  }
  std::set<std::size_t> refitted;
  for (const auto& rf : v.refits) refitted.insert(rf.k);
  for (std::size_t o : s.order) {
    const Screen& sc = s.screens[o];
    if (refitted.count(sc.k)) continue;
    const Candidate& e = s.candidates[sc.k];
    // the screen's linear amplitude beta as a strength (a switch: its default)
    const double strength = std::isnan(e.null_value) ? e.def : std::clamp(e.null_value + sc.beta * (e.def - e.null_value), e.lo, e.hi);
    const std::string method = !sc.refused.empty()       ? "refused by the model: " + sc.refused
                               : rfs.refused.count(sc.k) ? "screen (linear fingerprint); the refit was refused by the model: " + rfs.refused.at(sc.k)
                               : sc.fp_norm < 1e-9       ? "no fingerprint in these data"
                                                         : "screen (linear fingerprint)";
    out.ranking.push_back(entry(e, strength, {g.base_gap, sc.gap_after, sc.shrink, g.base_gap_region, sc.gap_after_region, 0.0},
                                sc.fp_norm, method));
  }
  // "effect" only when the best candidate closes the gap: it shrinks the held-out gap by min_shrink
  // AND leaves at most max_gap_after (RMS / sigma; 2 is the RMS bar of a significant gap cell).  A
  // candidate that only halves a large gap (an out-of-library cause partly mimicked, e.g. eta_t x4
  // fitted by overburden 29 N/m, after 2.6) leaves the gap open: unexplained.
  // The nested check (the choice made inside every fold) must pass the same shrink: the best entry's
  // own held-out numbers come from a choice that saw the held-out condition.
  const auto& best = v.refits;
  auto closes = [&](const Refit& rf) { return rf.shrink >= opt.min_shrink && rf.gap_after <= opt.max_gap_after; };
  const bool nested_ok = !nested.ran || nested.shrink >= opt.min_shrink;
  out.verdict = (!best.empty() && closes(best.front()) && nested_ok) ? "effect" : "unexplained";
  // ambiguous: the runner-up (verified too) closes the gap about as well, its held-out chi^2 within
  // ambiguity_dchi2 of the best's in effective independent rows (diagnose.hpp, Verdict)
  if (best.size() >= 2 && best[0].verified && best[1].verified) {
    const double n = static_cast<double>(P.rows.size());
    const double rho = std::clamp(best[0].heldout_rho, 0.0, 0.99);
    out.runner_up = s.candidates[best[1].k].name;
    out.runner_up_dchi2 = n * (1.0 - rho) / (1.0 + rho) * (best[1].gap_after * best[1].gap_after - best[0].gap_after * best[0].gap_after);
    if (out.verdict == "effect" && closes(best[1]) && out.runner_up_dchi2 < opt.ambiguity_dchi2) out.verdict = "ambiguous";
  }
  return out;
}

// The factor on (s_def - s_null) that makes a cell significant: a cell whose data give chi^2/n = X
// (below the bars) and whose recalibrated trace adds m = mean(l^2) there passes both bars when
// X + m_needed > 4 and (X + m_needed - 1) / sqrt(2 / n_eff) > significance; the trace grows linearly
// with the strength, m quadratically, so the factor is sqrt(m_needed / m).  Infinity: no cell sees it.
double detect_factor(double m, double chi2n, double neff, double significance) {
  if (m <= 0.0) return std::numeric_limits<double>::infinity();
  const double need = std::max({4.0 - chi2n, 1.0 + significance * std::sqrt(2.0 / neff) - chi2n, 1e-6});
  return std::sqrt(need / m);
}

// m_c: the mean over a cell's rows of the recalibrated trace l, deflated as the gap map deflates
double cell_trace(const VectorXd& left, const VectorXd& deflate, const GapCell& c) {
  double m = 0.0;
  for (const long i : c.idx) m += std::pow(left(i) * deflate(i), 2);
  return m / static_cast<double>(std::max<std::size_t>(1, c.idx.size()));
}

double strength_at(const Candidate& e, double factor) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(factor)) return nan;
  if (std::isnan(e.null_value)) return factor <= 1.0 ? e.def : nan;  // a switch: on is seen or not
  return e.null_value + (e.def - e.null_value) * factor;
}

// Which one extra condition would lower each effect's smallest detectable strength most
// (ExtraCondition, diagnose.hpp: 10b).  `fps` and `deflate` are the data rows' fingerprints and
// deflation of the Sensitivity stage; `pr` its recalibration prior.
void extra_conditions(const Scenario& model, const Problem& P, const Parameters& par, const Calibration& cal, const Noise& nz,
                      const GapMap& gaps, const std::vector<Candidate>& cands, const std::vector<VectorXd>& fps,
                      const VectorXd& deflate, const Prior& pr, const DiagnoseOptions& opt, Sensitivity& out) {
  if (P.cond_names.empty()) return;
  // the controls varied, from the data's first condition
  const std::vector<std::pair<std::string, double>> controls =
      P.command == "impact" ? std::vector<std::pair<std::string, double>>{{"penetrator.speed", 0.5}, {"penetrator.speed", 2.0},
                                                                         {"penetrator.mass", 0.5}, {"penetrator.mass", 2.0}}
                            : std::vector<std::pair<std::string, double>>{{"mole.stroke", 0.7}, {"mole.stroke", 1.4}, {"mole.initial_depth", 1.5}};
  const std::string text = model.to_toml();
  const Scenario s0 = Scenario::from_string(text, P.cond_sets[0], "diagnose");
  std::vector<Scenario> conds;
  for (const auto& cs : P.cond_sets) conds.push_back(Scenario::from_string(text, cs, "diagnose"));
  const long N = static_cast<long>(P.rows.size()), np = par.theta0.size();
  const std::vector<long>& tmpl = P.rows_in[0];
  const long n_o = static_cast<long>(tmpl.size());
  const double rho = std::clamp(lag1_rho(P, cal.r), 0.0, 0.99);
  const double neff_o = std::max(1.0, static_cast<double>(n_o) * (1 - rho) / (1 + rho));
  VectorXd hs(np);
  theta_steps(par, cal.theta, hs);
  const std::vector<std::string> calib_sets = theta_sets(par, cal.theta);
  for (const auto& [key, factor] : controls) {
    const double v = factor * s0.f(key);
    if (!(v > 0.0)) continue;
    // a condition the data already have is no extra one
    bool have = false;
    for (const Scenario& c : conds) have = have || std::abs(c.f(key) - v) <= 1e-9 * std::abs(v);
    if (have) continue;
    ExtraCondition xc;
    xc.set = key + "=" + fmt(v);
    // its problem: the first condition's rows and times under the changed control
    Problem P2;
    P2.command = P.command;
    P2.max_depth = P.max_depth;
    P2.nbands = P.nbands;
    P2.cond_names = {xc.set};
    P2.cond_sets = {P.cond_sets[0]};
    P2.cond_sets[0].push_back(xc.set);
    P2.noise = {P.noise[0]};
    P2.noise_estimated = {P.noise_estimated[0]};
    P2.phase_times = {P.phase_times[0]};
    P2.rows_in.assign(1, {});
    for (long k = 0; k < n_o; ++k) {
      Row r = P.rows[static_cast<std::size_t>(tmpl[static_cast<std::size_t>(k)])];
      r.cond = 0;
      P2.rows.push_back(r);
      P2.rows_in[0].push_back(k);
      P2.every.push_back(k);
    }
    P2.value = VectorXd::Zero(n_o);
    P2.sigma = VectorXd::Ones(n_o);
    std::vector<Eval> ev;
    try {
      Predictor pre(model, P2, opt);
      std::vector<Point> pts{{calib_sets, {}}};
      for (long j = 0; j < np; ++j) {
        VectorXd q = cal.theta;
        q(j) += hs(j);
        pts.push_back({theta_sets(par, q), {}});
      }
      for (const Candidate& e : cands) pts.push_back({concat(calib_sets, effect_sets(e, e.def)), {}});
      ev = pre.evaluate("extra condition " + xc.set, pts, true);
      out.extra_runs += pre.runs_done();
    } catch (const InputError& e) {
      xc.refused = e.what();
    }
    if (xc.refused.empty() && !ev.front().refused.empty()) xc.refused = ev.front().refused;
    for (long j = 0; xc.refused.empty() && j < np; ++j)
      if (!ev[static_cast<std::size_t>(1 + j)].refused.empty()) xc.refused = ev[static_cast<std::size_t>(1 + j)].refused;
    out.options.push_back(xc);
    if (!xc.refused.empty()) continue;
    const VectorXd& y0 = ev.front().y;
    MatrixXd J(N + n_o, np);
    J.topRows(N) = cal.Jw;
    // the new rows take the first condition's weights (its whitening, with the bed-to-bed covariance)
    for (long j = 0; j < np; ++j) J.block(N, j, n_o, 1) = nz.white_on(tmpl, VectorXd(ev[static_cast<std::size_t>(1 + j)].y - y0)) / hs(j);
    for (std::size_t k = 0; k < cands.size(); ++k) {
      HiddenEffect& h = out.effects[k];
      const Eval& ek = ev[1 + static_cast<std::size_t>(np) + k];
      if (!h.refused.empty() || !ek.refused.empty()) continue;
      VectorXd d(N + n_o);
      d.head(N) = fps[k];
      d.tail(n_o) = nz.white_on(tmpl, VectorXd(ek.y - y0));
      const VectorXd b = recal(J, d, pr);
      const VectorXd left = np > 0 ? VectorXd(d - J * b) : d;
      double f = std::numeric_limits<double>::infinity();
      for (const GapCell& c : gaps.cells) {
        f = std::min(f, detect_factor(cell_trace(left, deflate, c), c.chi2n, c.neff, opt.significance));
      }
      // the new condition's own cell: no data there yet, so chi^2/n = 1 (the noise alone)
      f = std::min(f, detect_factor(left.tail(n_o).squaredNorm() / static_cast<double>(n_o), 1.0, neff_o, opt.significance));
      const double mds = strength_at(cands[k], f);
      if (std::isnan(mds)) continue;
      const bool better = std::isnan(h.min_detectable) || std::abs(mds - cands[k].null_value) < std::abs(h.min_detectable - cands[k].null_value);
      const bool best_yet = h.extra_condition.empty() || std::abs(mds - cands[k].null_value) < std::abs(h.extra_min_detectable - cands[k].null_value);
      if (better && best_yet) {
        h.extra_condition = xc.set;
        h.extra_min_detectable = mds;
        const double dd = d.squaredNorm();
        h.extra_absorbed = dd > 0 ? 1.0 - left.squaredNorm() / dd : 0.0;
      }
    }
  }
}

// What could hide behind a "none" (the Sensitivity stage, diagnose.hpp).  The fingerprints come from
// the screening when it ran, otherwise from one evaluation of every candidate at its default strength
// on the calibrated point (the screening's own runs).
Sensitivity sensitivity(const Scenario& model, const Problem& P, const Parameters& par, const Noise& nz,
                        const Calibration& cal, const GapMap& gaps, const Screening& s, Predictor& predict,
                        const DiagnoseOptions& opt) {
  Sensitivity out;
  out.ran = true;
  std::vector<Candidate> cands = s.candidates;
  std::vector<VectorXd> fps;
  std::vector<std::string> refused;
  if (s.ran) {
    for (const Screen& sc : s.screens) {
      fps.push_back(sc.fp);
      refused.push_back(sc.refused);
    }
  } else {
    if (cands.empty())
      for (const auto& e : scenarios::effects_catalog()) {
        if (!opt.effects.empty() && std::find(opt.effects.begin(), opt.effects.end(), e.name) == opt.effects.end()) continue;
        if (P.command == "impact" ? !e.acts_on_impact : !e.acts_on_hammer) continue;
        cands.push_back(make_candidate(e, model));
      }
    const std::vector<std::string> calib_sets = theta_sets(par, cal.theta);
    std::vector<Point> pts;
    for (const auto& e : cands) pts.push_back({concat(calib_sets, effect_sets(e, e.def)), {}});
    const std::vector<Eval> ev = predict.evaluate("detectability", pts, true);
    for (std::size_t k = 0; k < cands.size(); ++k) {
      refused.push_back(ev[k].refused);
      fps.push_back(ev[k].refused.empty() ? nz.white(VectorXd(ev[k].y - cal.y))
                                          : VectorXd::Zero(static_cast<long>(P.rows.size())));
    }
  }
  Prior pr;
  pr.sigma = par.prior_sigma;
  pr.offset = VectorXd::Zero(par.theta0.size());
  // the gap map's deflation of each row by the calibration's own uncertainty (map_gaps)
  const long N = static_cast<long>(P.rows.size()), np = par.theta0.size();
  VectorXd deflate = VectorXd::Ones(N);
  if (np > 0) {
    const double dof = std::max(1.0, static_cast<double>(N - np));
    const double s2 = std::max(1.0, cal.r.squaredNorm() / dof);
    const MatrixXd cov = s2 * (cal.Jw.transpose() * cal.Jw + 1e-12 * MatrixXd::Identity(np, np)).inverse();
    for (long i = 0; i < N; ++i) deflate(i) = 1.0 / std::sqrt(1.0 + cal.Jw.row(i) * cov * cal.Jw.row(i).transpose());
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const Candidate& e = cands[k];
    HiddenEffect h;
    h.effect = e.name;
    h.param = e.key.substr(e.key.rfind('.') + 1);
    h.null_strength = e.null_value;
    h.default_strength = e.def;
    h.refused = refused[k];
    const VectorXd& d = fps[k];
    const VectorXd b = recal(cal.Jw, d, pr);
    const VectorXd left = b.size() > 0 ? VectorXd(d - cal.Jw * b) : d;
    const double dd = d.squaredNorm();
    h.absorbed = dd > 0 ? 1.0 - left.squaredNorm() / dd : 0.0;
    double most = 0.0;
    for (long j = 0; j < b.size(); ++j)
      if (const double c = (cal.Jw.col(j) * b(j)).norm(); c > most) {
        most = c;
        h.partner = par.names[static_cast<std::size_t>(j)];
      }
    // per cell: the mean squared trace at the default, and the factor on the strength that makes it significant
    double factor = std::numeric_limits<double>::infinity();
    for (const GapCell& c : gaps.cells) {
      const double m = cell_trace(left, deflate, c);
      // this cell's chi^2/n in these data is c.chi2n (below both bars: a "none"); the effect adds m
      const double z = m / std::sqrt(2.0 / c.neff);
      if (z > h.cell_z_default) {
        h.cell_z_default = z;
        const std::array<double, 2> band = depth_band(P, c.band);
        char mmb[64];
        std::snprintf(mmb, sizeof mmb, "%.1f-%.1f mm", 1e3 * band[0], 1e3 * band[1]);
        h.cell = std::string(observable_name(c.obs)) + " / " + phase_name(P, c.phase) + " / " + mmb;
      }
      factor = std::min(factor, detect_factor(m, c.chi2n, c.neff, opt.significance));
    }
    h.min_detectable = h.refused.empty() ? strength_at(e, factor) : nan;
    h.beyond_range = !std::isnan(e.null_value) && !std::isnan(h.min_detectable) && (h.min_detectable > e.hi || h.min_detectable < e.lo);
    out.effects.push_back(h);
  }
  if (opt.extra_conditions) extra_conditions(model, P, par, cal, nz, gaps, cands, fps, deflate, pr, opt, out);
  return out;
}

}  // namespace

// data -> noise -> calibration -> gap map -> screening -> refit -> held-out verification -> nested check -> verdict
// (docs/diagnosis.md, steps 1-7); every stage reads only what the earlier ones produced.
Diagnosis diagnose(const Scenario& model, const Dataset& data, const DiagnoseOptions& opt) {
  Diagnosis d;
  d.problem = build_problem(data, opt.max_samples);
  Predictor predict(model, d.problem, opt);
  d.parameters = parameter_space(model, opt);
  d.noise = bed_to_bed_scatter(d.problem, d.parameters, predict, opt.bed_covariance);
  predict.set_weights(d.noise.w);  // the nuisance (if any) is profiled with the same weights as everything else
  d.calibration = calibrate(d.problem, d.parameters, d.noise, predict, opt);
  d.nuisance = opt.nuisance;
  if (opt.nuisance.any()) {  // the calibrated baseline's nuisance per condition (its runs are in memory: no new run)
    const Eval e = predict.evaluate("nuisance", {{theta_sets(d.parameters, d.calibration.theta), {}}}, false).front();
    for (const auto& nu : e.nuisance) {
      d.nuisance_fit.depth_offset.push_back(nu[0]);
      d.nuisance_fit.time_origin.push_back(nu[1]);
    }
  }
  d.gaps = map_gaps(d.problem, d.parameters, d.calibration, opt);
  d.screening = screen(model, d.problem, d.parameters, d.noise, d.calibration, d.gaps, predict, opt);
  d.refits = refit(d.problem, d.parameters, d.noise, d.calibration, d.gaps, d.screening, predict, opt);
  d.verification = verify(d.problem, d.parameters, d.noise, d.calibration, d.gaps, d.screening, d.refits, predict);
  d.nested = nested_check(d.problem, d.parameters, d.noise, d.calibration, d.gaps, d.screening, d.verification, predict, opt);
  d.verdict = judge(d.problem, d.parameters, d.gaps, d.screening, d.refits, d.verification, d.nested, opt);
  if (d.verdict.verdict == "none" && opt.what_could_hide)
    d.sensitivity = sensitivity(model, d.problem, d.parameters, d.noise, d.calibration, d.gaps, d.screening, predict, opt);
  if (opt.nuisance.any() && !d.verification.refits.empty() && !d.verdict.ranking.empty() && d.verdict.ranking[0].refitted) {
    // the nuisance under the best entry, fitted with it (the baseline's has absorbed what it could of the gap)
    const Refit& rf = d.verification.refits.front();
    const Candidate& cand = d.screening.candidates[rf.k];
    if (cand.name == d.verdict.ranking[0].effect) {
      const Eval e = predict.evaluate("nuisance", {{concat(theta_sets(d.parameters, rf.theta), effect_sets(cand, rf.s_all)), {}}}, true).front();
      if (e.refused.empty()) {
        d.nuisance_best.effect = cand.name;
        for (const auto& nu : e.nuisance) {
          d.nuisance_best.depth_offset.push_back(nu[0]);
          d.nuisance_best.time_origin.push_back(nu[1]);
        }
      }
    }
  }
  d.model_runs = predict.runs_done();
  d.runs_by_stage = predict.runs_by_stage();
  d.broyden = opt.broyden;
  d.noise_stop = opt.noise_stop;
  d.sim_wall_s = predict.sim_wall_s();
  return d;
}

std::vector<Series> overlay_series(const Diagnosis& d) {
  const Problem& P = d.problem;
  const VectorXd& y0 = d.calibration.y;
  const VectorXd& y_best = d.verification.refits.empty() ? y0 : d.verification.refits.front().y_all;
  std::vector<Series> out;
  for (std::size_t c = 0; c < P.cond_names.size(); ++c) {
    Series s;
    s.name = P.cond_names[c];
    for (long i : P.test[c]) {
      if (P.rows[static_cast<std::size_t>(i)].obs != kDepth) continue;
      s.t.push_back(P.rows[static_cast<std::size_t>(i)].t);
      s.data.push_back(P.value(i));
      s.baseline.push_back(y0(i));
      s.best.push_back(y_best(i));
    }
    out.push_back(s);
  }
  return out;
}

RowBasis row_basis(const Diagnosis& d) {
  const Problem& P = d.problem;
  const long N = static_cast<long>(P.rows.size());
  const MatrixXd& Jw = d.calibration.Jw;
  RowBasis B;
  for (long i = 0; i < N; ++i) {
    const Row& r = P.rows[static_cast<std::size_t>(i)];
    B.cond.push_back(r.cond);
    B.obs.push_back(r.obs);
    B.phase.push_back(r.phase);
    B.band.push_back(r.band);
    B.t.push_back(r.t);
    B.h.push_back(r.h);
    B.weight.push_back(d.noise.w(i));
  }
  for (long q = 0; q < Jw.cols(); ++q) B.J.emplace_back(Jw.col(q).data(), Jw.col(q).data() + N);
  if (d.noise.covariance) B.whiten = [noise = d.noise](const VectorXd& x) { return noise.white(x); };
  B.prior_sigma = d.parameters.prior_sigma;
  for (long q = 0; q < d.parameters.theta0.size(); ++q) {
    B.lo.push_back(d.parameters.lo(q) - d.parameters.theta0(q));
    B.hi.push_back(d.parameters.hi(q) - d.parameters.theta0(q));
  }
  return B;
}

namespace {
// argmin |d - J b|^2 + |o + b|^2 / sigma^2 (no prior term when sigma <= 0) subject to lo <= o + b <= hi
// (bounds where given): a convex quadratic in a few variables, solved exactly by trying every
// combination of free / at-lower / at-upper parameters (3^p, p = the calibration parameters)
VectorXd bounded_recal(const MatrixXd& J, const VectorXd& d, const VectorXd& o, double sigma, const std::vector<double>& lo,
                       const std::vector<double>& hi) {
  const long p = J.cols();
  const double ip = sigma > 0 ? 1.0 / (sigma * sigma) : 0.0;
  const bool bounded = static_cast<long>(lo.size()) == p && static_cast<long>(hi.size()) == p;
  auto cost = [&](const VectorXd& b) { return (d - J * b).squaredNorm() + ip * (o + b).squaredNorm(); };
  auto feasible = [&](const VectorXd& b) {
    if (!bounded) return true;
    for (long j = 0; j < p; ++j)
      if (o(j) + b(j) < lo[static_cast<std::size_t>(j)] - 1e-12 || o(j) + b(j) > hi[static_cast<std::size_t>(j)] + 1e-12) return false;
    return true;
  };
  long combos = 1;
  for (long j = 0; j < (bounded ? p : 0); ++j) combos *= 3;
  VectorXd best = VectorXd::Zero(p);
  double best_cost = 1e300;
  for (long m = 0; m < combos; ++m) {
    VectorXd b = VectorXd::Zero(p);
    std::vector<long> freev;
    long code = m;
    for (long j = 0; j < p; ++j) {
      const long state = bounded ? code % 3 : 0;
      code /= 3;
      if (state == 0) freev.push_back(j);
      else b(j) = (state == 1 ? lo[static_cast<std::size_t>(j)] : hi[static_cast<std::size_t>(j)]) - o(j);
    }
    if (!freev.empty()) {  // the free parameters by least squares given the fixed ones
      const long nf = static_cast<long>(freev.size());
      MatrixXd Jf(J.rows(), nf);
      VectorXd of(nf);
      for (long q = 0; q < nf; ++q) {
        Jf.col(q) = J.col(freev[static_cast<std::size_t>(q)]);
        of(q) = o(freev[static_cast<std::size_t>(q)]);
      }
      const VectorXd rhs0 = d - J * b;
      MatrixXd A = Jf.transpose() * Jf;
      A.diagonal().array() += ip + 1e-12 * (1.0 + A.trace());
      const VectorXd bf = A.ldlt().solve(Jf.transpose() * rhs0 - ip * of);
      for (long q = 0; q < nf; ++q) b(freev[static_cast<std::size_t>(q)]) = bf(q);
    }
    if (!feasible(b)) continue;
    const double c = cost(b);
    if (c < best_cost) {
      best_cost = c;
      best = b;
    }
  }
  return best;
}
}  // namespace

Detectability detectability(const RowBasis& B, const std::vector<Trace>& with, const std::vector<Trace>& without,
                            const std::vector<double>& theta_offset) {
  return detectability(B, std::vector<std::vector<Trace>>{with}, std::vector<std::vector<Trace>>{without}, theta_offset);
}

Detectability detectability(const RowBasis& B, const std::vector<std::vector<Trace>>& with,
                            const std::vector<std::vector<Trace>>& without, const std::vector<double>& theta_offset) {
  const long N = static_cast<long>(B.t.size());
  Detectability D;
  if (N == 0 || with.empty() || with.size() != without.size()) return D;
  VectorXd d = VectorXd::Zero(N);
  for (std::size_t q = 0; q < with.size(); ++q)
    for (long i = 0; i < N; ++i) {
      const auto c = static_cast<std::size_t>(B.cond[static_cast<std::size_t>(i)]);
      const int obs = B.obs[static_cast<std::size_t>(i)];
      const double tq = B.t[static_cast<std::size_t>(i)];
      const double h = B.h.empty() ? 0.0 : B.h[static_cast<std::size_t>(i)];
      d(i) += (B.whiten ? 1.0 : B.weight[static_cast<std::size_t>(i)]) *
              (sample_obs(with[q].at(c), obs, tq, h) - sample_obs(without[q].at(c), obs, tq, h)) / static_cast<double>(with.size());
    }
  if (B.whiten) d = B.whiten(d);  // the diagnosis's whitening with the bed-to-bed covariance
  const double rn = std::sqrt(static_cast<double>(N));
  D.z_raw = d.norm() / rn;
  D.z_no_prior = D.z_raw;
  if (!B.J.empty()) {
    MatrixXd J(N, static_cast<long>(B.J.size()));
    for (std::size_t q = 0; q < B.J.size(); ++q) J.col(static_cast<long>(q)) = Eigen::Map<const VectorXd>(B.J[q].data(), N);
    D.z_no_prior = (d - J * lsq(J, d)).norm() / rn;
    VectorXd o = VectorXd::Zero(J.cols());
    for (long q = 0; q < J.cols() && q < static_cast<long>(theta_offset.size()); ++q) o(q) = theta_offset[static_cast<std::size_t>(q)];
    d -= J * bounded_recal(J, d, o, B.prior_sigma, B.lo, B.hi);
  }
  D.z = d.norm() / rn;
  std::map<std::tuple<int, int, int>, std::pair<double, int>> cells;
  for (long i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    auto& e = cells[{B.obs[k], B.phase[k], B.band[k]}];
    e.first += d(i) * d(i);
    e.second += 1;
  }
  for (const auto& [k, e] : cells) D.z_cell_max = std::max(D.z_cell_max, std::sqrt(e.first / e.second));
  return D;
}

}  // namespace molesim::diagnosis
