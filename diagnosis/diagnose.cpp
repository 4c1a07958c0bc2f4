#include "diagnosis/diagnose.hpp"

#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "diagnosis/model_runs.hpp"
#include "scenarios/effects_catalog.hpp"

namespace molesim::diagnosis {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using nlohmann::json;
using scenarios::InputError;
using scenarios::Scenario;

namespace {

enum Obs { kDepth = 0, kVelocity = 1, kStroke = 2 };
const char* kObsName[] = {"depth", "velocity", "stroke_depth"};
const char* kImpactPhase[] = {"approach", "entry", "penetration", "arrest", "rebound/collapse"};
const char* kHammerPhase[] = {"early strokes", "middle strokes", "late strokes"};

// One compared sample: a measured value of one observable at one time (or stroke) of one condition.
struct Row {
  int cond = 0, obs = kDepth, phase = 0, band = 0;
  double t = 0.0;        // s (stroke index for kStroke)
  double value = 0.0;    // measured, SI
  double sigma = 1.0;    // measurement noise (SI)
};

struct Problem {
  std::vector<Row> rows;
  std::vector<std::string> cond_names;
  std::vector<std::vector<std::string>> cond_sets;
  std::vector<double> noise;           // per condition, depth noise used (m)
  std::vector<bool> noise_estimated;
  std::string command;
  double max_depth = 0.0;
  int nbands = 4;
  std::vector<std::array<double, 4>> phase_times;  // per condition: contact, 0.8 v0, 0.2 v0, max depth
};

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

Problem build_problem(const Dataset& data, std::size_t max_samples) {
  Problem p;
  p.command = data.runs.front().command;
  for (const auto& r : data.runs)
    if (r.command != p.command) throw InputError("--data: runs mix commands ('" + p.command + "' and '" + r.command + "'): diagnose one kind at a time");
  for (const auto& r : data.runs) p.max_depth = std::max(p.max_depth, *std::max_element(r.depth.begin(), r.depth.end()));
  if (!(p.max_depth > 0)) throw InputError("--data: the penetrator never goes below the surface (depth <= 0 everywhere)");
  for (std::size_t c = 0; c < data.runs.size(); ++c) {
    const MeasuredRun& r = data.runs[c];
    p.cond_names.push_back(r.name);
    p.cond_sets.push_back(r.set);
    const double sd = r.noise_sigma >= 0 ? r.noise_sigma : estimate_noise(r.depth);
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
        if (!r.velocity.empty()) {
          Row rv = row;
          rv.obs = kVelocity;
          rv.value = r.velocity[k];
          rv.sigma = std::max(estimate_noise(r.velocity), 1e-4);
          p.rows.push_back(rv);
        }
      }
    } else {
      const double T = r.t.back();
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
  return p;
}

// The model's value of one observable at one time (or stroke) of a trace.
double sample_obs(const Trace& t, int obs, double tq) {
  if (obs == kDepth) return sample_at(t.t, t.depth, tq);
  if (obs == kVelocity) return sample_at(t.t, t.velocity, tq);
  const std::size_t k = static_cast<std::size_t>(tq);
  return t.stroke_depth.empty() ? 0.0 : t.stroke_depth[std::min(k, t.stroke_depth.size() - 1)];
}

VectorXd predict(const Problem& p, const std::vector<Trace>& tr) {
  VectorXd y(static_cast<long>(p.rows.size()));
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    const Row& r = p.rows[i];
    y(static_cast<long>(i)) = sample_obs(tr[static_cast<std::size_t>(r.cond)], r.obs, r.t);
  }
  return y;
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

struct Effect {
  const scenarios::EffectInfo* info = nullptr;
  std::string key;                // main strength key
  double lo = 0, hi = 1, def = 0;
  double null_value = std::nan("");  // strength at which the effect does nothing (NaN: a switch)
  bool log_scale = false;
};

Effect make_effect(const scenarios::EffectInfo& e, const Scenario& model) {
  Effect f;
  f.info = &e;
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

std::vector<std::string> effect_sets(const Effect& e, double s) {
  return {"effects." + e.info->name + ".enabled=true", e.key + "=" + fmt(std::clamp(s, e.lo, e.hi))};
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

// A recalibration step b around the joint fit theta* (columns of J: log-parameters), with the same
// Gaussian prior as the calibration, centred on the MODEL's values: minimise
// |r - J b|^2 + |theta* + b - theta_0|^2 / sigma_p^2.  A fold or a candidate effect can therefore move the
// parameters back from where the calibration put them to absorb the gap.  Bounds as the calibration's.
// Columns beyond the first np (a fingerprint's amplitude) are free.
struct Prior {
  VectorXd offset;  // theta* - theta_0
  VectorXd lo, hi;  // bounds of b: [lo - theta*, hi - theta*]
  double sigma = 0.25;
};
Prior g_prior;  // set once per diagnose() call (the diagnosis runs one at a time per process)

VectorXd recal(const MatrixXd& J, const VectorXd& r, long nprior = -1) {
  if (J.cols() == 0) return VectorXd();
  if (nprior < 0) nprior = J.cols();
  MatrixXd A = J.transpose() * J;
  const double ridge = 1e-8 * std::max(1e-300, A.trace() / static_cast<double>(A.cols()));
  VectorXd rhs = J.transpose() * r;
  const double ip = 1.0 / (g_prior.sigma * g_prior.sigma);
  for (long j = 0; j < A.cols(); ++j) {
    if (j < nprior) {
      A(j, j) += ip;
      if (g_prior.offset.size() > j) rhs(j) -= ip * g_prior.offset(j);
    } else {
      A(j, j) += ridge;
    }
  }
  VectorXd b = A.ldlt().solve(rhs);
  for (long j = 0; j < nprior && j < g_prior.lo.size(); ++j) b(j) = std::clamp(b(j), g_prior.lo(j), g_prior.hi(j));
  return b;
}

struct Folds {
  std::vector<std::vector<long>> train, test;  // row indices per fold (fold = held-out condition)
};

Folds make_folds(const Problem& p, int nc) {
  Folds f;
  for (int c = 0; c < nc; ++c) {
    std::vector<long> tr, te;
    for (std::size_t i = 0; i < p.rows.size(); ++i) (p.rows[i].cond == c ? te : tr).push_back(static_cast<long>(i));
    f.train.push_back(tr);
    f.test.push_back(te);
  }
  return f;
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
VectorXd heldout(const Folds& f, const MatrixXd& X, const VectorXd& r, long ncal) {
  VectorXd e = r;
  for (std::size_t c = 0; c < f.test.size(); ++c) {
    if (X.cols() == 0 || f.train[c].empty()) continue;
    const VectorXd b = recal(rows_of(X, f.train[c]), rows_of(r, f.train[c]), ncal);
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

// Grid strengths in increasing order, their predictions alongside.
void sort_grid(std::vector<double>& s, std::vector<VectorXd>& y) {
  std::vector<std::size_t> o(s.size());
  std::iota(o.begin(), o.end(), 0);
  std::sort(o.begin(), o.end(), [&](std::size_t a, std::size_t b) { return s[a] < s[b]; });
  std::vector<double> s2;
  std::vector<VectorXd> y2;
  for (auto i : o) {
    s2.push_back(s[i]);
    y2.push_back(y[i]);
  }
  s = std::move(s2);
  y = std::move(y2);
}

std::vector<long> all_rows(const Problem& p) {
  std::vector<long> v(p.rows.size());
  std::iota(v.begin(), v.end(), 0L);
  return v;
}

// ---- the gap map -----------------------------------------------------------------------------------

struct Cell {
  int obs, phase, band;
  std::vector<long> idx;
  double chi2n = 0, z = 0, rms_si = 0, bias_si = 0, t0 = 0, t1 = 0, neff = 0;
  bool significant = false;
};

std::vector<Cell> gap_map(const Problem& p, const VectorXd& rw, const VectorXd& r_si, double zcut) {
  std::map<std::tuple<int, int, int>, Cell> cells;
  for (std::size_t i = 0; i < p.rows.size(); ++i) {
    const Row& r = p.rows[i];
    auto& c = cells[{r.obs, r.phase, r.band}];
    c.obs = r.obs; c.phase = r.phase; c.band = r.band;
    c.idx.push_back(static_cast<long>(i));
  }
  std::vector<Cell> out;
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

std::string phase_name(const Problem& p, int obs, int phase) {
  (void)obs;
  return p.command == "impact" ? kImpactPhase[phase] : kHammerPhase[phase];
}

json band_json(const Problem& p, int band) {
  const double w = p.max_depth / p.nbands;
  return {band * w, (band + 1) * w};
}

}  // namespace

DiagnoseResult diagnose(const Scenario& model, const Dataset& data, const DiagnoseOptions& opt) {
  const Problem P = build_problem(data, opt.max_samples);
  const int C = static_cast<int>(P.cond_names.size());
  const long N = static_cast<long>(P.rows.size());
  const int workers = opt.workers > 0 ? opt.workers : omp_get_max_threads();
  ModelRunner runner(model, workers);
  std::string stage;
  long stage_total = 0, stage_base = 0;
  runner.on_progress = [&](long done, long) {
    if (opt.progress) opt.progress(stage, done - stage_base, stage_total);
  };
  auto batch = [&](const std::string& name, const std::vector<RunSpec>& specs, bool tolerate = false) {
    stage = name;
    stage_base = runner.runs_done();
    stage_total = static_cast<long>(specs.size());
    return runner.run(specs, tolerate);
  };
  auto refused = [](const std::vector<Trace>& tr, std::size_t from, std::size_t n) -> std::string {
    for (std::size_t k = from; k < from + n; ++k)
      if (!tr[k].error.empty()) return tr[k].error;
    return "";
  };
  // every condition with extra sets
  auto specs_for = [&](const std::vector<std::string>& extra, const std::vector<int>& conds = {}) {
    std::vector<RunSpec> s;
    for (int c = 0; c < C; ++c) {
      if (!conds.empty() && std::find(conds.begin(), conds.end(), c) == conds.end()) continue;
      RunSpec r;
      r.command = P.command;
      r.sets = P.cond_sets[static_cast<std::size_t>(c)];
      r.sets.insert(r.sets.end(), extra.begin(), extra.end());
      s.push_back(r);
    }
    return s;
  };
  // validate every condition's overrides before any run (one-line error naming the run)
  for (int c = 0; c < C; ++c) {
    try {
      runner.resolve(specs_for({}, {c}).front());
    } catch (const InputError& e) {
      throw InputError("--data run '" + P.cond_names[static_cast<std::size_t>(c)] + "': " + e.what());
    }
  }
  VectorXd value(N), sigma(N);
  for (long i = 0; i < N; ++i) {
    value(i) = P.rows[static_cast<std::size_t>(i)].value;
    sigma(i) = P.rows[static_cast<std::size_t>(i)].sigma;
  }

  // ---- 1. calibration (Levenberg-Marquardt on log-parameters, weights 1/noise) ----------------
  const std::size_t np = opt.calibrate.size();
  std::vector<double> lo(np), hi(np);
  VectorXd theta(static_cast<long>(np));
  for (std::size_t j = 0; j < np; ++j) {
    const auto* k = scenarios::find_key(opt.calibrate[j]);
    if (!k || k->type != scenarios::KType::Float)
      throw InputError("--calibrate '" + opt.calibrate[j] + "': not a float scenario key");
    if (!(model.f(opt.calibrate[j]) > 0)) throw InputError("--calibrate '" + opt.calibrate[j] + "': its model value must be > 0 (fitted in log)");
    theta(static_cast<long>(j)) = std::log(model.f(opt.calibrate[j]));
    // the calibration stays within a factor calib_range of the model's value (and the key's range)
    lo[j] = std::max(std::log(std::max(k->min, 1e-300)), theta(static_cast<long>(j)) - std::log(opt.calib_range));
    hi[j] = std::min(std::log(k->max), theta(static_cast<long>(j)) + std::log(opt.calib_range));
  }
  auto theta_sets = [&](const VectorXd& th) {
    std::vector<std::string> s;
    for (std::size_t j = 0; j < np; ++j) s.push_back(opt.calibrate[j] + "=" + fmt(std::exp(std::clamp(th(static_cast<long>(j)), lo[j], hi[j]))));
    return s;
  };
  auto concat = [](std::vector<std::string> a, const std::vector<std::string>& b) { a.insert(a.end(), b.begin(), b.end()); return a; };
  const double h = 0.1;  // finite-difference step in log-parameter (10 %)
  // A Gaussian prior on the log-parameters around the model's values (prior_sigma 0.25: +-28 %): the
  // calibration must not absorb an unmodelled effect into an unphysical stiffness or friction
  // (Brynjarsdottir & O'Hagan 2014: parameters and discrepancy are confounded without realistic priors).
  const VectorXd theta0 = theta;
  auto prior_cost = [&](const VectorXd& th) { return (th - theta0).squaredNorm() / (opt.prior_sigma * opt.prior_sigma); };

  // ---- the model's own scatter: the same model on three beds (seeds s, s+1, s+2) ----------------
  // A DEM trajectory is chaotic: a different packing, or any change of a parameter, moves it by about
  // the bed-to-bed scatter.  That scatter, not only the measurement noise, is the resolution of any
  // comparison.  sigma_model^2 = the sample variance over the three beds, pooled over the rows of one
  // condition x observable x phase; a residual (data - one model realisation) then has the variance
  // sigma_noise^2 + 2 sigma_model^2 (two realisations about the same mean).
  VectorXd sig_model = VectorXd::Zero(N);
  {
    const long seed0 = runner.resolve(specs_for({}, {0}).front()).i("bed.seed");
    const int nbeds = 4;
    std::vector<RunSpec> ss;
    for (int q = 0; q < nbeds; ++q) {
      auto v = specs_for(concat(theta_sets(theta), {"bed.seed=" + std::to_string(seed0 + q)}));
      ss.insert(ss.end(), v.begin(), v.end());
    }
    const auto trs = batch("bed-to-bed scatter", ss);
    std::vector<VectorXd> ys;
    for (int q = 0; q < nbeds; ++q) ys.push_back(predict(P, std::vector<Trace>(trs.begin() + C * q, trs.begin() + C * (q + 1))));
    // pooled over the conditions of one observable x phase: (nbeds - 1) C degrees of freedom (9 for
    // three conditions), enough for a point estimate (a 90 % upper bound, x2.2 in variance, made every
    // clearly detectable effect of the self-check vanish into the scatter)
    std::map<std::pair<int, int>, std::pair<double, int>> pool;
    std::map<std::pair<int, int>, std::set<int>> conds_in;
    for (long i = 0; i < N; ++i) {
      double m = 0;
      for (int q = 0; q < nbeds; ++q) m += ys[static_cast<std::size_t>(q)](i) / nbeds;
      double v = 0;
      for (int q = 0; q < nbeds; ++q) v += (ys[static_cast<std::size_t>(q)](i) - m) * (ys[static_cast<std::size_t>(q)](i) - m);
      const Row& r = P.rows[static_cast<std::size_t>(i)];
      auto& e = pool[{r.obs, r.phase}];
      e.first += v / (nbeds - 1);
      e.second += 1;
      conds_in[{r.obs, r.phase}].insert(r.cond);
    }
    for (long i = 0; i < N; ++i) {
      const Row& r = P.rows[static_cast<std::size_t>(i)];
      const auto& e = pool[{r.obs, r.phase}];
      sig_model(i) = std::sqrt(e.first / std::max(1, e.second));
    }
  }
  const VectorXd sig_tot = (sigma.array().square() + 2.0 * sig_model.array().square()).sqrt();
  VectorXd w = sig_tot.cwiseInverse();
  VectorXd best_theta = theta, y_best;
  MatrixXd J_best(N, static_cast<long>(np));
  double best_cost = 1e300, lambda = 1e-3;
  json calib_log = json::array();
  for (int it = 0; it < std::max(1, opt.calib_iterations); ++it) {
    std::vector<RunSpec> specs = specs_for(theta_sets(theta));
    for (std::size_t j = 0; j < np; ++j) {
      VectorXd tj = theta;
      tj(static_cast<long>(j)) += h;
      auto s = specs_for(theta_sets(tj));
      specs.insert(specs.end(), s.begin(), s.end());
    }
    std::vector<Trace> tr;
    try {
      tr = batch("calibration " + std::to_string(it + 1) + "/" + std::to_string(opt.calib_iterations), specs);
    } catch (const InputError& e) {
      // a trial value the model refuses (e.g. a stiffer contact than run.dt allows): reject the step
      if (it == 0) throw;
      calib_log.push_back({{"iteration", it + 1}, {"rejected", e.what()}});
      lambda *= 10.0;
      if (it + 1 == opt.calib_iterations) break;
      MatrixXd Jw0 = w.asDiagonal() * J_best;
      MatrixXd A = Jw0.transpose() * Jw0;
      A.diagonal() += lambda * A.diagonal() + VectorXd::Constant(static_cast<long>(np), 1.0 / (opt.prior_sigma * opt.prior_sigma));
      VectorXd d = A.ldlt().solve(Jw0.transpose() * (w.asDiagonal() * (value - y_best)) - (best_theta - theta0) / (opt.prior_sigma * opt.prior_sigma));
      for (long q = 0; q < d.size(); ++q) d(q) = std::clamp(d(q), -0.35, 0.35);
      theta = best_theta + d;
      continue;
    }
    const VectorXd y = predict(P, std::vector<Trace>(tr.begin(), tr.begin() + C));
    const double cost = (w.asDiagonal() * (value - y)).squaredNorm() + prior_cost(theta);
    json step = {{"iteration", it + 1}, {"cost", cost}};
    for (std::size_t j = 0; j < np; ++j) step[opt.calibrate[j]] = std::exp(theta(static_cast<long>(j)));
    calib_log.push_back(step);
    if (cost < best_cost) {
      best_cost = cost;
      best_theta = theta;
      y_best = y;
      for (std::size_t j = 0; j < np; ++j) {
        const VectorXd yj = predict(P, std::vector<Trace>(tr.begin() + C * static_cast<long>(j + 1), tr.begin() + C * static_cast<long>(j + 2)));
        J_best.col(static_cast<long>(j)) = (yj - y) / h;
      }
      lambda *= 0.3;
    } else {
      lambda *= 10.0;
    }
    if (np == 0 || it + 1 == opt.calib_iterations) break;
    const MatrixXd Jw = w.asDiagonal() * J_best;
    const VectorXd rw = w.asDiagonal() * (value - y_best);
    MatrixXd A = Jw.transpose() * Jw;
    A.diagonal() += lambda * A.diagonal() + VectorXd::Constant(static_cast<long>(np), 1.0 / (opt.prior_sigma * opt.prior_sigma));
    VectorXd d = A.ldlt().solve(Jw.transpose() * rw - (best_theta - theta0) / (opt.prior_sigma * opt.prior_sigma));
    for (long j = 0; j < d.size(); ++j) d(j) = std::clamp(d(j), -0.7, 0.7);  // at most x2 per step
    if (d.cwiseAbs().maxCoeff() < 0.01) break;  // converged: the next step changes no parameter by 1 %
    theta = best_theta + d;
    for (std::size_t j = 0; j < np; ++j) theta(static_cast<long>(j)) = std::clamp(theta(static_cast<long>(j)), lo[j], hi[j]);
  }
  const std::vector<std::string> calib_sets = theta_sets(best_theta);
  g_prior.sigma = opt.prior_sigma;
  g_prior.offset = best_theta - theta0;
  g_prior.lo.resize(static_cast<long>(np));
  g_prior.hi.resize(static_cast<long>(np));
  for (std::size_t j = 0; j < np; ++j) {
    g_prior.lo(static_cast<long>(j)) = lo[j] - best_theta(static_cast<long>(j));
    g_prior.hi(static_cast<long>(j)) = hi[j] - best_theta(static_cast<long>(j));
  }
  const VectorXd y0 = y_best;

  const VectorXd r0_si = value - y0;
  const VectorXd r0 = w.asDiagonal() * r0_si;
  const MatrixXd Jw = w.asDiagonal() * J_best;
  const Folds folds = make_folds(P, C);
  const std::vector<long> every = all_rows(P);

  // ---- 2. where is the gap --------------------------------------------------------------------
  // The map is judged against the noise, the bed-to-bed scatter AND what the calibration leaves
  // uncertain: sigma_cal_i^2 = (J Cov J^T)_ii, Cov = s^2 (J_w^T J_w)^-1, s^2 = max(1, chi^2 / dof) (a
  // parameter the data barely constrain must not show up as a gap).
  VectorXd r_map = r0;
  if (np > 0) {
    const double dof = std::max(1.0, static_cast<double>(N - static_cast<long>(np)));
    const double s2 = std::max(1.0, r0.squaredNorm() / dof);
    const MatrixXd cov = s2 * (Jw.transpose() * Jw + 1e-12 * MatrixXd::Identity(static_cast<long>(np), static_cast<long>(np))).inverse();
    for (long i = 0; i < N; ++i) {
      const double var_cal = Jw.row(i) * cov * Jw.row(i).transpose();  // in units of sig_tot^2
      r_map(i) = r0(i) / std::sqrt(1.0 + var_cal);
    }
  }
  const std::vector<Cell> cells = gap_map(P, r_map, r0_si, opt.significance);
  std::vector<long> region;
  const Cell* worst = nullptr;
  for (const auto& c : cells) {
    if (!c.significant) continue;
    region.insert(region.end(), c.idx.begin(), c.idx.end());
    if (!worst || c.z > worst->z) worst = &c;
  }
  std::sort(region.begin(), region.end());

  // held-out baseline: calibration refitted (linearly, around the joint fit) without the held-out condition
  const VectorXd e_base = heldout(folds, Jw, r0, static_cast<long>(np));
  const double base_gap = rms(e_base, every), base_gap_region = rms(e_base, region);

  // ---- 3. attribution ---------------------------------------------------------------------------
  std::vector<Effect> cands;
  for (const auto& e : scenarios::effects_catalog()) {
    if (!opt.effects.empty() && std::find(opt.effects.begin(), opt.effects.end(), e.name) == opt.effects.end()) continue;
    if (P.command == "impact" ? !e.acts_on_impact : !e.acts_on_hammer) continue;
    cands.push_back(make_effect(e, model));
  }
  for (const auto& n : opt.effects)
    if (!scenarios::find_effect(n)) {
      std::string all;
      for (const auto& e : scenarios::effects_catalog()) all += (all.empty() ? "" : ", ") + e.name;
      throw InputError("--effects '" + n + "': unknown effect; allowed " + all);
    }
  struct Screen {
    std::size_t k;
    double cos2 = 0, beta = 0, fp_norm = 0, shrink = 0, gap_after = 0, gap_after_region = 0;
    std::string refused;  // the model refused the run (e.g. dt too large for this effect)
    VectorXd fp;  // weighted fingerprint
    VectorXd y;   // prediction at the default strength
  };
  std::vector<Screen> screens;
  const bool verdict_none_early = worst == nullptr;
  json ranking = json::array();
  json pair_json = nullptr;
  std::vector<Series> series;
  VectorXd y_best_effect = y0;
  std::string verdict = "none";

  if (!verdict_none_early && !cands.empty()) {
    std::vector<RunSpec> specs;
    for (const auto& e : cands) {
      auto s = specs_for(concat(calib_sets, effect_sets(e, e.def)));
      specs.insert(specs.end(), s.begin(), s.end());
    }
    const auto tr = batch("fingerprints", specs, true);
    // residual after the calibration directions are projected out
    for (std::size_t k = 0; k < cands.size(); ++k) {
      Screen sc;
      sc.k = k;
      sc.refused = refused(tr, static_cast<std::size_t>(C) * k, static_cast<std::size_t>(C));
      if (!sc.refused.empty()) {
        sc.fp = VectorXd::Zero(N);
        sc.y = y0;
        sc.gap_after = base_gap;
        sc.gap_after_region = base_gap_region;
        screens.push_back(sc);
        continue;
      }
      sc.y = predict(P, std::vector<Trace>(tr.begin() + C * static_cast<long>(k), tr.begin() + C * static_cast<long>(k + 1)));
      sc.fp = w.asDiagonal() * (sc.y - y0);
      VectorXd fperp = sc.fp, rperp = r0;
      if (np > 0) {
        fperp -= Jw * lsq(Jw, sc.fp);
        rperp -= Jw * lsq(Jw, r0);
      }
      sc.fp_norm = fperp.norm() / std::sqrt(static_cast<double>(N));
      const double ff = fperp.squaredNorm(), rr = rperp.squaredNorm(), fr = fperp.dot(rperp);
      sc.cos2 = ff > 0 && rr > 0 ? fr * fr / (ff * rr) : 0.0;
      sc.beta = ff > 0 ? fr / ff : 0.0;
      MatrixXd X(N, Jw.cols() + 1);
      X << Jw, sc.fp;
      const VectorXd e = heldout(folds, X, r0, static_cast<long>(np));
      sc.gap_after = rms(e, every);
      sc.gap_after_region = rms(e, region);
      sc.shrink = base_gap > 0 ? 1.0 - sc.gap_after / base_gap : 0.0;
      screens.push_back(sc);
    }
    std::vector<std::size_t> order(screens.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return screens[a].shrink > screens[b].shrink; });

    // refit the most likely ones over their main strength with real runs (a grid around the
    // linear estimate s = null + beta (default - null)), per held-out fold
    struct Refit {
      std::size_t k;
      double s_all = 0, s_lo = 0, s_hi = 0;
      double gap_after = 0, gap_after_region = 0, shrink = 0, shrink_region = 0;
      std::vector<double> s_fold;
      std::vector<VectorXd> b_fold;  // linear recalibration of each fold (log-parameters)
      bool verified = false;
      double base = 0, base_region = 0;  // held-out baseline gap this entry is compared with
      VectorXd y_all;
      // held-out residuals e (weighted) against the baseline gaps b, br: the gaps after and the shrinks
      void score(const VectorXd& e, const std::vector<long>& all, const std::vector<long>& reg, double b, double br) {
        gap_after = rms(e, all);
        gap_after_region = rms(e, reg);
        shrink = b > 0 ? 1.0 - gap_after / b : 0.0;
        shrink_region = br > 0 ? 1.0 - gap_after_region / br : 0.0;
        base = b;
        base_region = br;
      }
    };
    std::vector<Refit> refits;
    const int ntop = std::min<int>(opt.refit_top, static_cast<int>(order.size()));
    for (int q = 0; q < ntop; ++q) {
      const Screen& sc = screens[order[static_cast<std::size_t>(q)]];
      if (sc.fp_norm < 1e-9) continue;  // no fingerprint in these data
      const Effect& e = cands[sc.k];
      std::vector<double> grid;
      if (std::isnan(e.null_value)) {
        grid = {e.def, std::max(e.lo, 0.5 * e.def), std::min(e.hi, 2.0 * e.def)};
      } else {
        const double b = std::clamp(sc.beta, -3.0, 3.0);
        const double est = e.null_value + (std::abs(b) < 0.05 ? 0.05 : b) * (e.def - e.null_value);
        for (double f : {0.5, 0.75, 1.0, 1.35, 1.8}) grid.push_back(std::clamp(e.null_value + f * (est - e.null_value), e.lo, e.hi));
      }
      std::sort(grid.begin(), grid.end());
      grid.erase(std::unique(grid.begin(), grid.end(), [](double a, double b) { return std::abs(a - b) < 1e-12 * (1 + std::abs(a)); }), grid.end());
      std::vector<RunSpec> gs;
      for (double s : grid) {
        auto v = specs_for(concat(calib_sets, effect_sets(e, s)));
        gs.insert(gs.end(), v.begin(), v.end());
      }
      const auto tr2 = batch("refit " + e.info->name, gs, true);
      std::vector<double> gsv;
      std::vector<VectorXd> ys;
      for (std::size_t g = 0; g < grid.size(); ++g) {
        if (!refused(tr2, static_cast<std::size_t>(C) * g, static_cast<std::size_t>(C)).empty()) continue;  // a strength the model refuses
        gsv.push_back(grid[g]);
        ys.push_back(predict(P, std::vector<Trace>(tr2.begin() + C * static_cast<long>(g), tr2.begin() + C * static_cast<long>(g + 1))));
      }
      if (gsv.empty()) continue;
      // the grid is centred on the linear estimate, which the recalibration can bias: while the best
      // grid point (all conditions, plain weighted misfit) is the strongest one, extend the grid
      // outwards (x1.5 and x2.25 of the distance from the null), at most twice
      if (!std::isnan(e.null_value))
        for (int ext = 0; ext < 2; ++ext) {
          std::size_t jb = 0;
          std::vector<double> m(gsv.size());
          for (std::size_t g = 0; g < gsv.size(); ++g) {
            m[g] = (w.asDiagonal() * (value - ys[g])).squaredNorm();
            if (m[g] < m[jb]) jb = g;
          }
          const double far = std::abs(gsv.back() - e.null_value) >= std::abs(gsv.front() - e.null_value) ? gsv.back() : gsv.front();
          const std::size_t jfar = far == gsv.back() ? gsv.size() - 1 : 0;
          if (jb != jfar) break;
          std::vector<double> more;
          for (double f : {1.5, 2.25}) {
            const double v = std::clamp(e.null_value + f * (far - e.null_value), e.lo, e.hi);
            if (std::abs(v - far) > 1e-12 * (1 + std::abs(far))) more.push_back(v);
          }
          if (more.empty()) break;
          std::vector<RunSpec> ms;
          for (double v : more) {
            auto sv = specs_for(concat(calib_sets, effect_sets(e, v)));
            ms.insert(ms.end(), sv.begin(), sv.end());
          }
          const auto tr3 = batch("refit " + e.info->name + " (wider)", ms, true);
          bool added = false;
          for (std::size_t g = 0; g < more.size(); ++g) {
            if (!refused(tr3, static_cast<std::size_t>(C) * g, static_cast<std::size_t>(C)).empty()) continue;
            gsv.push_back(more[g]);
            ys.push_back(predict(P, std::vector<Trace>(tr3.begin() + C * static_cast<long>(g), tr3.begin() + C * static_cast<long>(g + 1))));
            added = true;
          }
          if (!added) break;
          sort_grid(gsv, ys);
        }
      if (!std::isnan(e.null_value)) {  // the null strength is the baseline itself (no run needed)
        gsv.insert(gsv.begin(), e.null_value);
        ys.insert(ys.begin(), y0);
        sort_grid(gsv, ys);
      }
      // misfit of a strength on the rows `fit` after the linear recalibration; strength between grid
      // points: prediction interpolated linearly, minimum by a parabola through the best three
      auto pred_at = [&](double s) {
        if (s <= gsv.front()) return VectorXd(ys.front());
        for (std::size_t g = 1; g < gsv.size(); ++g)
          if (s <= gsv[g]) {
            const double a = (s - gsv[g - 1]) / (gsv[g] - gsv[g - 1]);
            return VectorXd((1 - a) * ys[g - 1] + a * ys[g]);
          }
        return VectorXd(ys.back());
      };
      auto misfit = [&](double s, const std::vector<long>& fit) {
        const VectorXd r = w.asDiagonal() * (value - pred_at(s));
        const MatrixXd X = rows_of(Jw, fit);
        const VectorXd rt = rows_of(r, fit);
        const VectorXd res = np ? VectorXd(rt - X * recal(X, rt)) : rt;
        return res.squaredNorm();
      };
      auto best_s = [&](const std::vector<long>& fit, double* curv) {
        std::size_t jb = 0;
        std::vector<double> m(gsv.size());
        for (std::size_t g = 0; g < gsv.size(); ++g) {
          m[g] = misfit(gsv[g], fit);
          if (m[g] < m[jb]) jb = g;
        }
        double s = gsv[jb];
        if (curv) *curv = 0.0;
        if (jb > 0 && jb + 1 < gsv.size()) {
          const double x0 = gsv[jb - 1], x1 = gsv[jb], x2 = gsv[jb + 1];
          const double d1 = (m[jb] - m[jb - 1]) / (x1 - x0), d2 = (m[jb + 1] - m[jb]) / (x2 - x1);
          const double a = (d2 - d1) / (x2 - x0);  // half the second derivative
          if (a > 0) {
            const double sv = std::clamp(0.5 * (x0 + x1) - d1 / (2 * a), x0, x2);  // vertex of the parabola
            if (misfit(sv, fit) < m[jb]) s = sv;
            if (curv) *curv = a;
          }
        }
        return s;
      };
      Refit rf;
      rf.k = sc.k;
      double curv = 0.0;
      rf.s_all = best_s(every, &curv);
      {
        const double m = misfit(rf.s_all, every);
        const double dof = std::max(1.0, static_cast<double>(N) - static_cast<double>(np) - 1.0);
        const double sd = curv > 0 ? std::sqrt(std::max(1.0, m / dof) / curv) : std::abs(gsv.back() - gsv.front()) / 2;
        rf.s_lo = std::max(e.lo, rf.s_all - sd);
        rf.s_hi = std::min(e.hi, rf.s_all + sd);
      }
      rf.y_all = pred_at(rf.s_all);
      VectorXd eh = r0;
      for (int c = 0; c < C; ++c) {
        const double s = best_s(folds.train[static_cast<std::size_t>(c)], nullptr);
        rf.s_fold.push_back(s);
        const VectorXd r = w.asDiagonal() * (value - pred_at(s));
        const std::vector<long>& trn = folds.train[static_cast<std::size_t>(c)];
        const VectorXd b = np ? recal(rows_of(Jw, trn), rows_of(r, trn)) : VectorXd();
        rf.b_fold.push_back(b);
        for (long i : folds.test[static_cast<std::size_t>(c)]) eh(i) = r(i) - (np ? Jw.row(i).dot(b) : 0.0);
      }
      rf.score(eh, every, region, base_gap, base_gap_region);
      refits.push_back(rf);
    }
    std::sort(refits.begin(), refits.end(), [](const Refit& a, const Refit& b) { return a.shrink > b.shrink; });

    // verify every refitted candidate with real runs: each held-out condition at the parameters fitted
    // without it (baseline: calibration refitted on the other conditions; effect: its strength and the
    // recalibration fitted on the other conditions), no linearisation left in these numbers; the
    // ranking is then by these verified shrinks (the linearised held-out baseline is optimistic, so a
    // verified entry and an unverified one are not comparable: verifying only the first let a candidate
    // whose linear numbers were best win over a better one, e.g. hull friction over a hidden overburden)
    double verified_base = base_gap, verified_base_region = base_gap_region;
    if (!refits.empty()) {
      std::vector<RunSpec> vs;
      for (int c = 0; c < C; ++c) {
        const std::vector<long>& trn = folds.train[static_cast<std::size_t>(c)];
        const VectorXd b0 = np ? recal(rows_of(Jw, trn), rows_of(r0, trn)) : VectorXd();
        vs.push_back(specs_for(theta_sets(np ? VectorXd(best_theta + b0) : best_theta), {c}).front());
      }
      for (const Refit& rf : refits)
        for (int c = 0; c < C; ++c) {
          const VectorXd& b = rf.b_fold[static_cast<std::size_t>(c)];
          vs.push_back(specs_for(concat(theta_sets(np ? VectorXd(best_theta + b) : best_theta),
                                        effect_sets(cands[rf.k], rf.s_fold[static_cast<std::size_t>(c)])), {c}).front());
        }
      const auto trv = batch("held-out check", vs, true);
      // held-out residuals of the runs [from, from + C), one per held-out condition
      auto heldout_runs = [&](std::size_t from) {
        VectorXd e = r0;
        for (int c = 0; c < C; ++c) {
          std::vector<Trace> t(static_cast<std::size_t>(C));
          t[static_cast<std::size_t>(c)] = trv[from + static_cast<std::size_t>(c)];
          const VectorXd y = predict(P, t);
          for (long i : folds.test[static_cast<std::size_t>(c)]) e(i) = w(i) * (value(i) - y(i));
        }
        return e;
      };
      if (refused(trv, 0, static_cast<std::size_t>(C)).empty()) {
        const VectorXd eb = heldout_runs(0);
        verified_base = rms(eb, every);
        verified_base_region = rms(eb, region);
        for (std::size_t q = 0; q < refits.size(); ++q) {
          const std::size_t from = static_cast<std::size_t>(C) * (q + 1);
          if (!refused(trv, from, static_cast<std::size_t>(C)).empty()) continue;
          Refit& rf = refits[q];
          const VectorXd ea = heldout_runs(from);
          rf.verified = true;
          rf.score(ea, every, region, verified_base, verified_base_region);
        }
        std::stable_sort(refits.begin(), refits.end(), [](const Refit& a, const Refit& b) {
          return a.verified != b.verified ? a.verified : a.shrink > b.shrink;
        });
      }
    }
    for (const auto& rf : refits) {
      const Effect& e = cands[rf.k];
      json params = {{e.key.substr(e.key.rfind('.') + 1), rf.s_all}};
      ranking.push_back({{"effect", e.info->name}, {"params", params},
                         {"interval", {{e.key.substr(e.key.rfind('.') + 1), {rf.s_lo, rf.s_hi}}}},
                         {"fold_params", rf.s_fold},
                         {"heldout_gap_before", rf.base}, {"heldout_gap_after", rf.gap_after},
                         {"shrink", rf.shrink}, {"heldout_gap_before_region", rf.base_region},
                         {"heldout_gap_after_region", rf.gap_after_region}, {"shrink_region", rf.shrink_region},
                         {"fingerprint_rms", screens[rf.k].fp_norm},
                         {"method", "refit"}, {"verified_with_runs", rf.verified}});
    }
    std::set<std::size_t> refitted;
    for (const auto& rf : refits) refitted.insert(rf.k);
    for (std::size_t o : order) {
      const Screen& sc = screens[o];
      if (refitted.count(sc.k)) continue;
      const Effect& e = cands[sc.k];
      ranking.push_back({{"effect", e.info->name},
                         {"params", {{e.key.substr(e.key.rfind('.') + 1), std::isnan(e.null_value) ? e.def : std::clamp(e.null_value + sc.beta * (e.def - e.null_value), e.lo, e.hi)}}},
                         {"heldout_gap_before", base_gap}, {"heldout_gap_after", sc.gap_after}, {"shrink", sc.shrink},
                         {"heldout_gap_before_region", base_gap_region}, {"heldout_gap_after_region", sc.gap_after_region},
                         {"fingerprint_rms", sc.fp_norm},
                         {"method", !sc.refused.empty() ? "refused by the model: " + sc.refused
                                    : sc.fp_norm < 1e-9 ? "no fingerprint in these data" : "screen (linear fingerprint)"}});
    }
    if (!refits.empty()) y_best_effect = refits.front().y_all;

    // the best pair, at their joint-fit strengths
    if (refits.size() >= 2 && refits[0].shrink > 0 && refits[1].shrink > 0) {
      const Effect &a = cands[refits[0].k], &b = cands[refits[1].k];
      const auto trp = batch("pair", specs_for(concat(concat(calib_sets, effect_sets(a, refits[0].s_all)), effect_sets(b, refits[1].s_all))), true);
      if (refused(trp, 0, static_cast<std::size_t>(C)).empty()) {
      const VectorXd yp = predict(P, trp);
      const VectorXd e = heldout(folds, Jw, w.asDiagonal() * (value - yp), static_cast<long>(np));
      const double g = rms(e, every);
      pair_json = {{"effects", {a.info->name, b.info->name}},
                   {"params", {{a.key, refits[0].s_all}, {b.key, refits[1].s_all}}},
                   {"heldout_gap_before", base_gap}, {"heldout_gap_after", g}, {"shrink", base_gap > 0 ? 1 - g / base_gap : 0.0},
                   {"better_than_best_single", g < refits[0].gap_after}};
      }
    }
    // "effect" only when the best candidate closes the gap: it shrinks the held-out gap by min_shrink
    // AND leaves at most max_gap_after (RMS / sigma; 2 is the RMS bar of a significant gap cell).  A
    // candidate that only halves a large gap (an out-of-library cause partly mimicked, e.g. eta_t x4
    // fitted by overburden 29 N/m, after 2.6) leaves the gap open: unexplained.
    verdict = (!refits.empty() && refits.front().shrink >= opt.min_shrink && refits.front().gap_after <= opt.max_gap_after)
                  ? "effect" : "unexplained";
  }

  // ---- 4. the answer ------------------------------------------------------------------------------
  json j;
  j["verdict"] = verdict;
  // what the verdict was judged by (docs/diagnosis.md, step 5)
  j["verdict_rule"] = {{"gap_cell_significance_z", opt.significance}, {"gap_cell_rms_over_noise", 2.0},
                       {"effect_min_heldout_shrink", opt.min_shrink}, {"effect_max_heldout_gap_after", opt.max_gap_after}};
  if (worst) {
    j["gap"] = {{"observable", kObsName[worst->obs]}, {"phase", phase_name(P, worst->obs, worst->phase)},
                {"time_window_s", {worst->t0, worst->t1}}, {"depth_band_m", band_json(P, worst->band)},
                {"significance", worst->z}, {"rms_residual", worst->rms_si}, {"mean_residual", worst->bias_si},
                {"rms_over_noise", std::sqrt(worst->chi2n)}};
  } else {
    j["gap"] = nullptr;
  }
  json cj = json::array();
  for (const auto& c : cells)
    cj.push_back({{"observable", kObsName[c.obs]}, {"phase", phase_name(P, c.obs, c.phase)}, {"depth_band_m", band_json(P, c.band)},
                  {"samples", c.idx.size()}, {"effective_samples", c.neff}, {"rms_over_noise", std::sqrt(c.chi2n)},
                  {"significance", c.z}, {"significant", c.significant}, {"rms_residual", c.rms_si},
                  {"mean_residual", c.bias_si}, {"time_window_s", {c.t0, c.t1}}});
  j["cells"] = cj;
  j["ranking"] = ranking;
  j["pair"] = pair_json;
  json cal = {{"parameters", opt.calibrate}, {"iterations", calib_log}};
  for (std::size_t q = 0; q < np; ++q) cal["fitted"][opt.calibrate[q]] = std::exp(best_theta(static_cast<long>(q)));
  j["calibration"] = cal;
  json conds = json::array();
  for (int c = 0; c < C; ++c) {
    std::vector<long> idx = folds.test[static_cast<std::size_t>(c)];
    conds.push_back({{"name", P.cond_names[static_cast<std::size_t>(c)]}, {"set", P.cond_sets[static_cast<std::size_t>(c)]},
                     {"noise_sigma_m", P.noise[static_cast<std::size_t>(c)]}, {"noise_estimated", P.noise_estimated[static_cast<std::size_t>(c)]},
                     {"phase_times_s", P.phase_times[static_cast<std::size_t>(c)]}, {"heldout_gap_baseline", rms(e_base, idx)}});
  }
  j["conditions"] = conds;
  j["heldout_gap_baseline"] = base_gap;
  {
    std::map<std::string, std::pair<double, int>> sc;
    for (long i = 0; i < N; ++i) {
      const Row& r = P.rows[static_cast<std::size_t>(i)];
      auto& e = sc[std::string(kObsName[r.obs]) + " / " + phase_name(P, r.obs, r.phase)];
      e.first += sig_model(i);
      e.second += 1;
    }
    json sj;
    for (const auto& [k, v] : sc) sj[k] = v.first / v.second;
    j["bed_to_bed_scatter"] = sj;
  }
  j["gap_units"] = "gaps are RMS residuals in units of the combined noise (measurement noise and the model's bed-to-bed scatter); 1 = at the noise level";
  j["command"] = P.command;
  j["model_runs"] = runner.runs_done();
  j["sim_wall_s"] = runner.sim_wall_s();
  j["candidates"] = json::array();
  for (const auto& e : cands) j["candidates"].push_back(e.info->name);

  DiagnoseResult out;
  for (int c = 0; c < C; ++c) {
    Series s;
    s.name = P.cond_names[static_cast<std::size_t>(c)];
    for (long i : folds.test[static_cast<std::size_t>(c)]) {
      if (P.rows[static_cast<std::size_t>(i)].obs != kDepth) continue;
      s.t.push_back(P.rows[static_cast<std::size_t>(i)].t);
      s.data.push_back(value(i));
      s.baseline.push_back(y0(i));
      s.best.push_back(y_best_effect(i));
    }
    out.series.push_back(s);
  }
  out.json = j;
  RowBasis& B = out.basis;
  for (long i = 0; i < N; ++i) {
    const Row& r = P.rows[static_cast<std::size_t>(i)];
    B.cond.push_back(r.cond);
    B.obs.push_back(r.obs);
    B.phase.push_back(r.phase);
    B.band.push_back(r.band);
    B.t.push_back(r.t);
    B.weight.push_back(w(i));
  }
  for (long q = 0; q < Jw.cols(); ++q) B.J.emplace_back(Jw.col(q).data(), Jw.col(q).data() + N);
  return out;
}

Detectability detectability(const RowBasis& B, const std::vector<Trace>& with, const std::vector<Trace>& without) {
  const long N = static_cast<long>(B.t.size());
  Detectability D;
  if (N == 0) return D;
  VectorXd d(N);
  for (long i = 0; i < N; ++i) {
    const auto c = static_cast<std::size_t>(B.cond[static_cast<std::size_t>(i)]);
    const int obs = B.obs[static_cast<std::size_t>(i)];
    const double tq = B.t[static_cast<std::size_t>(i)];
    d(i) = B.weight[static_cast<std::size_t>(i)] * (sample_obs(with.at(c), obs, tq) - sample_obs(without.at(c), obs, tq));
  }
  D.z_raw = d.norm() / std::sqrt(static_cast<double>(N));
  if (!B.J.empty()) {
    MatrixXd J(N, static_cast<long>(B.J.size()));
    for (std::size_t q = 0; q < B.J.size(); ++q) J.col(static_cast<long>(q)) = Eigen::Map<const VectorXd>(B.J[q].data(), N);
    d -= J * lsq(J, d);
  }
  D.z = d.norm() / std::sqrt(static_cast<double>(N));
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
