#include "runs/tips.hpp"

#include <algorithm>
#include <cmath>

#include "io/codec.hpp"
#include "io/checkpoint.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"
#include "parallel/spread.hpp"

namespace molesim::runs {
using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::parallel;

std::vector<std::pair<std::string, double>> tip_list(const Scenario& sc) {
  std::vector<std::pair<std::string, double>> out;
  for (double a : sc.fl("tips.angles_deg")) {
    const bool dup = std::any_of(out.begin(), out.end(), [&](const auto& p) { return p.second == a; });
    if (dup) throw InputError("tips.angles_deg: angle " + std::to_string(a) + " is listed twice; allowed: distinct angles");
    out.emplace_back("cone", a);
  }
  if (sc.b("tips.ogive")) {
    const bool has25 = std::any_of(out.begin(), out.end(), [](const auto& p) { return p.second == 25.0; });
    if (!has25) out.emplace_back("cone", 25.0);
    out.emplace_back("ogive", std::nan(""));
  }
  return out;
}

TipsResult run_tips(const Scenario& sc, const granular::BedState& bed, const Progress& progress, Checkpoints* ck) {
  TipsResult out;
  // Every run of the study (the tips, then the wall contrast's two bottoms) is independent: one
  // spread() task each, over the MPI ranks if any (parallel/spread.hpp), rebuilt here in order.
  // All runs are computed; a blow-up's serial semantics (stop there, keep the runs before it) are
  // applied to the results below, so the output is that of the serial loop.
  const auto list = tip_list(sc);
  std::vector<Scenario> runs;
  for (const auto& [kind, angle] : list) {
    Scenario one = study_run(sc);
    one.set("penetrator.shape=" + kind);
    if (kind == "cone") one.set_value("penetrator.angle_deg", angle, "tips");
    runs.push_back(std::move(one));
  }
  const std::size_t n_tips = runs.size();
  if (sc.b("tips.wall_contrast"))
    for (const char* bottom : {"standard", "absorbing"}) {
      Scenario one = study_run(sc);
      one.set(std::string("bed.bottom=") + bottom);
      runs.push_back(std::move(one));
    }
  // run.concurrent_runs: the runs of this rank side by side, one thread each (runs/threads.hpp)
  const int workers = concurrent_workers(sc, runs.size());
  ConcurrentProgress together(progress, runs.size());
  std::vector<ImpactResult> results = spread_map<ImpactResult>(
      runs.size(),
      [&](std::size_t i) {
        return run_impact(runs[i], bed, penetrator_body(runs[i]), i >= n_tips, workers > 1 ? together.of(i) : progress,
                          slot_of(ck, i, true));
      },
      [](const ImpactResult& r) { return codec::encode(r); }, codec::decode_impact, workers);

  out.list = list;
  for (std::size_t i = 0; i < n_tips; ++i) {
    ImpactResult& r = results[i];
    out.masses.push_back(penetrator_body(runs[i]).mass);
    const bool stop = !r.incomplete.empty();
    out.tips.push_back(std::move(r));
    if (stop) break;  // a blow-up stops the whole study at once; the tips before it are kept
  }
  out.incomplete = out.tips.empty() ? "" : out.tips.back().incomplete;
  if (sc.b("tips.wall_contrast") && out.incomplete.empty()) {
    for (std::size_t i = n_tips; i < results.size(); ++i) {
      ImpactResult& r = results[i];
      const bool stop = !r.incomplete.empty();
      if (stop) out.incomplete = r.incomplete;
      out.wall_contrast.push_back(std::move(r));
      if (stop) break;
    }
  }
  return out;
}

}  // namespace molesim::runs
