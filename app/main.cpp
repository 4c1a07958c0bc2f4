// The molesim command.  Thin: parse the command line, load and validate the scenario, call a runner
// in scenarios/, write summary.json + results.h5 atomically, optionally plot.  Bad input: one line on
// stderr and exit code 2.
//
// Under mpirun/srun the independent runs of a command (tips, per-tip hammer runs) are spread over the
// ranks (parallel/spread.hpp, docs/parallel.md); rank 0 alone prints and writes the output.
#include <CLI/CLI.hpp>
#include <H5Cpp.h>
#include <mpi.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "diagnosis/data.hpp"
#include "diagnosis/diagnose.hpp"
#include "diagnosis/report.hpp"
#include "diagnosis/selfcheck.hpp"
#include "io/bed_io.hpp"
#include "runs/bench.hpp"
#include "io/codec.hpp"
#include "io/checkpoint.hpp"
#include "scenarios/effects_catalog.hpp"
#include "io/h5.hpp"
#include "runs/hammer.hpp"
#include "runs/impact.hpp"
#include "scenarios/scenario.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"
#include "parallel/spread.hpp"
#include "runs/tips.hpp"
#include "io/results_h5.hpp"
#include "io/xdmf.hpp"

#ifndef MOLESIM_SOURCE_DIR
#define MOLESIM_SOURCE_DIR "."
#endif

namespace fs = std::filesystem;
using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::runs;
using namespace molesim::parallel;
namespace mole = molesim::mole;
using nlohmann::json;

namespace {

struct Common {
  std::string scenario;
  std::vector<std::string> sets;
  std::string out;
  bool quiet = false;
  bool no_plot = false;
};

void add_common(CLI::App* c, Common& o) {
  c->add_option("scenario", o.scenario, "scenario file (TOML)")->required();
  c->add_option("--set", o.sets, "override a scenario key: --set key=value (repeatable)");
  c->add_option("--out", o.out, "output directory")->required();
  c->add_flag("--quiet,-q", o.quiet, "no progress on stderr");
  c->add_flag("--no-plot", o.no_plot, "do not write PNG plots");
}

// Progress on stderr, only when stderr is a terminal and not --quiet: one line rewritten in place
// (at most 4 times a second) with how far the run is, steps per second and the ETA.  Runs come in
// phases (the tips of a study, the tips of a compare_tips hammering run): a phase starts when `done`
// drops.  The ETA is the rate of progress of the current phase (since its first report) applied to
// what is left of it, plus the mean wall time of the finished phases times the phases still to come.
// For impacts it is an upper bound: a penetrator at rest ends its impact before run.duration.
struct ProgressLine {
  std::string unit;  // "s" (simulated time), "stroke", "step"
  std::vector<std::string> phases;
  bool upper_bound = false;
  using clock = std::chrono::steady_clock;
  std::size_t phase = 0;
  double last_done = -1.0;
  clock::time_point ref_wall, phase_start, last_print;
  double ref_done = 0.0;
  long ref_steps = 0;
  double finished_wall = 0.0;
  bool open = false;  // a line is on screen without its newline

  static double secs(clock::duration d) { return std::chrono::duration<double>(d).count(); }
  static std::string hms(double s) {
    char b[32];
    const long t = std::lround(s);
    if (t >= 3600) std::snprintf(b, sizeof b, "%ldh%02ldm", t / 3600, (t / 60) % 60);
    else if (t >= 60) std::snprintf(b, sizeof b, "%ldm%02lds", t / 60, t % 60);
    else std::snprintf(b, sizeof b, "%lds", t);
    return b;
  }
  void report(double done, double total, long steps) {
    const auto now = clock::now();
    if (last_done < 0.0 || done < last_done) {  // the first report of a phase
      if (last_done >= 0.0) { finished_wall += secs(now - phase_start); ++phase; }
      phase_start = ref_wall = now;
      ref_done = done;
      ref_steps = steps;
      last_done = done;
      return;
    }
    last_done = done;
    const bool end = done >= total;
    if (!end && secs(now - last_print) < 0.25) return;
    last_print = now;
    const double w = std::max(secs(now - ref_wall), 1e-9);
    const double rate = (done - ref_done) / w, sps = static_cast<double>(steps - ref_steps) / w;
    double eta = rate > 0.0 ? (total - done) / rate : -1.0;
    const std::size_t left = phases.size() > phase + 1 ? phases.size() - phase - 1 : 0;
    if (eta >= 0.0 && left > 0) {
      const double per_phase = phase > 0 ? finished_wall / static_cast<double>(phase) : secs(now - phase_start) + eta;
      eta += per_phase * static_cast<double>(left);
    }
    std::string head;
    if (phases.size() > 1) head = "[" + phases[std::min(phase, phases.size() - 1)] + " " + std::to_string(phase + 1) + "/" + std::to_string(phases.size()) + "] ";
    char line[256];
    if (unit == "s")
      std::snprintf(line, sizeof line, "t = %.4f / %.3f s", done, total);
    else
      std::snprintf(line, sizeof line, "%s %.0f / %.0f", unit.c_str(), done, total);
    const std::string eta_s = eta < 0.0 ? "?" : (upper_bound ? "<= " : "") + hms(eta);
    std::fprintf(stderr, "\r  %s%s   %.0f steps/s   ETA %s\033[K", head.c_str(), line, sps, eta_s.c_str());
    open = true;
    if (end && left == 0) finish();
  }
  void finish() {
    if (open) std::fputc('\n', stderr);
    open = false;
  }
};

struct ProgressHandle {
  Progress fn;  // empty when quiet
  std::shared_ptr<ProgressLine> line;
  void finish() const { if (line) line->finish(); }
};

ProgressHandle progress_fn(bool quiet, const std::string& unit, std::vector<std::string> phases = {}) {
  if (quiet || !::isatty(2)) return {};
  auto line = std::make_shared<ProgressLine>();
  line->unit = unit;
  line->phases = std::move(phases);
  line->upper_bound = unit == "s";
  return {[line](double done, double total, long steps) { line->report(done, total, steps); }, line};
}

void prepare_out(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw InputError("--out '" + dir + "': cannot create the directory");
}

void plot(const std::string& dir, const std::string& kind, bool quiet) {
  const std::string py = "/usr/bin/python3";
  const std::string script = std::string(MOLESIM_SOURCE_DIR) + (kind == "diagnosis" ? "/tools/plot_diagnosis.py" : "/tools/plot.py");
  if (!fs::exists(py) || !fs::exists(script)) {
    if (!quiet) std::cerr << "molesim: plots skipped (" << py << " or " << script << " missing)\n";
    return;
  }
  const std::string cmd = py + " '" + script + "' " + (kind == "diagnosis" ? "" : kind) + " '" + dir + "'" + (quiet ? " >/dev/null 2>&1" : "");
  if (std::system(cmd.c_str()) != 0) std::cerr << "molesim: plotting failed (results are complete)\n";
}

json base_summary(const Scenario& sc, const std::string& command, const BedInfo& bi) {
  return {{"command", command}, {"scenario_file", sc.origin}, {"bed_file", bi.bed_file}, {"bed_cache", bi.cache_file},
          {"bed_from_cache", bi.from_cache}, {"bed_relax_time_s", bi.relax.time},
          {"bed_relax_converged", bi.relax.converged}, {"bed_build_wall_s", bi.build_wall_s},
          {"mpi_ranks", spread_size()}};
}


// Penetration phase (Ciamarra et al. 2004: nearly constant deceleration): least-squares line through
// v(t) over the samples with 0.2 v0 < v < 0.8 v0 before the first stop; deceleration = -slope, and R^2.
json penetration_fit(const ImpactResult& r) {
  if (r.velocity.empty()) return nullptr;
  const double v0 = r.velocity.front();
  double n = 0, st = 0, sv = 0, stt = 0, stv = 0, svv = 0, t0 = -1, t1 = -1;
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    const double v = r.velocity[k];
    if (v <= 0.2 * v0) break;
    if (v >= 0.8 * v0) continue;
    if (t0 < 0) t0 = r.t[k];
    t1 = r.t[k];
    n += 1; st += r.t[k]; sv += v; stt += r.t[k] * r.t[k]; stv += r.t[k] * v; svv += v * v;
  }
  if (n < 3) return nullptr;
  const double cov = stv - st * sv / n, vt = stt - st * st / n, vv = svv - sv * sv / n;
  const double slope = cov / vt;
  return {{"from_s", t0}, {"to_s", t1}, {"deceleration_mps2", -slope}, {"r_squared", vv > 0 ? cov * cov / (vt * vv) : 1.0}};
}

// What every run command does first: load and validate the scenario, create DIR, build or load the
// bed, and (run.checkpoint_every > 0) start the checkpoints; or, for `molesim resume DIR`, all of it
// from DIR's checkpoint manifest.
struct Prepared {
  Scenario sc;
  molesim::granular::BedState bed;
  BedInfo bed_info;
  std::chrono::steady_clock::time_point t0;
  std::unique_ptr<Checkpoints> ck;  // null: checkpoints off
};

// Under MPI: every rank loads and validates the scenario (a bad one fails on all ranks alike, before
// any run); rank 0 alone creates DIR and builds or loads the bed, which it then sends to the others,
// so that all ranks run on the identical bed whatever their view of the bed cache.
Prepared prepare(const Common& o, const std::string& command) {
  Prepared p{{}, {}, {}, std::chrono::steady_clock::now(), nullptr};
  spread_on_every_rank([&] {
    p.sc = Scenario::load_file(o.scenario, o.sets);
    preflight(p.sc);
  });
  const auto bed_bytes = spread(1, [&](std::size_t) {
    prepare_out(o.out);
    h5::remove_stale_temporaries(o.out);
    // summary.json marks a finished run (see `molesim resume`): an earlier run's must not outlive this start
    std::error_code ec;
    fs::remove(o.out + "/summary.json", ec);
    h5::write_text_atomic(o.out + "/scenario.toml", p.sc.to_toml());
    p.bed = make_bed(p.sc, &p.bed_info, !o.quiet);
    return spread_size() > 1 ? codec::encode(p.bed, p.bed_info) : std::string();
  });
  if (!spread_is_root()) codec::decode(bed_bytes[0], p.bed, p.bed_info);
  // checkpoints are written by rank 0 only (under MPI the other ranks' sub-runs are not checkpointed)
  if (spread_is_root() && p.sc.f("run.checkpoint_every") > 0.0)
    p.ck = Checkpoints::start(o.out, p.sc.f("run.checkpoint_every"),
                              Manifest{command, p.sc.to_toml(), p.sc.origin, threads(p.sc), p.bed_info, p.bed});
  return p;
}

Prepared prepare_resume(const std::string& dir, std::string& command) {
  Prepared p{Scenario::defaults(), {}, {}, std::chrono::steady_clock::now(), Checkpoints::open(dir)};
  h5::remove_stale_temporaries(dir);
  h5::remove_stale_temporaries(Checkpoints::dir_of(dir));
  const Manifest& m = p.ck->manifest();
  p.sc = Scenario::from_string(m.scenario, {}, m.origin);
  p.bed = m.bed;
  p.bed_info = m.bed_info;
  command = m.command;
  // bit-for-bit continuation needs the original thread count (the force sums are per-thread partial sums)
  set_default_threads(m.threads);
  if (threads(p.sc) != m.threads)
    throw InputError("resume '" + dir + "': run.threads = " + std::to_string(p.sc.i("run.threads")) + " gives " +
                     std::to_string(threads(p.sc)) + " threads; allowed: the original run's " + std::to_string(m.threads));
  return p;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// results.h5 (scenario and command attributes + the command's groups), summary.json, scenario.toml;
// each written under a temporary name and renamed.
// A run stopped by a blow-up (`incomplete` non-empty) writes the same files, marked: root attribute
// and summary key `incomplete` = the blow-up message.
void write_outputs(const Common& o, const Scenario& sc, const std::string& command,
                   const std::function<void(H5::Group&)>& groups, json summary, const std::string& incomplete = "") {
  if (!incomplete.empty()) summary["incomplete"] = incomplete;
  {
    h5::AtomicH5 f(o.out + "/results.h5");
    H5::Group root = f.root();
    h5::attr(root, "scenario", sc.to_toml());
    h5::attr(root, "command", command);
    groups(root);
    if (!incomplete.empty() && !root.attrExists("incomplete")) h5::attr(root, "incomplete", incomplete);
    f.commit();
  }
  // ParaView descriptor of the bed snapshots (none: remove a stale one from an earlier run in DIR)
  if (write_xdmf(o.out + "/results.h5", o.out + "/results.xmf") == 0) {
    std::error_code ec;
    fs::remove(o.out + "/results.xmf", ec);
  }
  h5::write_text_atomic(o.out + "/scenario.toml", sc.to_toml());
  h5::write_text_atomic(o.out + "/summary.json", summary.dump(2) + "\n");  // last: it marks the run finished
}

// Exit code of a run stopped by a blow-up (docs/hdf5.md, README): its results are written, marked.
constexpr int kExitBlowUp = 3;

int blow_up_exit(const Common& o, const std::string& incomplete) {
  std::cerr << "molesim: " << incomplete << " (results up to it kept in " << o.out << ", marked incomplete)\n";
  return kExitBlowUp;
}

int cmd_impact(const Common& o, Prepared p) {
  const Scenario& sc = p.sc;
  const ProgressHandle prog = progress_fn(o.quiet, "s");
  // one run: on rank 0 (spread's task 0); the other ranks only wait
  ImpactResult r = std::move(spread_map<ImpactResult>(
      1, [&](std::size_t) { return run_impact(sc, p.bed, penetrator_body(sc), false, prog.fn, slot_of(p.ck.get(), 0)); },
      [](const ImpactResult& x) { return codec::encode(x); }, codec::decode_impact)[0]);
  prog.finish();
  if (!spread_is_root()) return r.incomplete.empty() ? 0 : kExitBlowUp;
  const double wall = seconds_since(p.t0);
  json s = base_summary(sc, "impact", p.bed_info);
  s["penetration_phase"] = penetration_fit(r);
  s.update({{"name", r.name}, {"final_depth_m", r.final_depth}, {"max_depth_m", r.max_depth},
            {"stop_time_s", r.stop_time}, {"stopped", r.stopped}, {"passed_through_bed", r.passed_through}, {"settled_under_effects", r.settled}, {"settle_time_s", r.settle_time}, {"particles", r.particles}, {"steps", r.steps},
            {"wall_s", wall}, {"impact_wall_s", r.wall_s}, {"tip_length_m", r.tip_length}});
  write_outputs(o, sc, "impact", [&](H5::Group& root) { write_impact(root, r); }, s, r.incomplete);
  if (p.ck) p.ck->finish();  // also after a blow-up: a resume would only repeat it
  if (!r.incomplete.empty()) {
    if (sc.b("run.plot") && !o.no_plot) plot(o.out, "impact", true);
    return blow_up_exit(o, r.incomplete);
  }
  if (!o.quiet)
    std::printf("%s: final depth %.2f mm, max %.2f mm, at rest at t = %.4f s (%ld steps, %.1f s wall)\n", r.name.c_str(),
                1e3 * r.final_depth, 1e3 * r.max_depth, r.stop_time, r.steps, wall);
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "impact", o.quiet);
  return 0;
}

int cmd_tips(const Common& o, Prepared p) {
  const Scenario& sc = p.sc;
  std::vector<std::string> phases;
  for (const auto& [kind, angle] : tip_list(sc)) phases.push_back(kind == "cone" ? "cone" + std::to_string(std::lround(angle)) : kind);
  if (sc.b("tips.wall_contrast")) phases.insert(phases.end(), {"standard wall", "absorbing wall"});
  if (concurrent_workers(sc, phases.size()) > 1) phases.clear();  // side by side: one summed progress
  const ProgressHandle prog = progress_fn(o.quiet, "s", phases);
  TipsResult tr = run_tips(sc, p.bed, prog.fn, p.ck.get());
  prog.finish();
  if (!spread_is_root()) return tr.incomplete.empty() ? 0 : kExitBlowUp;
  const double wall = seconds_since(p.t0);
  json s = base_summary(sc, "tips", p.bed_info);
  s.update(tr.summary);
  s["particles"] = p.bed.n;
  s["wall_s"] = wall;
  write_outputs(o, sc, "tips", [&](H5::Group& root) {
    H5::Group tg = h5::group(root, "tips");
    for (const auto& r : tr.tips) {
      H5::Group g = h5::group(tg, r.name);
      write_impact(g, r);
    }
    if (!tr.wall_contrast.empty()) {
      H5::Group wg = h5::group(root, "wall_contrast");
      for (const auto& r : tr.wall_contrast) {
        H5::Group g = h5::group(wg, r.bottom);
        write_impact(g, r);
      }
    }
  }, s, tr.incomplete);
  if (p.ck) p.ck->finish();
  if (!tr.incomplete.empty()) {
    if (sc.b("run.plot") && !o.no_plot) plot(o.out, "tips", true);
    return blow_up_exit(o, tr.incomplete);
  }
  if (!o.quiet) {
    std::printf("%-8s %9s %14s %13s\n", "tip", "angle", "final depth", "tip length");
    for (const auto& j : tr.summary["tips"]) {
      std::string a = j["angle_deg"].is_null() ? "-" : std::to_string(static_cast<int>(j["angle_deg"].get<double>()));
      std::printf("%-8s %9s %11.2f mm %10.2f mm\n", j["name"].get<std::string>().c_str(), a.c_str(),
                  1e3 * j["final_depth_m"].get<double>(), 1e3 * j["tip_length_m"].get<double>());
    }
    std::printf("depth increases as the angle decreases: %s   (%.1f s wall)\n",
                tr.summary["depth_increases_as_angle_decreases"].get<bool>() ? "yes" : "NO", wall);
  }
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "tips", o.quiet);
  return 0;
}


json stroke_json(const HammerResult& r) {
  json a = json::array();
  for (const auto& s : r.strokes)
    a.push_back({{"index", s.index}, {"depth_m", s.depth}, {"progress_m", s.progress}, {"recoil_m", s.recoil},
                 {"casing_peak_velocity_mps", s.v_peak}, {"energy_closure", s.closure}, {"duration_s", s.duration},
                 {"at_rest", s.at_rest}, {"released_J", s.released}, {"work_bed_J", s.work_bed},
                 {"work_bed_bedside_J", s.work_bed_bedside}, {"max_overlap_fraction", s.max_overlap_fraction}});
  return a;
}

json hammer_json(const HammerResult& r) {
  double worst_closure = 0.0, worst_overlap = 0.0, min_prog = 1e300;
  bool stair = true;
  for (const auto& s : r.strokes) {
    worst_closure = std::max(worst_closure, s.closure);
    worst_overlap = std::max(worst_overlap, s.max_overlap_fraction);
    min_prog = std::min(min_prog, s.progress);
    stair = stair && s.progress >= -s.recoil - 1e-12;
  }
  json j = {{"name", r.name}, {"initial_depth_m", r.initial_depth}, {"final_depth_m", r.final_depth},
            {"mean_progress_per_stroke_m", r.mean_progress}, {"max_energy_closure", worst_closure},
            {"max_overlap_fraction", worst_overlap}, {"min_progress_m", min_prog},
            {"slice_fraction", r.slice_fraction}, {"settled_under_effects", r.settled}, {"settle_time_s", r.settle_time}, {"particles", r.particles}, {"steps", r.steps}, {"run_wall_s", r.wall_s}};
  j["angle_deg"] = std::isnan(r.angle_deg) ? json(nullptr) : json(r.angle_deg);
  return j;
}

int cmd_hammer(const Common& o, Prepared p) {
  const Scenario& sc = p.sc;
  std::vector<HammerResult> runs;
  std::vector<mole::TipSpec> tips;
  if (sc.b("hammer.compare_tips")) {
    for (const auto& [kind, angle] : tip_list(sc)) {
      mole::TipSpec t = mole_tip(sc);
      t.kind = kind == "ogive" ? mole::TipKind::Ogive : mole::TipKind::Cone;
      if (kind == "cone") t.angle_deg = angle;
      tips.push_back(t);
    }
  } else {
    tips.push_back(mole_tip(sc));
  }
  std::vector<std::string> phases;
  const int workers = concurrent_workers(sc, tips.size());  // run.concurrent_runs (setup.hpp)
  if (tips.size() > 1 && workers == 1)
    for (const auto& t : tips) phases.push_back(t.name());
  const ProgressHandle prog = progress_fn(o.quiet, "stroke", phases);
  ConcurrentProgress together(prog.fn, tips.size());
  const Scenario run_sc = tips.size() > 1 ? study_run(sc) : sc;
  std::string incomplete;
  // the per-tip runs are independent: spread over the MPI ranks, if any (all run; the serial
  // semantics - stop at the first blow-up, keep the runs before it - are applied to the results)
  runs = spread_map<HammerResult>(
      tips.size(),
      [&](std::size_t i) {
        return run_hammer(run_sc, p.bed, tips[i], workers > 1 ? together.of(i) : prog.fn, slot_of(p.ck.get(), i, tips.size() > 1));
      },
      [](const HammerResult& x) { return codec::encode(x); }, codec::decode_hammer, workers);
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (!runs[i].incomplete.empty()) {
      incomplete = runs[i].incomplete;
      runs.resize(i + 1);
      break;
    }
  prog.finish();
  if (!spread_is_root()) return incomplete.empty() ? 0 : kExitBlowUp;
  const double wall = seconds_since(p.t0);
  json s = base_summary(sc, "hammer", p.bed_info);
  if (runs.size() == 1) {
    s.update(hammer_json(runs[0]));
    s["strokes"] = stroke_json(runs[0]);
  } else {
    json arr = json::array();
    for (const auto& r : runs) {
      json j = hammer_json(r);
      j["strokes"] = stroke_json(r);
      arr.push_back(j);
    }
    s["tips"] = arr;
    // multi-cycle ranking vs the single-impact finding (depth grows as the cone angle shrinks)
    std::vector<std::pair<double, double>> cones;
    for (const auto& r : runs)
      if (!std::isnan(r.angle_deg)) cones.emplace_back(r.angle_deg, r.mean_progress);
    std::sort(cones.begin(), cones.end(), [](auto a, auto b) { return a.first > b.first; });
    json disagree = json::array();
    for (std::size_t k = 1; k < cones.size(); ++k)
      if (!(cones[k].second > cones[k - 1].second))
        disagree.push_back({{"sharper_deg", cones[k].first}, {"blunter_deg", cones[k - 1].first},
                            {"progress_sharper_m", cones[k].second}, {"progress_blunter_m", cones[k - 1].second}});
    s["ranking_agrees_with_single_impact"] = disagree.empty();
    // single impact: the ogive goes about as deep as the 25 deg cone (paper Fig. 13); over many strokes?
    const HammerResult* og = nullptr;
    const HammerResult* c25 = nullptr;
    for (const auto& r : runs) {
      if (r.name == "ogive") og = &r;
      if (r.name == "cone25") c25 = &r;
    }
    if (og && c25) {
      json oc = {{"ogive_progress_m", og->mean_progress}, {"cone25_progress_m", c25->mean_progress},
                {"ratio", og->mean_progress / c25->mean_progress}};
      // the cone whose progress is closest to the ogive's
      double best = 1e300;
      for (const auto& c : cones)
        if (std::abs(c.second - og->mean_progress) < best) { best = std::abs(c.second - og->mean_progress); oc["closest_cone_deg"] = c.first; }
      s["ogive_vs_cone25"] = oc;
    }
    s["ranking_disagreements"] = disagree;
  }
  s["wall_s"] = wall;
  write_outputs(o, sc, "hammer", [&](H5::Group& root) {
    if (runs.size() == 1) {
      write_hammer(root, runs[0]);
      return;
    }
    H5::Group tg = h5::group(root, "tips");
    for (const auto& r : runs) {
      H5::Group g = h5::group(tg, r.name);
      write_hammer(g, r);
    }
  }, s, incomplete);
  if (p.ck) p.ck->finish();
  if (!incomplete.empty()) {
    if (sc.b("run.plot") && !o.no_plot) plot(o.out, "hammer", true);
    return blow_up_exit(o, incomplete);
  }
  if (!o.quiet) {
    for (const auto& r : runs)
      std::printf("%-8s %4zu strokes: depth %.2f -> %.2f mm, mean progress %.3f mm/stroke\n", r.name.c_str(),
                  r.strokes.size(), 1e3 * r.initial_depth, 1e3 * r.final_depth, 1e3 * r.mean_progress);
    std::printf("(%.1f s wall)\n", wall);
  }
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "hammer", o.quiet);
  return 0;
}

// molesim bench: the measured workload of issue 5 - the paper's bed (bidisperse discs, Eq. 3/4, periodic
// sides, absorbing bottom) with a disc projectile impact (r = 22.3 mm, 32.2 g, 3.6 m/s, as the peer
// measurements in ../shared/reference/peers.md), velocity Verlet at 2e-5 s.  Only the stepping loop is timed.
struct BenchOpts {
  BenchOptions run;
  std::string out;
  bool quiet = false;
};

int cmd_bench(const BenchOpts& b) {
  if (!spread_is_root()) return 0;  // a throughput measurement of one process: rank 0 only
  prepare_out(b.out);
  BenchOptions o = b.run;
  o.verbose = !b.quiet;
  const ProgressHandle prog = progress_fn(b.quiet, "step");
  const BenchResult r = run_bench(o, prog.fn);
  prog.finish();
  struct rusage ru {};
  ::getrusage(RUSAGE_SELF, &ru);
  // The first eight keys are the contract read by bench/compare_lammps; the rest are diagnostics.
  json s = {{"command", "bench"}, {"particles", r.particles}, {"steps", r.steps}, {"threads", r.threads},
            {"integrator", o.integrator}, {"dt_s", r.dt}, {"particle_steps_per_s", r.particle_steps_per_s},
            {"force_evaluations_per_s", r.force_evaluations_per_s}, {"neighbour_rebuilds", r.rebuilds},
            {"peak_rss_bytes", static_cast<long>(ru.ru_maxrss) * 1024L}, {"wall_s", r.wall_s},
            {"cpu_s", r.cpu_s}, {"particle_steps_per_cpu_s", static_cast<double>(r.particles) * r.steps / r.cpu_s},
            {"pairs_per_disc", r.pairs_per_disc}, {"width_m", r.width}, {"tile", o.tile},
            {"time_split_s", {{"neighbour", r.t_neighbour}, {"pair_forces", r.t_pairs}, {"walls_bodies", r.t_walls_bodies},
                              {"integration", r.t_integration}}},
            {"bed_from_cache", r.bed_from_cache}};
  h5::write_text_atomic(b.out + "/summary.json", s.dump(2) + "\n");
  if (!b.quiet)
    std::printf("%zu discs x %ld steps (%s, %d threads): %.3g particle-steps/s, %.1f s wall, %.1f s cpu, %ld rebuilds\n",
                r.particles, r.steps, o.integrator.c_str(), r.threads, r.particle_steps_per_s, r.wall_s, r.cpu_s,
                r.rebuilds);
  return 0;
}
// `molesim effects`: the candidate-effects catalogue (scenarios/effects_catalog.hpp), as JSON or a table.
int cmd_effects(bool as_json) {
  if (as_json) {
    std::cout << effects_json() << "\n";
    return 0;
  }
  for (const auto& e : effects_catalog()) {
    std::printf("%s%s\n  %s\n", e.name.c_str(), e.acts_on_impact ? "" : "  (mole only)", e.description.c_str());
    for (const auto& key : e.params) {
      const KeySpec* k = find_key(key);
      const double def = k->type == KType::Int ? double(std::get<long>(k->def)) : std::get<double>(k->def);
      std::printf("    %-44s default %-8g range [%g, %g] %s\n", key.c_str(), def, k->min, k->max, k->unit.c_str());
    }
  }
  std::printf("switch one on: --set effects.<name>.enabled=true --set effects.<name>.<parameter>=<value>\n");
  return 0;
}

// ---- the sim-to-real diagnosis ---------------------------------------------------------------------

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
  if (path.empty()) return Scenario::from_string(molesim::diagnosis::selfcheck_model_toml(), sets, "<built-in self-check model>");
  return Scenario::load_file(path, sets);
}

struct DataOpts {
  std::string model, out;
  std::vector<std::string> conditions, sets;
  double noise = 1e-4, sample_every = 5e-4;
  unsigned seed = 1;
  bool no_sigma = false;
  std::string command = "impact";
  int workers = 0;
};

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
  auto d = molesim::diagnosis::synthesize(model, conds, {}, o.noise, o.seed, !o.no_sigma, o.workers, o.sample_every, o.command);
  if (!spread_is_root()) return 0;  // every rank ran its share; rank 0 writes
  if (!fs::path(o.out).parent_path().empty()) prepare_out(fs::path(o.out).parent_path().string());
  molesim::diagnosis::write_h5(o.out, d);
  std::printf("%zu runs written to %s (noise %.3g m)\n", d.runs.size(), o.out.c_str(), o.noise);
  return 0;
}

struct DiagOpts {
  std::string model, data, out, effects, truths, calibrate = "material.k,material.mu";
  std::vector<std::string> sets;
  bool selfcheck = false, quiet = false, no_plot = false;
  int cases = 10, workers = 0, iterations = 5, ensemble = 4;
  std::string twin = "alternate";
  unsigned seed = 1;
  double noise = 1e-4;
};

int cmd_diagnose(const DiagOpts& o) {
  namespace dg = molesim::diagnosis;
  const Scenario model = load_model(o.model, o.sets);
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
    if (root) prepare_out(o.out);
    dg::SelfcheckOptions so;
    so.cases = o.cases;
    so.seed = o.seed;
    so.workers = o.workers;
    so.noise = o.noise;
    so.twin = o.twin;
    so.effects = dopt.effects;
    so.truths = split_list(o.truths, ',');
    for (const auto& e : so.truths)
      if (!find_effect(e)) throw InputError("--truths '" + e + "': unknown effect");
    so.diagnose = dopt;
    if (root && !o.quiet) so.progress = [t0](int k, int n, const std::string& what) { std::fprintf(stderr, "case %d / %d: %s  (%.0f s)\n", k + 1, n, what.c_str(), seconds_since(t0)); };
    const json s = dg::selfcheck(model, dg::selfcheck_conditions(), so);
    if (!root) return 0;
    h5::write_text_atomic(o.out + "/selfcheck.json", s.dump(2) + "\n");
    h5::write_text_atomic(o.out + "/selfcheck.md", dg::selfcheck_markdown(s));
    if (!o.quiet)
      std::printf("self-check, %d cases: top-1 %s, null false alarms %s, median held-out shrink %s, unexplained detected %s; "
                  "clearly detectable (%d): top-1 %s, median shrink %s (%.0f s)\n", o.cases,
                  s["top1_accuracy"].dump().c_str(), s["null_false_alarm_rate"].dump().c_str(), s["median_heldout_shrink"].dump().c_str(),
                  s["unexplained_detection_rate"].dump().c_str(), s["n_detectable"].get<int>(), s["top1_accuracy_detectable"].dump().c_str(),
                  s["median_heldout_shrink_detectable"].dump().c_str(), seconds_since(t0));
    return 0;
  }
  if (o.data.empty()) throw InputError("diagnose: --data DATA.h5|manifest.toml is required (or --selfcheck)");
  const dg::Dataset data = dg::read_data(o.data);
  if (root) prepare_out(o.out);
  const dg::Diagnosis r = dg::diagnose(model, data, dopt);
  if (!root) return 0;
  const std::string model_origin = o.model.empty() ? "<built-in>" : o.model;
  json j = dg::to_json(r);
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

// molesim export-bed: the scenario's initial bed (built, cached or read from bed.file) as a LAMMPS data
// file or CSV (io/bed_io.hpp, docs/interchange.md), written atomically.
struct ExportOpts {
  std::string scenario;
  bool bench = false;
  long particles = 15000;
  std::vector<std::string> sets;
  std::string format = "lammps";
  std::string out;
  std::string scenario_out;
  bool with_penetrator = false;
  bool quiet = false;
  bool particles_given = false;
};

int cmd_export_bed(const ExportOpts& e) {
  if (!spread_is_root()) return 0;  // one file, written by one process
  if (e.bench == !e.scenario.empty())
    throw InputError("export-bed: give either a SCENARIO file or --bench (the bed of molesim bench)");
  if (!e.bench && e.particles_given)
    throw InputError("export-bed: --particles goes with --bench; for a scenario use --set bed.particles=N");
  const bedio::Format fmt = bedio::parse_format(e.format);
  const Scenario sc = e.bench ? bench_scenario(e.particles, "verlet", 0, e.sets) : Scenario::load_file(e.scenario, e.sets);
  BedInfo bi;
  molesim::granular::BedState bed = make_bed(sc, &bi, !e.quiet);
  std::vector<bedio::ExtraSphere> extra;
  if (e.with_penetrator) {
    if (sc.s("penetrator.shape") != "disc")
      throw InputError("--with-penetrator: penetrator.shape = \"" + sc.s("penetrator.shape") +
                       "\"; only a disc projectile is a sphere atom (allowed: disc)");
    if (fmt != bedio::Format::Lammps) throw InputError("--with-penetrator needs --format lammps");
    const molesim::granular::Body body = penetrator_body(sc);
    const molesim::granular::BedModel model = bed_model(sc);
    const std::size_t b = place_body(bed, model, body, sc.f("penetrator.x"), sc.f("penetrator.gap"), sc.f("penetrator.speed"), nullptr, sc.s("penetrator.gap_from") == "surface");
    const double* bq = bed.body(b);
    extra.push_back({bq[molesim::granular::BX], bq[molesim::granular::BY], body.circle_radius, body.mass,
                     bq[molesim::granular::BVX], bq[molesim::granular::BVY]});
    bed.clear_bodies();
  }
  bedio::write_bed_file(e.out, fmt, bed, sc.f("bed.width"), extra);
  if (!e.scenario_out.empty()) h5::write_text_atomic(e.scenario_out, sc.to_toml());
  if (!e.quiet)
    std::printf("%s: %zu discs%s, width %.6g m (%s)\n", e.out.c_str(), bed.n, extra.empty() ? "" : " + the projectile",
                sc.f("bed.width"), e.format.c_str());
  return 0;
}

// Launched by mpirun (OpenMPI), or srun/another PMI launcher: only then is MPI initialised, so a
// plain `molesim` starts fast and needs no launcher.  Finalised when main returns, on every path.
// MOLESIM_MPI=0 opts out (e.g. molesim started as a subprocess of a program that itself runs under
// mpirun and so inherits the launcher's variables).
bool launched_under_mpi() {
  if (const char* v = std::getenv("MOLESIM_MPI"); v && std::string(v) == "0") return false;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

struct MpiSession {
  bool on = false;
  MpiSession(int& argc, char**& argv) {
    if (!launched_under_mpi()) return;
    int provided = 0;
    // FUNNELED: OpenMP threads run physics, only the main thread calls MPI (parallel/spread.cpp)
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    on = true;
  }
  ~MpiSession() {
    if (!on) return;
    spread_barrier();  // the other ranks sleep while rank 0 writes and plots (MPI_Finalize polls)
    MPI_Finalize();
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
};
}  // namespace

int main(int argc, char** argv) {
  // How long an idle OpenMP thread spins before it sleeps decides both-core throughput.  Measured on
  // this 2-core machine (bench, 15,000 discs, 2 threads, docs/performance.md): quiet, PASSIVE (no spin)
  // 19.6 M particle-steps/s, GOMP_SPINCOUNT 3e3 39.9 M, 1e4 42.0 M, 3e5 (libgomp's default) 41.4 M;
  // with six CPU hogs beside it, PASSIVE 5.2 M, 1e4 5.2 M, 3e4 2.1 M, ACTIVE 1.5 M.  A spin of 1e4
  // (a few microseconds, longer than the gaps between the regions of one step, far shorter than a
  // time slice) keeps the quiet-machine speed without the collapse of long spins on a shared machine.
  // libgomp reads the settings when it loads, so set them and re-execute once unless the user chose.
  if (!std::getenv("OMP_WAIT_POLICY") && !std::getenv("GOMP_SPINCOUNT")) {
    ::setenv("GOMP_SPINCOUNT", "10000", 1);
    // by its real path, so that ps/top (and mpirun's reports) show "molesim", not "exe"
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    ::execv(ec ? "/proc/self/exe" : self.c_str(), argv);  // on failure, just continue with the default policy
  }
  // After the re-exec (the launcher's environment survives execv), before anything else.
  MpiSession mpi(argc, argv);
  const bool root = spread_is_root();
  H5::Exception::dontPrint();  // HDF5 errors are reported once, as one line, by the handlers below
  CLI::App app{"molesim: a planetary mole penetrator in a 2D DEM granular bed"};
  app.require_subcommand(1);
  Common impact_o, tips_o, hammer_o;
  add_common(app.add_subcommand("impact", "one impact of the scenario's penetrator"), impact_o);
  add_common(app.add_subcommand("tips", "the tip study: cones and the ogive from one shared bed"), tips_o);
  add_common(app.add_subcommand("hammer", "the three-mass mole hammering itself into the bed, N strokes"), hammer_o);
  BenchOpts bench_o;
  auto* bench = app.add_subcommand("bench", "throughput of the DEM core on the paper's bed with a disc impact");
  bench->add_option("--particles", bench_o.run.particles, "discs")->check(CLI::Range(100L, 2000000L));
  bench->add_option("--steps", bench_o.run.steps, "steps to time")->check(CLI::Range(1L, 100000000L));
  bench->add_option("--threads", bench_o.run.threads, "OpenMP threads (0 = all)")->check(CLI::Range(0, 256));
  bench->add_option("--integrator", bench_o.run.integrator, "verlet or rk4")->check(CLI::IsMember({"verlet", "rk4"}));
  bench->add_option("--tile", bench_o.run.tile, "copies of the relaxed bed side by side (periodic in x): big beds without a long deposition")
      ->check(CLI::Range(1, 1000));
  bench->add_option("--out", bench_o.out, "output directory")->required();
  bench->add_option("--set", bench_o.run.sets, "override a scenario key of the bench (applied after its own settings; repeatable)");
  bench->add_flag("--quiet,-q", bench_o.quiet);
  DataOpts data_o;
  auto* exportd = app.add_subcommand("export-data", "simulation results in the measured-data layout (synthetic 'real' data)");
  exportd->add_option("--model", data_o.model, "model scenario (default: the built-in self-check model)");
  exportd->add_option("--condition", data_o.conditions, "one condition: \"key=value key=value\" (repeatable; default: three impact speeds)");
  exportd->add_option("--set", data_o.sets, "override applied to every run (e.g. a hidden effect)");
  exportd->add_option("--command", data_o.command, "impact or hammer runs")->check(CLI::IsMember({"impact", "hammer"}));
  exportd->add_option("--noise", data_o.noise, "Gaussian noise on depth (m)")->check(CLI::Range(0.0, 1.0));
  exportd->add_option("--sample-every", data_o.sample_every, "sampling interval (s)")->check(CLI::Range(1e-6, 1.0));
  exportd->add_option("--seed", data_o.seed, "noise seed");
  exportd->add_flag("--no-sigma", data_o.no_sigma, "do not store noise_sigma (the diagnosis then estimates it)");
  exportd->add_option("--workers", data_o.workers, "concurrent runs (0 = all cores)")->check(CLI::Range(0, 256));
  exportd->add_option("--out", data_o.out, "output .h5 file")->required();
  DiagOpts diag_o;
  auto* diag = app.add_subcommand("diagnose", "the sim-to-real gap: where, which unmodelled effect, how far it shrinks on held-out data");
  diag->add_option("--model", diag_o.model, "model scenario (default: the built-in self-check model)");
  diag->add_option("--data", diag_o.data, "measured data: .h5 (layout in docs/diagnosis.md) or a CSV manifest .toml");
  diag->add_option("--set", diag_o.sets, "override a model scenario key");
  diag->add_option("--effects", diag_o.effects, "candidate effects, comma separated (default: the whole library)");
  diag->add_option("--calibrate", diag_o.calibrate, "calibration parameters, comma separated");
  diag->add_option("--iterations", diag_o.iterations, "calibration iterations (Levenberg-Marquardt)")->check(CLI::Range(1, 100));
  diag->add_option("--ensemble", diag_o.ensemble, "beds every model prediction is averaged over (the same beds at every parameter point; docs/diagnosis.md)")->check(CLI::Range(1, 64));
  diag->add_option("--workers", diag_o.workers, "concurrent model runs (0 = all cores)")->check(CLI::Range(0, 256));
  diag->add_option("--out", diag_o.out, "output directory")->required();
  diag->add_flag("--selfcheck", diag_o.selfcheck, "prove the diagnosis on synthetic data with withheld effects");
  diag->add_option("--truths", diag_o.truths, "self-check: effects the hidden truths are drawn from, comma separated (default: the library)");
  diag->add_option("--cases", diag_o.cases, "self-check cases")->check(CLI::Range(1, 10000));
  diag->add_option("--seed", diag_o.seed, "self-check seed");
  diag->add_option("--twin", diag_o.twin, "self-check: reality differs from the model by another bed seed, another dt, or alternately")
      ->check(CLI::IsMember({"seed", "dt", "alternate"}));
  diag->add_option("--noise", diag_o.noise, "self-check noise on depth (m)")->check(CLI::Range(0.0, 1.0));
  diag->add_flag("--quiet,-q", diag_o.quiet, "no progress on stderr");
  diag->add_flag("--no-plot", diag_o.no_plot, "do not write PNG plots");
  ExportOpts export_o;
  auto* exp = app.add_subcommand("export-bed", "write the scenario's initial bed as a LAMMPS data file or CSV");
  exp->add_option("scenario", export_o.scenario, "scenario file (TOML); or --bench");
  exp->add_flag("--bench", export_o.bench, "the bed of molesim bench (with --particles)");
  exp->add_option("--particles", export_o.particles, "discs of the bench bed")->check(CLI::Range(100L, 2000000L));
  exp->add_option("--set", export_o.sets, "override a scenario key: --set key=value (repeatable)");
  exp->add_option("--format", export_o.format, "lammps (data file, atom_style sphere, 2D) or csv")->check(CLI::IsMember({"lammps", "csv"}));
  exp->add_option("--out", export_o.out, "output file")->required();
  exp->add_option("--scenario-out", export_o.scenario_out, "also write the resolved scenario (TOML) here");
  exp->add_flag("--with-penetrator", export_o.with_penetrator, "append the scenario's disc projectile, placed as for an impact, as one more atom type (LAMMPS only)");
  exp->add_flag("--quiet,-q", export_o.quiet);
  auto* resume = app.add_subcommand("resume", "continue a killed impact/tips/hammer run from DIR's last checkpoint");
  std::string resume_dir;
  Common resume_o;
  resume->add_option("dir", resume_dir, "the --out directory of the run")->required();
  resume->add_flag("--quiet,-q", resume_o.quiet, "no progress on stderr");
  resume->add_flag("--no-plot", resume_o.no_plot, "do not write PNG plots");
  auto* keys = app.add_subcommand("keys", "print every scenario key (markdown table)");
  auto* effects = app.add_subcommand("effects", "list the candidate physics effects and their parameters");
  bool effects_json_flag = false;
  effects->add_flag("--json", effects_json_flag, "[{name, description, parameters: [{name, unit, min, max, default}]}]");
  auto* check = app.add_subcommand("check", "validate a scenario file and print the resolved scenario");
  std::string check_file;
  std::vector<std::string> check_sets;
  check->add_option("scenario", check_file)->required();
  check->add_option("--set", check_sets);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (!root) return e.get_exit_code() == 0 ? 0 : 2;  // the same on every rank: rank 0 says it
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!root) {  // other ranks stay quiet and write nothing
    for (Common* c : {&impact_o, &tips_o, &hammer_o}) c->quiet = c->no_plot = true;
    bench_o.quiet = export_o.quiet = true;
  }
  try {
    if (app.got_subcommand("impact")) return cmd_impact(impact_o, prepare(impact_o, "impact"));
    if (app.got_subcommand("tips")) return cmd_tips(tips_o, prepare(tips_o, "tips"));
    if (app.got_subcommand("hammer")) return cmd_hammer(hammer_o, prepare(hammer_o, "hammer"));
    if (resume->parsed()) {
      std::string command;
      Prepared p = prepare_resume(resume_dir, command);
      resume_o.out = resume_dir;
      resume_o.scenario = p.sc.origin;
      if (!resume_o.quiet) std::cerr << "molesim: resuming the " << command << " run in " << resume_dir << "\n";
      if (command == "impact") return cmd_impact(resume_o, std::move(p));
      if (command == "tips") return cmd_tips(resume_o, std::move(p));
      if (command == "hammer") return cmd_hammer(resume_o, std::move(p));
      throw InputError("resume '" + resume_dir + "': checkpoint of command '" + command + "'; allowed: impact, tips, hammer");
    }
    if (bench->parsed()) return cmd_bench(bench_o);
    if (exportd->parsed()) return cmd_export_data(data_o);
    if (diag->parsed()) return cmd_diagnose(diag_o);
    if (exp->parsed()) {
      export_o.particles_given = exp->count("--particles") > 0;
      return cmd_export_bed(export_o);
    }
    if (keys->parsed()) { if (root) std::cout << schema_markdown(); return 0; }
    if (effects->parsed()) return root ? cmd_effects(effects_json_flag) : 0;
    if (check->parsed()) {
      const Scenario csc = Scenario::load_file(check_file, check_sets);
      preflight(csc);
      const std::string t = csc.to_toml();
      if (root) std::cout << t;
      return 0;
    }
  } catch (const InputError& e) {
    // spread() re-throws a rank's error on every rank: rank 0 reports it once
    if (root) std::cerr << "molesim: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    if (root) std::cerr << "molesim: error: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const molesim::granular::BlowUp& e) {  // outside a runner (bed relaxation, bench): nothing to keep
    if (root) std::cerr << "molesim: " << e.what() << " (before any result: nothing written)\n";
    return kExitBlowUp;
  } catch (const H5::Exception& e) {
    if (root) std::cerr << "molesim: HDF5 error: " << e.getDetailMsg() << "\n";
    return 1;
  } catch (const std::exception& e) {
    if (root) std::cerr << "molesim: failed: " << one_line(e.what()) << "\n";
    return 1;
  }
  return 0;
}
