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

namespace {
// Root-mean-square vertical velocity of the probes after the first passage of the wave (t > t0).
double late_rms(const ImpactResult& r, double t0) {
  const std::size_t np = r.probe_depth.size();
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    if (r.t[k] < t0) continue;
    for (std::size_t p = 0; p < np; ++p) {
      const double v = r.probe_vy[k * np + p];
      s += v * v;
      ++n;
    }
  }
  return n ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}
}  // namespace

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
  // run.concurrent_runs: the runs of this rank side by side, one thread each (setup.hpp)
  const int workers = concurrent_workers(sc, runs.size());
  ConcurrentProgress together(progress, runs.size());
  std::vector<ImpactResult> results = spread_map<ImpactResult>(
      runs.size(),
      [&](std::size_t i) {
        return run_impact(runs[i], bed, penetrator_body(runs[i]), i >= n_tips, workers > 1 ? together.of(i) : progress,
                          slot_of(ck, i, true));
      },
      [](const ImpactResult& r) { return codec::encode(r); }, codec::decode_impact, workers);

  nlohmann::json tips = nlohmann::json::array();
  for (std::size_t i = 0; i < n_tips; ++i) {
    const auto& [kind, angle] = list[i];
    const Scenario& one = runs[i];
    ImpactResult& r = results[i];
    nlohmann::json j = {{"name", r.name}, {"final_depth_m", r.final_depth}, {"max_depth_m", r.max_depth},
                        {"tip_length_m", r.tip_length}, {"mass_kg", penetrator_body(one).mass}, {"stop_time_s", r.stop_time}, {"stopped", r.stopped},
                        {"steps", r.steps}, {"wall_s", r.wall_s}};
    j["angle_deg"] = kind == "cone" ? nlohmann::json(angle) : nlohmann::json(nullptr);
    if (!r.incomplete.empty()) j["incomplete"] = r.incomplete;
    tips.push_back(j);
    const bool stop = !r.incomplete.empty();
    out.tips.push_back(std::move(r));
    if (stop) break;  // a blow-up stops the whole study at once; the tips before it are kept
  }
  out.summary["tips"] = tips;
  // Paper's finding: final depth increases as alpha decreases (cones of tips.angles_deg, in order).
  std::vector<std::pair<double, double>> cones;
  for (const auto& j : tips)
    if (!j["angle_deg"].is_null()) cones.emplace_back(j["angle_deg"].get<double>(), j["final_depth_m"].get<double>());
  std::sort(cones.begin(), cones.end(), [](auto a, auto b) { return a.first > b.first; });
  bool mono = true;
  for (std::size_t k = 1; k < cones.size(); ++k) mono = mono && cones[k].second > cones[k - 1].second;
  out.summary["depth_increases_as_angle_decreases"] = mono;
  const ImpactResult* og = nullptr;
  const ImpactResult* c25 = nullptr;
  const ImpactResult* c45 = nullptr;
  for (const auto& r : out.tips) {
    if (r.name == "ogive") og = &r;
    if (r.name == "cone25") c25 = &r;
    if (r.name == "cone45") c45 = &r;
  }
  if (og && c25) {
    nlohmann::json o = {{"ogive_final_depth_m", og->final_depth}, {"cone25_final_depth_m", c25->final_depth},
                        {"depth_ratio_ogive_to_cone25", og->final_depth / c25->final_depth},
                        {"ogive_tip_length_m", og->tip_length}, {"cone25_tip_length_m", c25->tip_length},
                        {"length_shorter_fraction", 1.0 - og->tip_length / c25->tip_length}};
    if (c45) o["cone45_final_depth_m"] = c45->final_depth;
    out.summary["ogive_vs_cone25"] = o;
  }
  out.incomplete = out.tips.empty() ? "" : out.tips.back().incomplete;
  if (sc.b("tips.wall_contrast") && out.incomplete.empty()) {
    nlohmann::json wc;
    std::size_t i = n_tips;
    for (const char* bottom : {"standard", "absorbing"}) {
      ImpactResult& r = results[i++];
      // after the penetrator has stopped the probes should be quiet; a reflecting bottom keeps them ringing
      wc[bottom] = {{"final_depth_m", r.final_depth}, {"probe_rms_velocity_after_20ms_mps", late_rms(r, 0.02)}};
      const bool stop = !r.incomplete.empty();
      if (stop) { wc[bottom]["incomplete"] = r.incomplete; out.incomplete = r.incomplete; }
      out.wall_contrast.push_back(std::move(r));
      if (stop) break;
    }
    out.summary["wall_contrast"] = wc;
  }
  return out;
}

}  // namespace molesim::runs
