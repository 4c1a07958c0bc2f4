#include "diagnosis/selfcheck.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <cmath>
#include <random>
#include <sstream>

#include "diagnosis/model_runs.hpp"
#include "diagnosis/report.hpp"
#include "scenarios/effects_catalog.hpp"

namespace molesim::diagnosis {

using nlohmann::json;
using scenarios::Scenario;

std::string selfcheck_model_toml() {
  return R"(# built-in model of the diagnosis self-check: a small bed and a disc projectile
[run]
integrator = "verlet"
dt = 2e-5
duration = 0.035   # entry, penetration, arrest (first stop ~20-25 ms) and the start of the creep
stop_window = 0.02
sample_every = 5e-4
snapshots = 0
plot = false
[bed]
particles = 2000
width = 0.06
seed = 11
[penetrator]
shape = "disc"
radius = 0.006
mass = 0.02
speed = 3.0
gap = 2e-3
gap_from = "surface"   # a lab's release height: every packing starts at depth -2 mm (no roughness offset)
k_factor = 30.0   # a softer projectile contact than the paper's 100 keeps dt = 2e-5 stable for k up to ~6.6e3
)";
}

std::vector<std::vector<std::string>> selfcheck_conditions() {
  return {{"penetrator.speed=2.0"}, {"penetrator.speed=3.0"}, {"penetrator.speed=4.0"}};
}

namespace {
std::vector<RunSpec> truth_specs(const std::vector<std::vector<std::string>>& conditions, const std::vector<std::string>& truth,
                                 const std::string& command) {
  std::vector<RunSpec> specs;
  for (const auto& c : conditions) {
    RunSpec s;
    s.command = command;
    s.sets = c;
    s.sets.insert(s.sets.end(), truth.begin(), truth.end());
    specs.push_back(s);
  }
  return specs;
}

// The measured data of noise-free truth traces (one per condition): sampled every sample_every s,
// Gaussian noise on depth.
Dataset make_dataset(const std::vector<std::vector<std::string>>& conditions, const std::vector<Trace>& tr, double noise,
                     unsigned seed, bool store_sigma, double sample_every, const std::string& command, const Gauge& gauge = {}) {
  std::mt19937_64 rng(seed);
  std::mt19937_64 rng_a(seed ^ 0x9e3779b97f4a7c15ULL);  // the accelerometer's own noise stream (depth noise unchanged by it)
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double h = 0.5 * sample_every;
  Dataset d;
  for (std::size_t c = 0; c < conditions.size(); ++c) {
    MeasuredRun r;
    std::ostringstream name;
    name << "run" << c;
    for (const auto& s : conditions[c]) {
      const std::string key = s.substr(0, s.find('='));
      name << "_" << key.substr(key.rfind('.') + 1) << "_" << s.substr(s.find('=') + 1);
    }
    r.name = name.str();
    std::replace(r.name.begin(), r.name.end(), '=', '_');
    std::replace(r.name.begin(), r.name.end(), '/', '_');
    r.command = command;
    r.set = conditions[c];
    r.stroke_depth = tr[c].stroke_depth;
    for (double& z : r.stroke_depth) z += gauge.depth_offset;
    const double T = tr[c].t.back() - gauge.time_origin;
    for (double t = 0.0; t <= T + 1e-12; t += sample_every) {
      const double tm = t + gauge.time_origin;  // the model's clock
      r.t.push_back(t);
      r.depth.push_back(sample_at(tr[c].t, tr[c].depth, tm) + gauge.depth_offset + noise * gauss(rng));
      if (gauge.accel_noise >= 0)  // the mean acceleration over one sample, as an accelerometer read once per sample
        r.acceleration.push_back((sample_at(tr[c].t, tr[c].velocity, tm + h) - sample_at(tr[c].t, tr[c].velocity, tm - h)) / (2.0 * h) +
                                 gauge.accel_noise * gauss(rng_a));
    }
    if (store_sigma) r.noise_sigma = noise;
    if (store_sigma && gauge.accel_noise >= 0) r.acceleration_noise_sigma = gauge.accel_noise;
    d.runs.push_back(r);
  }
  return d;
}
}  // namespace

Dataset synthesize(const Scenario& model, const std::vector<std::vector<std::string>>& conditions,
                   const std::vector<std::string>& truth, double noise, unsigned seed, bool store_sigma,
                   int workers, double sample_every, const std::string& command, const Gauge& gauge) {
  ModelRunner runner(model, workers > 0 ? workers : omp_get_max_threads());
  const auto tr = runner.run(truth_specs(conditions, truth, command));
  return make_dataset(conditions, tr, noise, seed, store_sigma, sample_every, command, gauge);
}

std::array<double, 2> wilson95(int k, int n) {
  if (n <= 0) return {0.0, 1.0};
  const double z = 1.96, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n), half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {
// Strengths of a hidden effect in the self-check model (a 12 mm, 20 g disc at 2-4 m/s into 2,000
// discs): physically plausible where a source exists, as strong as plausible otherwise.  Whether a
// case is clearly detectable is not assumed from the range but measured per case (detectability z
// below; single-case z values quoted here are from one reality and scatter by about +-0.5).  Not drawn: reflecting_bottom (the projectile stops ~4 cm above the
// bottom of this bed and the reflected wave is below the scatter) and hertz (at exponents up to 1.5 the
// recalibrated stiffness absorbs it; stiffer ones need a smaller run.dt than the model's 2e-5 s).
struct TruthRange {
  const char* name;
  double lo, hi;
};
// Ranges (the detectability z of each case is measured and reported, diagnose.hpp; measured values
// per effect in docs/diagnosis.md):
//  rolling_resistance mu_r 0.2-0.5: inside the 0.2-0.68 of a DEM sensitivity table
//    (../shared/reference/literature.md, "Rolling resistance, number", READ);
//  cohesion Bond 20-40 (no verified number for this soil in literature.md);
//  hull_friction mu 1.2-2.0 (no source: as strong as plausible);
//  overburden 10-20 N/m: 3 N/m is the weight of ~2 cm of this sand (schema), so 7-13 cm of burial,
//    shallower than the ~20 cm back-cap depth literature.md quotes for the mole (READ);
//  tether_drag 0.8-1.2 N; rotation (switch).
const TruthRange kTruth[] = {
    {"rolling_resistance", 0.2, 0.5}, {"cohesion", 20.0, 40.0},
    {"hull_friction", 1.2, 2.0},      {"overburden", 10.0, 20.0},    {"tether_drag", 0.8, 1.2},
    {"rotation", 0.5, 0.5},
};

std::string fmt_float(double s) {
  std::ostringstream os;
  os.precision(8);
  os << s;
  std::string v = os.str();
  if (v.find_first_of(".eE") == std::string::npos) v += ".0";
  return v;
}

std::vector<std::string> truth_sets(const scenarios::EffectInfo& e, std::mt19937_64& rng, double* strength) {
  double lo = 0, hi = 0;
  for (const auto& t : kTruth)
    if (e.name == t.name) { lo = t.lo; hi = t.hi; }
  const double s = std::uniform_real_distribution<double>(lo, hi)(rng);
  *strength = s;
  return {"effects." + e.name + ".enabled=true", e.params.front() + "=" + fmt_float(s)};
}

// The LAMMPS reality (SelfcheckOptions::reality = "lammps"): the effects it can draw and how LAMMPS
// carries each.  rolling_resistance: LAMMPS's own rolling sds (mu_roll = the drawn mu_r; at its cap the
// torque R_eff mu_roll |F_n| is molesim's mu_r r_eff F_n, below it an elastic-plastic spring molesim's
// effect does not have), with rotation; rotation: fix nve/sphere disc; tether_drag and hull_friction act
// on the body, whose contacts are molesim's law on either engine.  Not drawn: cohesion and overburden
// (LAMMPS's adhesive models are Hertzian: they would change the normal law too; docs/lammps.md).
bool lammps_drawable(const std::string& name) {
  return name == "rolling_resistance" || name == "rotation" || name == "tether_drag" || name == "hull_friction";
}
std::vector<std::string> lammps_truth_sets(const scenarios::EffectInfo& e, std::mt19937_64& rng, double* strength) {
  std::vector<std::string> native = truth_sets(e, rng, strength);
  if (e.name == "rolling_resistance") return {"effects.rotation.enabled=true", "lammps.rolling_mu=" + fmt_float(*strength)};
  return native;
}

// A hidden difference is "clearly detectable" when its true fingerprint (averaged over packings), less
// what the calibration within its prior and bounds can mimic, has an RMS of at least 3 sigma_tot over
// all rows (diagnose.hpp: detectability).  Why 3: the held-out shrink is measured on the RMS over all
// rows; a residual made of that fingerprint plus noise has a gap of about sqrt(1 + z^2) before and 1
// after the right effect is added, so the shrink target 0.6 is reachable only when
// sqrt(1 + z^2) >= 2.5, z >= 2.3; z = 3 allows 0.68.  Chaos alone (the same model moved onto another
// trajectory) stays below sqrt(2 / (1 + 1/M)) = 1.27 for M = 4: its RMS is sqrt(2) sigma_m.  The scores
// are also given from z >= 1, 1.5 and 2 (scores_by_detectability).
constexpr double kDetectableZ = 3.0;

// a rate with its count and 95 % Wilson interval
json rate_ci(int a, int n) {
  if (n <= 0) return {{"k", a}, {"n", n}, {"rate", nullptr}, {"ci95", nullptr}};
  const std::array<double, 2> ci = wilson95(a, n);
  return {{"k", a}, {"n", n}, {"rate", static_cast<double>(a) / n}, {"ci95", {ci[0], ci[1]}}};
}

// where the truth's strength lies in the range it was drawn from, 0 ... 1 (a switch: 1)
double relative_strength(const std::string& name, double s) {
  for (const auto& t : kTruth)
    if (name == t.name) return t.hi > t.lo ? (s - t.lo) / (t.hi - t.lo) : 1.0;
  return 1.0;
}

bool drawable(const std::string& name) {
  for (const auto& t : kTruth)
    if (name == t.name) return true;
  return false;
}
}  // namespace

json selfcheck(const Scenario& model, const std::vector<std::vector<std::string>>& conditions, const SelfcheckOptions& opt) {
  const bool lammps = opt.reality == "lammps";
  if (opt.reality != "native" && !lammps)
    throw scenarios::InputError("--reality '" + opt.reality + "': allowed native, lammps");
  if (lammps) {
    // reality runs on LAMMPS: the model must share the switches LAMMPS can run (the laws' families), so
    // that what differs is the engine, LAMMPS's own pair implementation, the packing and the values
    const std::pair<const char*, const char*> need[] = {
        {"material.damping", "always"}, {"material.friction_cap", "absolute"}, {"bed.bottom", "standard"}};
    for (const auto& [key, v] : need)
      if (model.s(key) != v)
        throw scenarios::InputError(std::string("--reality lammps: the model's ") + key + " = '" + model.s(key) +
                                    "' has no LAMMPS counterpart; allowed: '" + v + "' (--set " + key + "=" + v + ")");
    if (model.s("material.tangential") == "spring" && model.s("material.spring_frame") != "rotating")
      throw scenarios::InputError("--reality lammps: the model's material.spring_frame = '" + model.s("material.spring_frame") +
                                  "' is not pair granular's; allowed: 'rotating'");
  }
  std::mt19937_64 rng(opt.seed);
  std::vector<const scenarios::EffectInfo*> pool;
  for (const auto& e : scenarios::effects_catalog()) {
    if (!e.acts_on_impact || !drawable(e.name)) continue;
    if (lammps && !lammps_drawable(e.name)) continue;
    const auto& names = opt.truths.empty() ? opt.effects : opt.truths;
    if (!names.empty() && std::find(names.begin(), names.end(), e.name) == names.end()) continue;
    pool.push_back(&e);
  }
  if (pool.empty()) throw scenarios::InputError("--effects: no effect of the list acts on single impacts");
  json cases = json::array();
  int n_eff = 0, n_eff_ok = 0, n_null = 0, n_null_alarm = 0, n_ool = 0, n_ool_ok = 0;
  std::vector<double> shrinks;
  const auto wall0 = std::chrono::steady_clock::now();
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const auto selected = [&](const std::string& kind) {
    return opt.kinds.empty() || std::find(opt.kinds.begin(), opt.kinds.end(), kind) != opt.kinds.end();
  };
  for (int k = 0, n_run = 0; n_run < opt.cases; ++k) {
    // case mix: cases 1, 5, 9, ... null; 3, 9, 15, ... (if not null) out of the library; the rest a
    // hidden effect (so that two cases already hold one effect and one null case)
    std::string kind = (k % 4 == 1) ? "null" : (k % 6 == 3) ? "out_of_library" : "effect";
    std::vector<std::string> truth;  // the hidden difference first, then how reality differs otherwise
    json tj;
    if (kind == "effect") {
      // effects in turn (from a seed-dependent start), so that a few cases already cover the library
      const auto* e = pool[static_cast<std::size_t>(opt.seed + n_eff) % pool.size()];
      double s = 0;
      truth = lammps ? lammps_truth_sets(*e, rng, &s) : truth_sets(*e, rng, &s);
      tj = {{"effect", e->name}, {"strength", s}, {"key", e->params.front()}};
    } else if (kind == "out_of_library") {
      // not in the library (cases 3, 27, ...: x3; 15, 39, ...: x4): a grain material whose tangential
      // contact saturates at a 3 or 4 times smaller slip speed (eta_t of Eq. 4 x3 or x4; no effect of
      // the library and neither calibration parameter changes eta_t).  x2 was taken for tether drag.
      // Tried and dropped because they are not detectable here (single-run z of an earlier version):
      // damping also on unloading (0.15), gravity 6 m/s^2 (0.4), large discs 1.2 mm (0.5), small discs
      // 1.5 x heavier (0.8), eta_n x3 or /5 (0.2).
      const std::string v = fmt_float(model.f("material.eta_t") * ((k / 12) % 2 == 0 ? 3.0 : 4.0));
      truth = {"material.eta_t=" + v};
      tj = {{"effect", "material.eta_t=" + v}};
    } else {
      tj = {{"effect", nullptr}};
    }
    const std::size_t n_hidden = truth.size();  // sets of the hidden effect (0 for a null case); reality's own follow
    // the model is never identical to reality: other calibration values, and another bed seed or
    // time step
    const double kfac = 0.8 + 0.45 * u01(rng);
    std::ostringstream ks;
    ks.precision(8);
    ks << "material.k=" << model.f("material.k") * kfac;
    truth.push_back(ks.str());
    std::string twin;
    if (lammps) {
      // LAMMPS's pair granular on another packing with fewer large grains, k and mu both off
      const double mfac = 0.8 + 0.45 * u01(rng);
      std::ostringstream ms, fs;
      ms.precision(8);
      fs.precision(8);
      ms << "material.mu=" << model.f("material.mu") * mfac;
      fs << "bed.large_fraction=" << model.f("bed.large_fraction") * 0.7;
      truth.push_back(ms.str());
      truth.push_back("bed.engine=lammps");
      truth.push_back("lammps.pair=granular");
      truth.push_back(fs.str());
      twin = "bed.seed=" + std::to_string(model.i("bed.seed") + 100 + k);
      tj["material_mu_factor"] = mfac;
      tj["reality"] = "lammps pair granular, " + fs.str() + ", " + ms.str();
    } else {
      // alternate: seed, dt, seed, dt, dt, seed, dt, seed, seed, dt, ... ((k + k/4) even), so that the
      // null cases (1, 5, 9, ...) meet both kinds of twin and so do the effect cases
      const bool other_bed = opt.twin == "seed" || (opt.twin == "alternate" && (k + k / 4) % 2 == 0);
      if (other_bed) {
        twin = "bed.seed=" + std::to_string(model.i("bed.seed") + 100 + k);
      } else {
        std::ostringstream ds;
        ds.precision(8);
        ds << "run.dt=" << model.f("run.dt") * 0.8;
        twin = ds.str();
      }
    }
    truth.push_back(twin);
    tj["material_k_factor"] = kfac;
    tj["twin_difference"] = twin;
    if (!selected(kind)) continue;  // its random numbers are drawn: the next case is the mix's
    ++n_run;
    if (opt.progress) {
      std::string what = kind;
      if (tj["effect"].is_string()) {
        what.push_back(' ');
        what.append(tj["effect"].get_ref<const std::string&>());
      }
      opt.progress(n_run - 1, opt.cases, what + " (case " + std::to_string(k) + ")");
    }
    const bool store_sigma = k % 3 != 2;
    const auto t0 = std::chrono::steady_clock::now();
    Dataset data;
    // the truth, and (effect and out-of-library cases) the same reality without its hidden
    // difference: their difference is the hidden effect's true fingerprint (detectability below),
    // averaged over reality's bed and M - 1 more packings (the model's ensemble seeds s+1 ... s+M-1,
    // with reality's dt and k), so that z measures the effect and not one trajectory's chaos
    std::vector<std::vector<Trace>> tr_with, tr_without;
    try {
      ModelRunner runner(model, opt.workers > 0 ? opt.workers : omp_get_max_threads());
      const std::size_t C = conditions.size();
      const int Mt = n_hidden > 0 ? std::max(1, opt.diagnose.ensemble) : 1;
      const std::vector<std::string> without(truth.begin() + static_cast<long>(n_hidden), truth.end());
      std::vector<RunSpec> specs;
      for (int q = 0; q < Mt; ++q) {
        std::vector<std::string> extra;
        if (q > 0) extra.push_back("bed.seed=" + std::to_string(model.i("bed.seed") + q));
        auto a = truth_specs(conditions, truth, "impact"), b = truth_specs(conditions, without, "impact");
        for (auto* v : {&a, &b})
          for (auto& sp : *v) sp.sets.insert(sp.sets.end(), extra.begin(), extra.end());
        specs.insert(specs.end(), a.begin(), a.end());
        if (n_hidden > 0) specs.insert(specs.end(), b.begin(), b.end());
      }
      const auto tr = runner.run(specs);
      const std::size_t per = n_hidden > 0 ? 2 * C : C;
      for (int q = 0; q < Mt; ++q) {
        const auto at = tr.begin() + static_cast<long>(per * static_cast<std::size_t>(q));
        tr_with.emplace_back(at, at + static_cast<long>(C));
        if (n_hidden > 0) tr_without.emplace_back(at + static_cast<long>(C), at + static_cast<long>(2 * C));
      }
      data = make_dataset(conditions, tr_with.front(), opt.noise, opt.seed * 1000u + static_cast<unsigned>(k), store_sigma, 5e-4, "impact");
    } catch (const scenarios::InputError& e) {
      // a truth the model cannot run (e.g. a contact stiffer than run.dt allows): not a case
      cases.push_back({{"case", k}, {"kind", kind}, {"truth", tj}, {"skipped", e.what()}});
      continue;
    }
    DiagnoseOptions dopt = opt.diagnose;
    dopt.effects = opt.effects;
    dopt.workers = opt.workers;
    dopt.what_could_hide = false;  // its scores do not use it; it would cost a round of runs per "none"
    const Diagnosis r = diagnose(model, data, dopt);
    const json dj = to_json(r);  // the case record keeps the diagnosis's gap and ranking as written
    const std::vector<RankedEffect>& ranking = r.verdict.ranking;
    const std::string& verdict = r.verdict.verdict;
    const std::string top = ranking.empty() ? "" : ranking[0].effect;
    bool ok = false;
    double shrink = 0.0;
    bool truth_in_ambiguous = false;
    if (kind == "effect") {
      ++n_eff;
      ok = verdict == "effect" && top == tj["effect"].get<std::string>();
      truth_in_ambiguous = verdict == "ambiguous" && (top == tj["effect"].get<std::string>() || r.verdict.runner_up == tj["effect"].get<std::string>());
      n_eff_ok += ok;
      for (const auto& e : ranking)
        if (e.effect == tj["effect"]) { shrink = e.gaps.shrink; break; }
      shrinks.push_back(shrink);
    } else if (kind == "null") {
      ++n_null;
      ok = verdict == "none";
      n_null_alarm += !ok;
    } else {
      ++n_ool;
      ok = verdict == "unexplained";
      n_ool_ok += ok;
    }
    json cj = {{"case", k}, {"kind", kind}, {"truth", tj}, {"verdict", verdict}, {"top", top}, {"correct", ok},
               {"noise_sigma_given", store_sigma}, {"heldout_shrink_of_truth", shrink},
               {"heldout_gap_baseline", dj["heldout_gap_baseline"]}, {"gap", dj["gap"]},
               {"ranking", dj["ranking"]}, {"model_runs", dj["model_runs"]},
               {"truth_in_ambiguous_pair", truth_in_ambiguous}, {"runner_up", dj.contains("runner_up") ? dj["runner_up"] : json(nullptr)},
               {"nested_heldout", dj["nested_heldout"]},
               {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
    // Do the stated intervals cover the truth?  The strength: the true effect's refitted entry when it
    // was named first.  k and mu: the calibration of the answer (the named entry's, else the baseline's)
    // against reality's (k x kfac; mu the model's, or x mfac on the LAMMPS reality).
    {
      json cov;
      if (kind == "effect" && !ranking.empty() && ranking[0].effect == tj["effect"] && ranking[0].refitted) {
        const double st = tj["strength"].get<double>();
        const RankedEffect& e = ranking[0];
        bool a_switch = false;  // rotation: on or off, no strength to cover
        for (const auto& t : kTruth)
          if (e.effect == t.name) a_switch = t.lo == t.hi;
        if (!a_switch)
          cov["strength"] = {{"truth", st}, {"fitted", e.strength}, {"sd1", {e.interval.lo, e.interval.hi}}, {"sd2", {e.interval.lo2, e.interval.hi2}},
                             {"covered_1sd", st >= e.interval.lo && st <= e.interval.hi}, {"covered_2sd", st >= e.interval.lo2 && st <= e.interval.hi2}};
      }
      const bool named = (verdict == "effect" || verdict == "ambiguous") && !ranking.empty() && ranking[0].refitted;
      std::map<std::string, std::array<double, 3>> cal;  // value, lo, hi (one sd)
      if (named) {
        std::map<std::string, double> val(ranking[0].calibration.begin(), ranking[0].calibration.end());
        for (const auto& [key, iv] : ranking[0].calibration_interval) cal[key] = {val[key], iv[0], iv[1]};
      } else {
        for (std::size_t q = 0; q < r.parameters.names.size(); ++q) {
          const long j = static_cast<long>(q);
          const double t = r.calibration.theta(j), sd = r.calibration.theta_sd(j);
          cal[r.parameters.names[q]] = {std::exp(t), std::exp(t - sd), std::exp(t + sd)};
        }
      }
      Scenario ts = model;
      for (const auto& a : truth) ts.set(a);
      for (const auto& [key, v] : cal) {
        const double t = ts.f(key);
        // two sd in log: the interval is symmetric in log theta
        const double l2 = v[1] * v[1] / v[0], h2 = v[2] * v[2] / v[0];
        cov[key] = {{"truth", t}, {"fitted", v[0]}, {"sd1", {v[1], v[2]}}, {"covered_1sd", t >= v[1] && t <= v[2]},
                  {"covered_2sd", t >= l2 && t <= h2}, {"from", named ? "named effect's refit" : "baseline calibration"}};
      }
      cj["interval_coverage"] = cov;
    }
    if (n_hidden > 0) {
      // the calibration values of reality (e.g. its k x kfac) relative to the model's: where the
      // calibration's prior and bounds put a recalibration that would mimic the hidden difference
      Scenario ts = model;
      for (const auto& a : truth) ts.set(a);
      std::vector<double> off;
      for (const auto& key : dopt.calibrate) off.push_back(std::log(ts.f(key) / model.f(key)));
      const RowBasis basis = row_basis(r);
      const Detectability D = detectability(basis, tr_with, tr_without, off);
      const Detectability D1 = detectability(basis, {tr_with.front()}, {tr_without.front()}, off);
      cj["detectability"] = {{"z", D.z}, {"z_no_prior", D.z_no_prior}, {"z_raw", D.z_raw}, {"z_cell_max", D.z_cell_max},
                             {"z_one_bed", D1.z}, {"beds", tr_with.size()},
                             {"clearly_detectable", D.z >= kDetectableZ}};
    }
    cases.push_back(cj);
  }
  // the same scores split by how reality differed from the model (another packing, or the same
  // packing with another time step): the bed-to-bed scatter is the floor of the first kind only
  json by_twin;
  for (const char* kind_of_twin : {"bed.seed", "run.dt"}) {
    int ne = 0, ok = 0, nn = 0, na = 0;
    for (const auto& c : cases) {
      if (c.contains("skipped") || c["truth"]["twin_difference"].get<std::string>().rfind(kind_of_twin, 0) != 0) continue;
      if (c["kind"] == "effect") { ++ne; ok += c["correct"].get<bool>(); }
      if (c["kind"] == "null") { ++nn; na += !c["correct"].get<bool>(); }
    }
    by_twin[kind_of_twin] = {{"effect_cases", ne}, {"top1_accuracy", ne ? json(double(ok) / ne) : json(nullptr)},
                             {"null_cases", nn}, {"null_false_alarm_rate", nn ? json(double(na) / nn) : json(nullptr)}};
  }
  auto median_of = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? json(nullptr) : json(v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
  };
  auto rate = [](int a, int b) { return b > 0 ? json(static_cast<double>(a) / b) : json(nullptr); };
  // the same scores over the clearly detectable cases only (detectability z >= kDetectableZ, decided
  // from the truth before looking at the diagnosis's answer)
  int nd_eff = 0, nd_eff_ok = 0, nd_ool = 0, nd_ool_ok = 0;
  std::vector<double> shrinks_d;
  for (const auto& c : cases) {
    if (c.contains("skipped") || !c.contains("detectability") || !c["detectability"]["clearly_detectable"].get<bool>()) continue;
    if (c["kind"] == "effect") {
      ++nd_eff;
      nd_eff_ok += c["correct"].get<bool>();
      shrinks_d.push_back(c["heldout_shrink_of_truth"].get<double>());
    } else if (c["kind"] == "out_of_library") {
      ++nd_ool;
      nd_ool_ok += c["correct"].get<bool>();
    }
  }
  // how the scores depend on where "detectable" starts: effect cases with z >= each threshold
  json by_z = json::array();
  for (double zmin : {1.0, 1.5, 2.0, kDetectableZ}) {
    int n = 0, ok = 0;
    std::vector<double> sh;
    for (const auto& c : cases) {
      if (c.contains("skipped") || c["kind"] != "effect" || c["detectability"]["z"].get<double>() < zmin) continue;
      ++n;
      ok += c["correct"].get<bool>();
      sh.push_back(c["heldout_shrink_of_truth"].get<double>());
    }
    by_z.push_back({{"z_min", zmin}, {"effect_cases", n}, {"top1_accuracy", rate(ok, n)}, {"median_heldout_shrink", median_of(sh)}});
  }
  // Over ALL cases, each rate with its Wilson 95 % interval; the power curve (top-1 against where the
  // true strength lies in the range it was drawn from, per effect and pooled in thirds of the range)
  // instead of a filter on the truth; the coverage of the stated intervals (nominal: 68.3 % for one
  // standard deviation, 95.4 % for two); the nested held-out shrink of every effect case.
  json scores;
  {
    int amb = 0, amb_truth = 0;
    std::vector<double> nested;
    std::map<std::string, std::array<int, 4>> cover;  // key -> covered 1 sd, covered 2 sd, n
    json power_pts = json::object();
    std::array<std::array<int, 2>, 3> thirds{};
    for (const auto& c : cases) {
      if (c.contains("skipped")) continue;
      if (c["verdict"] == "ambiguous") ++amb;
      if (c["kind"] == "effect") {
        amb_truth += c["truth_in_ambiguous_pair"].get<bool>();
        const std::string e = c["truth"]["effect"].get<std::string>();
        const double rs = relative_strength(e, c["truth"]["strength"].get<double>());
        power_pts[e].push_back({{"strength", c["truth"]["strength"]}, {"relative", rs}, {"correct", c["correct"]}});
        auto& b = thirds[static_cast<std::size_t>(std::clamp(static_cast<int>(rs * 3.0), 0, 2))];
        ++b[1];
        b[0] += c["correct"].get<bool>();
        const json& nh = c["nested_heldout"];
        nested.push_back(nh.is_null() ? 0.0 : nh["shrink"].get<double>());
      }
      for (auto it = c["interval_coverage"].begin(); it != c["interval_coverage"].end(); ++it) {
        auto& v = cover[it.key()];
        v[0] += it.value()["covered_1sd"].get<bool>();
        v[1] += it.value()["covered_2sd"].get<bool>();
        ++v[2];
      }
    }
    json power = {{"by_effect", power_pts}, {"pooled_thirds_of_range", json::array()}};
    for (int q = 0; q < 3; ++q) {
      json b = rate_ci(thirds[static_cast<std::size_t>(q)][0], thirds[static_cast<std::size_t>(q)][1]);
      b["relative_strength"] = {q / 3.0, (q + 1) / 3.0};
      power["pooled_thirds_of_range"].push_back(b);
    }
    json coverage = json::object();
    for (const auto& [k, v] : cover)
      coverage[k] = {{"sd1", rate_ci(v[0], v[2])}, {"sd2", rate_ci(v[1], v[2])}, {"nominal_sd1", 0.683}, {"nominal_sd2", 0.954}};
    scores = {{"top1_all_effect_cases", rate_ci(n_eff_ok, n_eff)},
              {"truth_in_ambiguous_pair", rate_ci(amb_truth, n_eff)},
              {"null_false_alarms", rate_ci(n_null_alarm, n_null)},
              {"unexplained_out_of_library", rate_ci(n_ool_ok, n_ool)},
              {"ambiguous_verdicts", amb},
              {"median_heldout_shrink_of_truth", median_of(shrinks)},
              {"median_nested_heldout_shrink", median_of(nested)},
              {"power_curve", power},
              {"interval_coverage", coverage}};
  }
  return {{"cases", cases}, {"scores", scores}, {"n_effect_cases", n_eff}, {"scores_by_detectability", by_z}, {"n_null_cases", n_null}, {"n_out_of_library_cases", n_ool},
          {"top1_accuracy", rate(n_eff_ok, n_eff)}, {"null_false_alarm_rate", rate(n_null_alarm, n_null)},
          {"median_heldout_shrink", median_of(shrinks)},
          {"unexplained_detection_rate", rate(n_ool_ok, n_ool)},
          {"detectable_z_threshold", kDetectableZ}, {"n_detectable", nd_eff},
          {"top1_accuracy_detectable", rate(nd_eff_ok, nd_eff)}, {"median_heldout_shrink_detectable", median_of(shrinks_d)},
          {"n_out_of_library_detectable", nd_ool}, {"unexplained_detection_rate_detectable", rate(nd_ool_ok, nd_ool)}, {"noise_sigma_m", opt.noise}, {"seed", opt.seed},
          {"twin", lammps ? "lammps" : opt.twin}, {"reality", opt.reality}, {"by_twin", by_twin},
          {"wall_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count()},
          {"targets", {{"top1_accuracy_detectable", ">= 0.85"}, {"null_false_alarm_rate", "<= 0.05"}, {"median_heldout_shrink_detectable", ">= 0.6"}}}};
}

}  // namespace molesim::diagnosis
