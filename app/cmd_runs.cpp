// `molesim impact`, `tips`, `hammer`: run, summarise (analysis/summary.hpp), write, print, plot.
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

#include "analysis/summary.hpp"
#include "io/checkpoint.hpp"
#include "io/codec.hpp"
#include "io/h5.hpp"
#include "io/results_h5.hpp"
#include "parallel/spread.hpp"
#include "runs/hammer.hpp"
#include "runs/impact.hpp"
#include "runs/threads.hpp"
#include "runs/tips.hpp"
#include "scenarios/setup.hpp"

namespace molesim::app {

using namespace molesim::io;
using namespace molesim::runs;
using namespace molesim::parallel;
namespace mole = molesim::mole;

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
  s.update(molesim::analysis::impact_json(r));
  s["wall_s"] = wall;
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
  const json ts = molesim::analysis::tips_json({&tr.tips, &tr.list, &tr.masses, &tr.wall_contrast});
  s.update(ts);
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
    for (const auto& j : ts["tips"]) {
      std::string a = j["angle_deg"].is_null() ? "-" : std::to_string(static_cast<int>(j["angle_deg"].get<double>()));
      std::printf("%-8s %9s %11.2f mm %10.2f mm\n", j["name"].get<std::string>().c_str(), a.c_str(),
                  1e3 * j["final_depth_m"].get<double>(), 1e3 * j["tip_length_m"].get<double>());
    }
    std::printf("depth increases as the angle decreases: %s   (%.1f s wall)\n",
                ts["depth_increases_as_angle_decreases"].get<bool>() ? "yes" : "NO", wall);
  }
  if (sc.b("run.plot") && !o.no_plot) plot(o.out, "tips", o.quiet);
  return 0;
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
  const int workers = concurrent_workers(sc, tips.size());  // run.concurrent_runs (runs/threads.hpp)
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
    s.update(molesim::analysis::hammer_json(runs[0]));
    s["strokes"] = molesim::analysis::strokes_json(runs[0]);
  } else {
    s.update(molesim::analysis::hammer_tips_json(runs));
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

}  // namespace molesim::app
