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
VectorXd heldout(const Folds& f, const MatrixXd& X, const VectorXd& r, const Prior& pr) {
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

std::vector<long> all_rows(const Problem& p) {
  std::vector<long> v(p.rows.size());
  std::iota(v.begin(), v.end(), 0L);
  return v;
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

double correlation_inflation(const Problem& p, const VectorXd& r) {
  const double rho = lag1_rho(p, r);
  return (1.0 + rho) / (1.0 - rho);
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

// Where a cell lies along the run: a time window (s), or for stroke depths the strokes (from 1; a
// stroke-depth row's "time" is its stroke index).
void window_json(json& j, const Cell& c) {
  if (c.obs == kStroke) j["strokes"] = {std::lround(c.t0) + 1, std::lround(c.t1) + 1};
  else j["time_window_s"] = {c.t0, c.t1};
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
  long stage_base = 0;
  runner.on_progress = [&](long done, long total) {  // counts the runs not taken from memory
    if (opt.progress) opt.progress(stage, done - stage_base, total - stage_base);
  };
  auto batch = [&](const std::string& name, const std::vector<RunSpec>& specs, bool tolerate = false) {
    stage = name;
    stage_base = runner.runs_done();
    return runner.run(specs, tolerate);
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
  std::vector<std::vector<long>> rows_in(static_cast<std::size_t>(C));  // row indices per condition
  for (long i = 0; i < N; ++i) {
    value(i) = P.rows[static_cast<std::size_t>(i)].value;
    sigma(i) = P.rows[static_cast<std::size_t>(i)].sigma;
    rows_in[static_cast<std::size_t>(P.rows[static_cast<std::size_t>(i)].cond)].push_back(i);
  }

  // ---- model predictions: the mean over an ensemble of beds -----------------------------------
  // A DEM trajectory is chaotic: any change of a parameter moves one run by about the bed-to-bed
  // scatter, so a finite difference, a fingerprint or a strength scan made of single runs is largely
  // chaos.  Every prediction is therefore the mean over M = opt.ensemble beds (seeds s, s+1, ...,
  // s+M-1, s the model's bed.seed), the SAME beds at every parameter point (common random numbers: the
  // chaos in the difference of two points falls as 1/sqrt(M)).  A bed read from a file (bed.file) has
  // no seed: M = 1.
  const Scenario first = runner.resolve(specs_for({}, {0}).front());
  const long seed0 = first.i("bed.seed");
  const int M = first.s("bed.file").empty() ? std::max(1, opt.ensemble) : 1;
  struct Point {
    std::vector<std::string> extra;  // sets on top of each condition's
    std::vector<int> conds;          // the conditions run (empty: all); rows of the others stay 0
  };
  struct Eval {
    VectorXd y;                      // the ensemble mean on the rows
    std::vector<VectorXd> members;   // each bed's prediction
    std::string refused;             // a run the model refused (tolerant batches): no prediction
  };
  auto evaluate = [&](const std::string& name, const std::vector<Point>& pts, bool tolerate, int members = -1) {
    if (members < 0) members = M;
    std::vector<RunSpec> specs;
    std::vector<std::vector<int>> cs;
    for (const Point& pt : pts) {
      std::vector<int> c = pt.conds;
      if (c.empty())
        for (int q = 0; q < C; ++q) c.push_back(q);
      for (int cond : c)
        for (int q = 0; q < members; ++q) {
          auto v = specs_for(pt.extra, {cond});
          if (M > 1 || members > 1) v.front().sets.push_back("bed.seed=" + std::to_string(seed0 + q));
          specs.push_back(v.front());
        }
      cs.push_back(c);
    }
    const std::vector<Trace> tr = batch(name, specs, tolerate);
    std::vector<Eval> out(pts.size());
    std::size_t k = 0;
    for (std::size_t p = 0; p < pts.size(); ++p) {
      Eval& e = out[p];
      e.members.assign(static_cast<std::size_t>(members), VectorXd::Zero(N));
      for (int cond : cs[p])
        for (int q = 0; q < members; ++q, ++k) {
          if (!tr[k].error.empty()) {
            if (e.refused.empty()) e.refused = tr[k].error;
            continue;
          }
          for (long i : rows_in[static_cast<std::size_t>(cond)]) {
            const Row& r = P.rows[static_cast<std::size_t>(i)];
            e.members[static_cast<std::size_t>(q)](i) = sample_obs(tr[k], r.obs, r.t);
          }
        }
      e.y = VectorXd::Zero(N);
      for (const auto& m : e.members) e.y += m / static_cast<double>(members);
    }
    return out;
  };

  // ---- the calibration parameters (fitted in log, within a factor calib_range of the model's) ----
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

  // ---- the model's own scatter: the same model on max(M, 4) beds (seeds s, s+1, ...) ------------
  // That scatter, not only the measurement noise, is the resolution of any comparison.
  // sigma_model^2 = the sample variance over the beds, pooled over the rows of one observable x phase;
  // a residual (data - the mean of M realisations) then has the variance
  // sigma_noise^2 + (1 + 1/M) sigma_model^2 (reality is one more realisation about the same mean).
  VectorXd sig_model = VectorXd::Zero(N);
  {
    const int nbeds = std::max(M, 4);
    const std::vector<VectorXd> ys = evaluate("bed-to-bed scatter", {{theta_sets(theta), {}}}, false, nbeds).front().members;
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
  const VectorXd sig_tot = (sigma.array().square() + (1.0 + 1.0 / M) * sig_model.array().square()).sqrt();
  VectorXd w = sig_tot.cwiseInverse();
  VectorXd lo_v(static_cast<long>(np)), hi_v(static_cast<long>(np));
  for (std::size_t j = 0; j < np; ++j) {
    lo_v(static_cast<long>(j)) = lo[j];
    hi_v(static_cast<long>(j)) = hi[j];
  }

  // ---- Levenberg-Marquardt on p = [log theta (np) | an effect's strength] with real (ensemble) runs --
  // cost = |w (z - y(p))|^2 + |theta - theta_0|^2 / sigma_p^2 (the prior acts on the calibration part
  // only); Jacobian by finite differences (signed steps hstep(p): backwards at an upper bound, where a
  // forward step would be clamped away), steps capped at maxstep, bounds [plo, phi].  A point the model
  // refuses (e.g. a contact stiffer than run.dt allows) rejects the step; the start point refused ends
  // the fit (LmFit::refused).
  struct LmFit {
    VectorXd p, y;  // best point and its prediction (ensemble mean)
    MatrixXd J;     // dy/dp there (unweighted)
    double cost = 1e300;
    json log = json::array();
    std::string refused;
  };
  using SetsOf = std::function<std::vector<std::string>(const VectorXd&)>;
  using StepOf = std::function<VectorXd(const VectorXd&)>;
  using Describe = std::function<json(const VectorXd&)>;
  auto lm_fit = [&](const std::string& name, VectorXd p, const SetsOf& sets_of, const VectorXd& plo, const VectorXd& phi,
                    const StepOf& hstep, const VectorXd& maxstep, const Describe& describe, bool tolerate) {
    const long n = p.size();
    LmFit f;
    f.J = MatrixXd::Zero(N, n);
    double lambda = 1e-3;
    const double ip = 1.0 / (opt.prior_sigma * opt.prior_sigma);
    const long npl = static_cast<long>(np);
    auto prior = [&](const VectorXd& q) { return (q.head(npl) - theta0).squaredNorm() * ip; };
    auto clamp_p = [&](VectorXd q) {
      for (long j = 0; j < n; ++j) q(j) = std::clamp(q(j), plo(j), phi(j));
      return q;
    };
    auto step_from_best = [&]() {
      const MatrixXd Jw_ = w.asDiagonal() * f.J;
      MatrixXd A = Jw_.transpose() * Jw_;
      VectorXd g = Jw_.transpose() * (w.asDiagonal() * (value - f.y));
      A.diagonal() += lambda * A.diagonal();
      const double ridge = 1e-12 * (1.0 + A.trace());
      for (long j = 0; j < n; ++j) {
        if (j < npl) {
          A(j, j) += ip;
          g(j) -= ip * (f.p(j) - theta0(j));
        } else {
          A(j, j) += ridge;
        }
      }
      VectorXd d = A.ldlt().solve(g);
      for (long j = 0; j < n; ++j) d(j) = std::clamp(d(j), -maxstep(j), maxstep(j));
      return d;
    };
    const int iters = std::max(1, opt.calib_iterations);
    for (int it = 0; it < iters; ++it) {
      const VectorXd hs = hstep(p);
      std::vector<Point> pts = {{sets_of(p), {}}};
      for (long j = 0; j < n; ++j) {
        VectorXd q = p;
        q(j) += hs(j);
        pts.push_back({sets_of(q), {}});
      }
      std::vector<Eval> ev;
      std::string why;
      try {
        ev = evaluate(name + " " + std::to_string(it + 1) + "/" + std::to_string(iters), pts, tolerate);
        for (const auto& e : ev)
          if (!e.refused.empty()) { why = e.refused; break; }
      } catch (const InputError& e) {
        if (it == 0) throw;  // the model refuses its own start: the user's scenario, not a trial step
        why = e.what();
      }
      if (!why.empty()) {
        if (it == 0) {
          f.refused = why;
          return f;
        }
        f.log.push_back({{"iteration", it + 1}, {"rejected", why}});
        lambda *= 10.0;
        if (it + 1 == iters) break;
        p = clamp_p(f.p + 0.5 * step_from_best());
        continue;
      }
      const VectorXd& y = ev[0].y;
      const double cost = (w.asDiagonal() * (value - y)).squaredNorm() + prior(p);
      json step = describe(p);
      step["iteration"] = it + 1;
      step["cost"] = cost;
      f.log.push_back(step);
      if (cost < f.cost) {
        f.cost = cost;
        f.p = p;
        f.y = y;
        for (long j = 0; j < n; ++j) f.J.col(j) = (ev[static_cast<std::size_t>(j) + 1].y - y) / hs(j);
        lambda *= 0.3;
      } else {
        lambda *= 10.0;
      }
      if (n == 0 || it + 1 == iters) break;
      const VectorXd d = step_from_best();
      bool small = true;  // converged: the next step moves no parameter by 1/70 of its cap (1 % in log theta)
      for (long j = 0; j < n; ++j)
        if (std::abs(d(j)) >= maxstep(j) / 70.0) small = false;
      if (small) break;
      p = clamp_p(f.p + d);
    }
    return f;
  };
  // finite-difference steps of the log calibration parameters: 10 %, backwards at the upper bound
  auto theta_steps = [&](const VectorXd& q, VectorXd& hs) {
    for (long j = 0; j < static_cast<long>(np); ++j) hs(j) = q(j) + h > hi_v(j) ? -h : h;
  };
  auto describe_theta = [&](const VectorXd& q) {
    json d;
    for (std::size_t j = 0; j < np; ++j) d[opt.calibrate[j]] = std::exp(q(static_cast<long>(j)));
    return d;
  };

  // ---- 1. calibration (weights 1/sigma_tot) ------------------------------------------------------
  const LmFit base_fit = lm_fit("calibration", theta, [&](const VectorXd& q) { return theta_sets(q); }, lo_v, hi_v,
                                [&](const VectorXd& q) {
                                  VectorXd hs(q.size());
                                  theta_steps(q, hs);
                                  return hs;
                                },
                                VectorXd::Constant(static_cast<long>(np), 0.7), describe_theta, false);
  const VectorXd best_theta = base_fit.p, y_best = base_fit.y;
  const MatrixXd J_best = base_fit.J;
  const json calib_log = base_fit.log;
  const std::vector<std::string> calib_sets = theta_sets(best_theta);
  Prior base_prior;  // linear refits around the calibration: prior centred on the model's values
  base_prior.sigma = opt.prior_sigma;
  base_prior.offset = best_theta - theta0;
  base_prior.lo = lo_v - best_theta;
  base_prior.hi = hi_v - best_theta;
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
  const VectorXd e_base = heldout(folds, Jw, r0, base_prior);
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
    std::vector<Point> fpts;
    for (const auto& e : cands) fpts.push_back({concat(calib_sets, effect_sets(e, e.def)), {}});
    const std::vector<Eval> fev = evaluate("fingerprints", fpts, true);
    // residual after the calibration directions are projected out
    for (std::size_t k = 0; k < cands.size(); ++k) {
      Screen sc;
      sc.k = k;
      sc.refused = fev[k].refused;
      if (!sc.refused.empty()) {
        sc.fp = VectorXd::Zero(N);
        sc.y = y0;
        sc.gap_after = base_gap;
        sc.gap_after_region = base_gap_region;
        screens.push_back(sc);
        continue;
      }
      sc.y = fev[k].y;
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
      const VectorXd e = heldout(folds, X, r0, base_prior);
      sc.gap_after = rms(e, every);
      sc.gap_after_region = rms(e, region);
      sc.shrink = base_gap > 0 ? 1.0 - sc.gap_after / base_gap : 0.0;
      screens.push_back(sc);
    }
    std::vector<std::size_t> order(screens.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return screens[a].shrink > screens[b].shrink; });

    // refit the most likely ones properly: the calibration parameters and the effect's main strength
    // together (Levenberg-Marquardt with real ensemble runs, the calibration's prior on theta), from
    // the screen's linear estimate; then, per held-out condition, a linear refit of both around that
    // point on the other conditions.  The strength is fitted as u, s = s_null + u (s_default - s_null)
    // (u = 1 at the default; a switch, e.g. rotation: s = u s_default).  Refitting from the baseline's
    // calibration instead let the calibration keep what it had absorbed: a hidden tether drag of 0.85 N
    // with k x 0.86 was calibrated to k x 1.5, mu x 1.5 (both bounds) and the drag then fitted to 0.28 N.
    struct Refit {
      std::size_t k;
      double s_all = 0, s_lo = 0, s_hi = 0;
      double residual_rho = 0;            // lag-1 autocorrelation of the refit's residual (widens the interval)
      std::string interval_from;          // "model" or "jackknife": the larger of the two estimates
      VectorXd theta;                     // calibration fitted together with the effect (log)
      double gap_after = 0, gap_after_region = 0, shrink = 0, shrink_region = 0;
      std::vector<double> s_fold;
      std::vector<VectorXd> theta_fold;   // calibration of each fold (log), fitted without its condition
      bool verified = false;
      double base = 0, base_region = 0;   // held-out baseline gap this entry is compared with
      VectorXd y_all;
      json fit_log;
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
    std::map<std::size_t, std::string> refit_refused;
    const int ntop = std::min<int>(opt.refit_top, static_cast<int>(order.size()));
    const long npl = static_cast<long>(np);
    for (int q = 0; q < ntop; ++q) {
      const Screen& sc = screens[order[static_cast<std::size_t>(q)]];
      if (sc.fp_norm < 1e-9) continue;  // no fingerprint in these data
      const Effect& e = cands[sc.k];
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
        const VectorXd c = recal(X, r0, base_prior);
        p0.head(npl) = best_theta + c.head(npl);
        p0(npl) = sw ? 1.0 : std::clamp(c(npl), ulo, uhi);
      }
      VectorXd plo(npl + 1), phi(npl + 1), maxstep(npl + 1);
      plo << lo_v, ulo;
      phi << hi_v, uhi;
      maxstep << VectorXd::Constant(npl, 0.7), std::max(2.0, std::abs(p0(npl)));
      const LmFit f = lm_fit(
          "refit " + e.info->name, p0,
          [&](const VectorXd& p) { return concat(theta_sets(p.head(npl)), effect_sets(e, s_of(p(npl)))); }, plo, phi,
          [&](const VectorXd& p) {
            VectorXd hs(p.size());
            theta_steps(p, hs);
            const double hu = 0.1 * std::max(1.0, std::abs(p(npl)));
            hs(npl) = p(npl) + hu > uhi ? -hu : hu;
            return hs;
          },
          maxstep,
          [&](const VectorXd& p) {
            json d = describe_theta(p);
            d[e.key] = s_of(p(npl));
            return d;
          },
          true);
      if (!f.refused.empty()) {
        refit_refused[sc.k] = f.refused;
        continue;
      }
      Refit rf;
      rf.k = sc.k;
      rf.theta = f.p.head(npl);
      rf.s_all = s_of(f.p(npl));
      rf.y_all = f.y;
      rf.fit_log = f.log;
      const MatrixXd Jc = w.asDiagonal() * f.J;
      const VectorXd rc = w.asDiagonal() * (value - f.y);
      Prior pc;
      pc.sigma = opt.prior_sigma;
      pc.offset = rf.theta - theta0;
      pc.lo = plo - f.p;
      pc.hi = phi - f.p;
      // interval of the strength, one standard deviation in u, the larger of two estimates:
      //  - model-based: Cov = s^2 (J^T J + prior)^-1, s^2 = max(1, chi^2 / dof) (1 + rho) / (1 - rho)
      //    (rho: lag-1 autocorrelation of the refit's residual, correlation_inflation);
      //  - delete-one-condition jackknife over the folds' strengths u_c (fitted without condition c):
      //    var = (C - 1) / C sum_c (u_c - mean u)^2.  It needs no model of the residual: what the data
      //    of one condition pull the strength to, against the others, is the model-reality mismatch
      //    that a least-squares interval assumes away (the conditions are the independent units).
      double sd_model = 0;
      {
        MatrixXd A = Jc.transpose() * Jc;
        for (long j = 0; j < npl; ++j) A(j, j) += 1.0 / (opt.prior_sigma * opt.prior_sigma);
        A.diagonal().array() += 1e-12 * (1.0 + A.trace());
        const double dof = std::max(1.0, static_cast<double>(N) - static_cast<double>(npl) - 1.0);
        rf.residual_rho = lag1_rho(P, rc);
        const double s2 = std::max(1.0, rc.squaredNorm() / dof) * correlation_inflation(P, rc);
        sd_model = std::sqrt(std::max(0.0, s2 * A.inverse()(npl, npl)));
      }
      VectorXd eh = r0;
      std::vector<double> u_fold;
      for (int c = 0; c < C; ++c) {
        const std::vector<long>& trn = folds.train[static_cast<std::size_t>(c)];
        const VectorXd b = recal(rows_of(Jc, trn), rows_of(rc, trn), pc);
        rf.theta_fold.push_back(rf.theta + b.head(npl));
        u_fold.push_back(f.p(npl) + b(npl));
        rf.s_fold.push_back(s_of(u_fold.back()));
        for (long i : folds.test[static_cast<std::size_t>(c)]) eh(i) = rc(i) - Jc.row(i).dot(b);
      }
      double sd_jk = 0;
      if (C >= 2) {
        const double mean = std::accumulate(u_fold.begin(), u_fold.end(), 0.0) / C;
        for (double u : u_fold) sd_jk += (u - mean) * (u - mean);
        sd_jk = std::sqrt((C - 1.0) / C * sd_jk);
      }
      const double sd = std::max(sd_model, sd_jk);
      rf.interval_from = sd_jk > sd_model ? "jackknife" : "model";
      rf.s_lo = std::min(s_of(f.p(npl) - sd), s_of(f.p(npl) + sd));
      rf.s_hi = std::max(s_of(f.p(npl) - sd), s_of(f.p(npl) + sd));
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
      std::vector<Point> vpts;  // C points per entry (baseline first), each one held-out condition
      for (int c = 0; c < C; ++c) {
        const std::vector<long>& trn = folds.train[static_cast<std::size_t>(c)];
        const VectorXd b0 = np ? recal(rows_of(Jw, trn), rows_of(r0, trn), base_prior) : VectorXd();
        vpts.push_back({theta_sets(np ? VectorXd(best_theta + b0) : best_theta), {c}});
      }
      for (const Refit& rf : refits)
        for (int c = 0; c < C; ++c) {
          vpts.push_back({concat(theta_sets(rf.theta_fold[static_cast<std::size_t>(c)]),
                                 effect_sets(cands[rf.k], rf.s_fold[static_cast<std::size_t>(c)])), {c}});
        }
      const std::vector<Eval> vev = evaluate("held-out check", vpts, true);
      auto refused_in = [&](std::size_t from) {
        for (int c = 0; c < C; ++c)
          if (!vev[from + static_cast<std::size_t>(c)].refused.empty()) return true;
        return false;
      };
      // held-out residuals of the points [from, from + C), one per held-out condition
      auto heldout_runs = [&](std::size_t from) {
        VectorXd e = r0;
        for (int c = 0; c < C; ++c) {
          const VectorXd& y = vev[from + static_cast<std::size_t>(c)].y;
          for (long i : folds.test[static_cast<std::size_t>(c)]) e(i) = w(i) * (value(i) - y(i));
        }
        return e;
      };
      if (!refused_in(0)) {
        const VectorXd eb = heldout_runs(0);
        verified_base = rms(eb, every);
        verified_base_region = rms(eb, region);
        for (std::size_t q = 0; q < refits.size(); ++q) {
          const std::size_t from = static_cast<std::size_t>(C) * (q + 1);
          if (refused_in(from)) continue;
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
                         {"interval_residual_rho", rf.residual_rho}, {"interval_from", rf.interval_from},
                         {"fold_params", rf.s_fold},
                         {"heldout_gap_before", rf.base}, {"heldout_gap_after", rf.gap_after},
                         {"shrink", rf.shrink}, {"heldout_gap_before_region", rf.base_region},
                         {"heldout_gap_after_region", rf.gap_after_region}, {"shrink_region", rf.shrink_region},
                         {"fingerprint_rms", screens[rf.k].fp_norm}, {"calibration", describe_theta(rf.theta)},
                         {"method", "refit"}, {"verified_with_runs", rf.verified}, {"fit_iterations", rf.fit_log}});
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
                                    : refit_refused.count(sc.k) ? "screen (linear fingerprint); the refit was refused by the model: " + refit_refused.at(sc.k)
                                    : sc.fp_norm < 1e-9 ? "no fingerprint in these data" : "screen (linear fingerprint)"}});
    }
    if (!refits.empty()) y_best_effect = refits.front().y_all;

    // the best pair, at their joint-fit strengths
    if (refits.size() >= 2 && refits[0].shrink > 0 && refits[1].shrink > 0) {
      const Effect &a = cands[refits[0].k], &b = cands[refits[1].k];
      const Eval ep = evaluate("pair", {{concat(concat(theta_sets(refits[0].theta), effect_sets(a, refits[0].s_all)), effect_sets(b, refits[1].s_all)), {}}}, true).front();
      if (ep.refused.empty()) {
      const VectorXd& yp = ep.y;
      const VectorXd e = heldout(folds, Jw, w.asDiagonal() * (value - yp), base_prior);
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
                {"depth_band_m", band_json(P, worst->band)},
                {"significance", worst->z}, {"rms_residual", worst->rms_si}, {"mean_residual", worst->bias_si},
                {"rms_over_noise", std::sqrt(worst->chi2n)}};
    window_json(j["gap"], *worst);
  } else {
    j["gap"] = nullptr;
  }
  json cj = json::array();
  for (const auto& c : cells)
    cj.push_back({{"observable", kObsName[c.obs]}, {"phase", phase_name(P, c.obs, c.phase)}, {"depth_band_m", band_json(P, c.band)},
                  {"samples", c.idx.size()}, {"effective_samples", c.neff}, {"rms_over_noise", std::sqrt(c.chi2n)},
                  {"significance", c.z}, {"significant", c.significant}, {"rms_residual", c.rms_si},
                  {"mean_residual", c.bias_si}});
  for (std::size_t q = 0; q < cells.size(); ++q) window_json(cj[q], cells[q]);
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
  j["ensemble_beds"] = M;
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
  B.prior_sigma = opt.prior_sigma;
  for (std::size_t q = 0; q < np; ++q) {
    B.lo.push_back(lo[q] - theta0(static_cast<long>(q)));
    B.hi.push_back(hi[q] - theta0(static_cast<long>(q)));
  }
  return out;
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
      d(i) += B.weight[static_cast<std::size_t>(i)] * (sample_obs(with[q].at(c), obs, tq) - sample_obs(without[q].at(c), obs, tq)) /
              static_cast<double>(with.size());
    }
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
