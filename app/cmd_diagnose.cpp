// `molesim export-data` and `molesim diagnose` (the sim-to-real diagnosis, docs/diagnosis.md).
#include "app/app.hpp"

#include <H5Cpp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "diagnosis/data.hpp"
#include "diagnosis/diagnose.hpp"
#include "diagnosis/report.hpp"
#include "diagnosis/selfcheck.hpp"
#include "io/h5.hpp"
#include "io/results_h5.hpp"
#include "parallel/spread.hpp"
#include "scenarios/effects_catalog.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

namespace molesim::app {

namespace fs = std::filesystem;
using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::parallel;

// ---- the sim-to-real diagnosis ---------------------------------------------------------------------

namespace {
std::vector<std::string> split_list(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) { if (!cur.empty()) out.push_back(cur); cur.clear(); }
    else if (c != ' ' || sep != ',') cur += c;
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

Scenario load_model(const std::string& path, const std::vector<std::string>& sets) {
  Scenario sc = path.empty() ? Scenario::from_string(molesim::diagnosis::selfcheck_model_toml(), sets, "<built-in self-check model>")
                             : Scenario::load_file(path, sets);
  molesim::scenarios::engine_preflight(sc, "diagnose");  // the diagnosis runs the native engine only so far
  return sc;
}
}  // namespace


// molesim export-data: simulation results in the measured-data layout (docs/diagnosis.md), with
// optional Gaussian noise on depth - how synthetic "real" data are made.
int cmd_export_data(const DataOpts& o) {
  const Scenario model = load_model(o.model, o.sets);
  std::vector<std::vector<std::string>> conds;
  for (const auto& c : o.conditions) conds.push_back(split_list(c, ' '));
  if (conds.empty()) conds = molesim::diagnosis::selfcheck_conditions();
  for (const auto& c : conds) {  // validate before running anything
    Scenario probe = model;
    for (const auto& a : c) probe.set(a);
  }
  if (o.out.empty() || fs::path(o.out).extension() != ".h5") throw InputError("--out '" + o.out + "': a .h5 file is expected");
  const molesim::diagnosis::Gauge gauge{o.accel_noise, o.depth_offset, o.time_origin};
  auto d = molesim::diagnosis::synthesize(model, conds, {}, o.noise, o.seed, !o.no_sigma, o.workers, o.sample_every, o.command, gauge);
  if (!spread_is_root()) return 0;  // every rank ran its share; rank 0 writes
  if (!fs::path(o.out).parent_path().empty()) prepare_out(fs::path(o.out).parent_path().string());
  molesim::diagnosis::write_h5(o.out, d);
  std::printf("%zu runs written to %s (noise %.3g m)\n", d.runs.size(), o.out.c_str(), o.noise);
  return 0;
}


int cmd_diagnose(const DiagOpts& o) {
  namespace dg = molesim::diagnosis;
  std::vector<std::string> sets = o.sets;
  if (o.selfcheck && o.reality == "lammps" && o.model.empty())
    // the built-in model with the switches a LAMMPS reality shares (dg::SelfcheckOptions::reality)
    sets.insert(sets.begin(), {"material.damping=always", "material.friction_cap=absolute", "bed.bottom=standard"});
  if (o.reality != "native" && !o.selfcheck) throw InputError("--reality '" + o.reality + "': only with --selfcheck (it says where the self-check's data come from)");
  const Scenario model = load_model(o.model, sets);
  dg::DiagnoseOptions dopt;
  dopt.effects = split_list(o.effects, ',');
  for (const auto& e : dopt.effects)
    if (!find_effect(e)) {
      std::string all;
      for (const auto& x : effects_catalog()) all += (all.empty() ? "" : ", ") + x.name;
      throw InputError("--effects '" + e + "': unknown effect; allowed " + all);
    }
  for (const auto& k : split_list(o.calibrate, ','))
    if (!find_key(k) || find_key(k)->type != KType::Float) throw InputError("--calibrate '" + k + "': not a float scenario key (e.g. material.k)");
  dopt.calibrate = split_list(o.calibrate, ',');
  dopt.workers = o.workers;
  dopt.calib_iterations = o.iterations;
  dopt.ensemble = o.ensemble;
  dopt.ambiguity_dchi2 = o.ambiguity;
  dopt.extra_conditions = !o.no_extra_conditions;
  dopt.bed_covariance = o.bed_covariance;
  dopt.broyden = o.jacobian == "broyden";
  dopt.noise_stop = o.stop_at_noise;
  dopt.nuisance.depth_offset_sigma = o.depth_offset_sigma;
  dopt.nuisance.time_origin_sigma = o.time_origin_sigma;
  const bool root = spread_is_root();  // under mpirun every rank runs its share of the model runs
  const bool tty = root && !o.quiet && ::isatty(2);
  const auto t0 = std::chrono::steady_clock::now();
  if (tty)
    dopt.progress = [t0](const std::string& stage, long done, long total) {
      std::fprintf(stderr, "\r  %-28s run %ld / %ld   (%.0f s)      ", stage.c_str(), done, total, seconds_since(t0));
      if (done == total) std::fputc('\n', stderr);
    };
  if (o.selfcheck) {
    if (!o.data.empty()) throw InputError("--selfcheck makes its own data: drop --data '" + o.data + "'");
    dg::SelfcheckOptions so;
    so.truths = split_list(o.truths, ',');
    for (const auto& e : so.truths)
      if (!find_effect(e)) throw InputError("--truths '" + e + "': unknown effect");
    so.kinds = split_list(o.case_kinds, ',');
    for (const auto& k : so.kinds)
      if (k != "null" && k != "effect" && k != "out_of_library")
        throw InputError("--case-kinds '" + k + "': unknown case kind; allowed: null, effect, out_of_library");
    if (root) prepare_out(o.out);
    so.cases = o.cases;
    so.seed = o.seed;
    so.workers = o.workers;
    so.noise = o.noise;
    so.twin = o.twin;
    so.reality = o.reality;
    so.effects = dopt.effects;
    so.diagnose = dopt;
    if (root && !o.quiet) so.progress = [t0](int k, int n, const std::string& what) { std::fprintf(stderr, "case %d / %d: %s  (%.0f s)\n", k + 1, n, what.c_str(), seconds_since(t0)); };
    const json s = dg::selfcheck(model, dg::selfcheck_conditions(), so);
    if (!root) return 0;
    h5::write_text_atomic(o.out + "/selfcheck.json", s.dump(2) + "\n");
    h5::write_text_atomic(o.out + "/selfcheck.md", dg::selfcheck_markdown(s));
    if (!o.quiet)
      std::printf("self-check, %d cases: top-1 %s (95 %% interval %s), null false alarms %s (%s), median held-out shrink %s, unexplained detected %s; "
                  "clearly detectable (%d): top-1 %s, median shrink %s (%.0f s)\n", o.cases,
                  s["top1_accuracy"].dump().c_str(), s["scores"]["top1_all_effect_cases"]["ci95"].dump().c_str(),
                  s["null_false_alarm_rate"].dump().c_str(), s["scores"]["null_false_alarms"]["ci95"].dump().c_str(), s["median_heldout_shrink"].dump().c_str(),
                  s["unexplained_detection_rate"].dump().c_str(), s["n_detectable"].get<int>(), s["top1_accuracy_detectable"].dump().c_str(),
                  s["median_heldout_shrink_detectable"].dump().c_str(), seconds_since(t0));
    return 0;
  }
  if (o.data.empty()) throw InputError("diagnose: --data DATA.h5|manifest.toml is required (or --selfcheck)");
  const dg::Dataset data = dg::read_data(o.data);
  if (root && o.stop_at_noise && !data.runs.empty() && data.runs.front().command == "impact")
    // measured (docs/diagnosis.md, "Cost"): on impact data nearby points share their packings' chaos, the
    // floor is too high, calibrations end at their start; 22 null cases gave 6 false alarms instead of 2
    std::fprintf(stderr, "molesim: warning: --stop-at-noise is made for hammering data; on impact data its noise floor is too high "
                         "and raised false alarms in the self-check (docs/diagnosis.md, \"Cost\")\n");
  if (root) prepare_out(o.out);
  const dg::Diagnosis r = dg::diagnose(model, data, dopt);
  if (!root) return 0;
  const std::string model_origin = o.model.empty() ? "<built-in>" : o.model;
  nlohmann::json j = dg::to_json(r);
  j["data"] = o.data;
  j["model"] = model_origin;
  j["wall_s"] = seconds_since(t0);
  {
    h5::AtomicH5 f(o.out + "/diagnosis.h5");
    H5::Group top = f.root();
    h5::attr(top, "command", "diagnose");
    h5::attr(top, "scenario", model.to_toml());
    for (const auto& s : dg::overlay_series(r)) {
      H5::Group g = top.createGroup(s.name);
      h5::write(g, "t", s.t);
      h5::write(g, "data", s.data);
      h5::write(g, "baseline", s.baseline);
      h5::write(g, "best", s.best);
    }
    f.commit();
  }
  h5::write_text_atomic(o.out + "/diagnosis.json", j.dump(2) + "\n");
  h5::write_text_atomic(o.out + "/report.md", dg::report_markdown(r, o.data, model_origin));
  h5::write_text_atomic(o.out + "/scenario.toml", model.to_toml());
  if (!o.quiet) {
    const auto& ranking = r.verdict.ranking;
    std::printf("verdict: %s", r.verdict.verdict.c_str());
    if (!ranking.empty()) std::printf("   best: %s (held-out shrink %.2f)", ranking[0].effect.c_str(), ranking[0].gaps.shrink);
    std::printf("   (%ld model runs, %.0f s) -> %s/report.md\n", r.model_runs, seconds_since(t0), o.out.c_str());
  }
  if (!o.no_plot) plot(o.out, "diagnosis", o.quiet);
  return 0;
}

}  // namespace molesim::app
