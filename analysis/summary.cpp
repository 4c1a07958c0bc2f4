#include "analysis/summary.hpp"

#include <algorithm>
#include <cmath>

#include "analysis/penetration.hpp"
#include "analysis/tip_ranking.hpp"

namespace molesim::analysis {

using nlohmann::json;

namespace {
// Root-mean-square vertical velocity of the probes after the first passage of the wave (t > t0).
double late_rms(const io::ImpactResult& r, double t0) {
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

template <class R>
std::pair<const R*, const R*> ogive_and_cone25(const std::vector<R>& runs) {
  const R* og = nullptr;
  const R* c25 = nullptr;
  for (const auto& r : runs) {
    if (r.name == "ogive") og = &r;
    if (r.name == "cone25") c25 = &r;
  }
  return {og, c25};
}
}  // namespace

json bed_json(const io::BedInfo& b) {
  return {{"bed_file", b.bed_file}, {"bed_cache", b.cache_file}, {"bed_from_cache", b.from_cache},
          {"bed_relax_time_s", b.relax.time}, {"bed_relax_converged", b.relax.converged}, {"bed_build_wall_s", b.build_wall_s}};
}

// The depth zero and the first touch (docs/physics.md, "Depth zero"), and the forces, impulse and
// energies in the slice and in 3D (slice / f, the one mapping of docs/physics.md "One slice").
json impact_mapping_json(const io::ImpactResult& r) {
  const double f = r.slice_fraction > 0.0 ? r.slice_fraction : 1.0;
  json j = {{"surface_y_m", r.surface_y}, {"first_touch_depth_m", r.surface_y - r.touch_y}, {"release_gap_m", r.release_gap},
            {"slice_thickness_m", r.slice_thickness}, {"slice_fraction", r.slice_fraction}, {"slice_mass_kg", r.mass},
            {"mass_3d_kg", r.mass / f},
            {"slice", {{"peak_force_N", r.peak_force}, {"impulse_Ns", r.impulse},
                       {"initial_kinetic_energy_J", r.initial_kinetic_energy}, {"final_kinetic_energy_J", r.final_kinetic_energy}}},
            {"3d", {{"peak_force_N", r.peak_force / f}, {"impulse_Ns", r.impulse / f},
                    {"initial_kinetic_energy_J", r.initial_kinetic_energy / f}, {"final_kinetic_energy_J", r.final_kinetic_energy / f}}}};
  if (r.slice_thickness <= 0.0)  // a 3D bed: no slice, the values are the 3D ones
    for (const char* k : {"slice_thickness_m", "slice_fraction", "slice_mass_kg", "slice"}) j[k] = nullptr;
  return j;
}

json impact_json(const io::ImpactResult& r) {
  json j = {{"name", r.name}, {"final_depth_m", r.final_depth}, {"max_depth_m", r.max_depth}, {"stop_time_s", r.stop_time},
            {"stopped", r.stopped}, {"passed_through_bed", r.passed_through}, {"settled_under_effects", r.settled},
            {"settle_time_s", r.settle_time}, {"particles", r.particles}, {"steps", r.steps}, {"impact_wall_s", r.wall_s},
            {"tip_length_m", r.tip_length}};
  j.update(impact_mapping_json(r));
  const auto fit = penetration_fit(r);
  j["penetration_phase"] = fit ? json{{"from_s", fit->from_s}, {"to_s", fit->to_s}, {"deceleration_mps2", fit->deceleration},
                                      {"r_squared", fit->r_squared}}
                               : json(nullptr);
  return j;
}

json tips_json(const TipRuns& in) {
  json out;
  json tips = json::array();
  std::vector<ConeValue> cones;
  for (std::size_t i = 0; i < in.tips->size(); ++i) {
    const io::ImpactResult& r = (*in.tips)[i];
    const auto& [kind, angle] = (*in.list)[i];
    json j = {{"name", r.name}, {"final_depth_m", r.final_depth}, {"max_depth_m", r.max_depth}, {"tip_length_m", r.tip_length},
              {"mass_kg", (*in.masses)[i]}, {"stop_time_s", r.stop_time}, {"stopped", r.stopped}, {"steps", r.steps},
              {"wall_s", r.wall_s}};
    j["angle_deg"] = kind == "cone" ? json(angle) : json(nullptr);
    j.update(impact_mapping_json(r));
    if (!r.incomplete.empty()) j["incomplete"] = r.incomplete;
    tips.push_back(j);
    if (kind == "cone") cones.push_back({angle, r.final_depth});
  }
  out["tips"] = tips;
  // the paper's finding: the final depth increases as alpha decreases
  out["depth_increases_as_angle_decreases"] = rank_cones(cones).sharper_goes_further();
  const auto [og, c25] = ogive_and_cone25(*in.tips);
  if (og && c25) {
    json o = {{"ogive_final_depth_m", og->final_depth}, {"cone25_final_depth_m", c25->final_depth},
              {"depth_ratio_ogive_to_cone25", og->final_depth / c25->final_depth},
              {"ogive_tip_length_m", og->tip_length}, {"cone25_tip_length_m", c25->tip_length},
              {"length_shorter_fraction", 1.0 - og->tip_length / c25->tip_length}};
    for (const auto& r : *in.tips)
      if (r.name == "cone45") o["cone45_final_depth_m"] = r.final_depth;
    out["ogive_vs_cone25"] = o;
  }
  if (in.wall_contrast && !in.wall_contrast->empty()) {
    json wc;
    for (const auto& r : *in.wall_contrast) {
      // after the penetrator has stopped the probes should be quiet; a reflecting bottom keeps them ringing
      wc[r.bottom] = {{"final_depth_m", r.final_depth}, {"probe_rms_velocity_after_20ms_mps", late_rms(r, 0.02)}};
      if (!r.incomplete.empty()) wc[r.bottom]["incomplete"] = r.incomplete;
    }
    out["wall_contrast"] = wc;
  }
  return out;
}

json strokes_json(const io::HammerResult& r) {
  json a = json::array();
  const double f = r.slice_fraction > 0.0 ? r.slice_fraction : 1.0;
  const bool pinned = io::pinned(r);
  const bool windowed = io::windowed(r);
  for (const auto& s : r.strokes) {
    a.push_back({{"index", s.index}, {"depth_m", s.depth}, {"progress_m", s.progress}, {"recoil_m", s.recoil},
                 {"casing_peak_velocity_mps", s.v_peak}, {"energy_closure", s.closure}, {"duration_s", s.duration},
                 {"at_rest", s.at_rest}, {"released_J", s.released}, {"work_bed_J", s.work_bed},
                 {"work_bed_bedside_J", s.work_bed_bedside}, {"max_overlap_fraction", s.max_overlap_fraction},
                 {"peak_tip_force_N", s.peak_tip_force}, {"peak_recoil_force_N", s.peak_recoil_force},
                 {"rest_phase_start_s", s.rest_phase_start}, {"work_rest_damping_J", s.work_rest_damping},
                 {"end_mole_speed_mps", s.end_mole_speed}, {"end_grain_ke_ratio", s.end_grain_ke_ratio},
                 {"wait_drift_m", s.wait_drift},
                 {"3d", {{"peak_tip_force_N", s.peak_tip_force / f}, {"peak_recoil_force_N", s.peak_recoil_force / f},
                         {"released_J", s.released / f}, {"work_bed_J", s.work_bed / f},
                         {"hammer_blow_impulse_Ns", s.hammer_blow_impulse / f},
                         {"second_blow_impulse_Ns", s.second_blow_impulse / f}}}});
    if (pinned) {  // the scoop (coupling/lateral_load.hpp): where the casing is and how hard it is pressed
      a.back()["lateral_offset_m"] = s.lateral_offset;
      a.back()["work_scoop_J"] = s.work_scoop;
      a.back()["3d"]["scoop_load_N"] = s.scoop_load / f;
      a.back()["repressed"] = s.repressed;
      a.back()["repress_drift_m"] = s.repress_drift;
      a.back()["repress_shift_m"] = s.repress_shift;
      a.back()["3d"]["scoop_load_start_N"] = s.scoop_load_start / f;
    }
    if (windowed) {  // the bed followed the mole (hammer.window): added before this stroke, and its disc count
      a.back()["window_shift_m"] = s.window_shift;
      a.back()["window_added_discs"] = s.window_added;
      a.back()["window_settle_m"] = s.window_settle;
      a.back()["particles"] = s.particles;
    }
  }
  return a;
}

json hammer_json(const io::HammerResult& r) {
  double worst_closure = 0.0, worst_overlap = 0.0, min_prog = 1e300;
  double peak_tip = 0.0, peak_recoil = 0.0, released = 0.0, work_bed = 0.0;
  for (const auto& s : r.strokes) {
    peak_tip = std::max(peak_tip, s.peak_tip_force);
    peak_recoil = std::max(peak_recoil, s.peak_recoil_force);
    released += s.released;
    work_bed += s.work_bed;
    worst_closure = std::max(worst_closure, s.closure);
    worst_overlap = std::max(worst_overlap, s.max_overlap_fraction);
    min_prog = std::min(min_prog, s.progress);
  }
  json j = {{"name", r.name}, {"initial_depth_m", r.initial_depth}, {"final_depth_m", r.final_depth},
            {"mean_progress_per_stroke_m", r.mean_progress}, {"max_energy_closure", worst_closure},
            {"max_overlap_fraction", worst_overlap}, {"min_progress_m", min_prog},
            {"slice_thickness_m", r.slice_thickness}, {"slice_fraction", r.slice_fraction},
            {"settled_under_effects", r.settled}, {"settle_time_s", r.settle_time},
            {"particles", r.particles}, {"steps", r.steps}, {"run_wall_s", r.wall_s}};
  // slice values and 3D values (slice / f): the largest over the strokes, and per stroke on average
  const double f = r.slice_fraction > 0.0 ? r.slice_fraction : 1.0;
  const double n = r.strokes.empty() ? 1.0 : static_cast<double>(r.strokes.size());
  j["slice"] = {{"peak_tip_force_N", peak_tip}, {"peak_recoil_force_N", peak_recoil},
                {"energy_per_stroke_J", released / n}, {"work_into_soil_per_stroke_J", work_bed / n}};
  j["3d"] = {{"peak_tip_force_N", peak_tip / f}, {"peak_recoil_force_N", peak_recoil / f},
             {"energy_per_stroke_J", released / n / f}, {"work_into_soil_per_stroke_J", work_bed / n / f}};
  if (r.slice_thickness <= 0.0)  // a 3D bed: no slice, the values are the 3D ones
    for (const char* k : {"slice_thickness_m", "slice_fraction", "slice"}) j[k] = nullptr;
  j["angle_deg"] = std::isnan(r.angle_deg) ? json(nullptr) : json(r.angle_deg);
  if (io::windowed(r)) {  // the moving window over the whole run
    long ext = 0, added = 0;
    double lift = 0.0, settle_max = 0.0;
    for (const auto& s : r.strokes) {
      ext += s.window_shift != 0.0;
      added += s.window_added;
      lift += s.window_shift;
      settle_max = std::max(settle_max, s.window_settle);
    }
    j["window"] = {{"strokes_after_an_extension", ext}, {"bed_added_m", lift}, {"discs_added", added},
                   {"particles_final", r.strokes.back().particles}, {"max_settle_under_tip_m", settle_max}};
  }
  // where the wall time went, per phase of a stroke (io/results.hpp PhaseTiming; this process only)
  const auto phase = [&r](const io::PhaseTiming& p) {
    return json{{"steps", p.steps}, {"neighbour_rebuilds", p.rebuilds}, {"wall_s", p.total}, {"bed_neighbour_s", p.neighbour}, {"bed_pairs_s", p.pairs},
                {"bed_walls_bodies_s", p.walls_bodies}, {"bed_integration_s", p.integration},
                {"mole_and_coupling_s", p.mole}, {"runner_s", p.runner},
                {"particle_steps_per_s", p.total > 0.0 ? static_cast<double>(r.particles) * static_cast<double>(p.steps) / p.total : 0.0}};
  };
  // only where it was measured: a run computed on another MPI rank comes without its timing
  if (r.timing.blow.steps + r.timing.rest.steps + r.timing.wait.steps > 0)
    j["time_split"] = {{"blow", phase(r.timing.blow)}, {"rest", phase(r.timing.rest)}, {"wait", phase(r.timing.wait)}};
  return j;
}

json hammer_tips_json(const std::vector<io::HammerResult>& runs) {
  json s;
  json arr = json::array();
  std::vector<ConeValue> cones;
  for (const auto& r : runs) {
    json j = hammer_json(r);
    j["strokes"] = strokes_json(r);
    arr.push_back(j);
    if (!std::isnan(r.angle_deg)) cones.push_back({r.angle_deg, r.mean_progress});
  }
  s["tips"] = arr;
  // the multi-cycle ranking against the single-impact finding (depth grows as the cone angle shrinks)
  const ConeRanking rank = rank_cones(cones);
  json disagree = json::array();
  for (const auto& d : rank.disagreements)
    disagree.push_back({{"sharper_deg", d.sharper_deg}, {"blunter_deg", d.blunter_deg},
                        {"progress_sharper_m", d.sharper_value}, {"progress_blunter_m", d.blunter_value}});
  s["ranking_agrees_with_single_impact"] = rank.sharper_goes_further();
  s["ranking_disagreements"] = disagree;
  // single impact: the ogive goes about as deep as the 25 deg cone (paper Fig. 13); over many strokes?
  const auto [og, c25] = ogive_and_cone25(runs);
  if (og && c25) {
    json oc = {{"ogive_progress_m", og->mean_progress}, {"cone25_progress_m", c25->mean_progress},
               {"ratio", og->mean_progress / c25->mean_progress}};
    if (const auto c = closest_cone_deg(rank, og->mean_progress)) oc["closest_cone_deg"] = *c;
    s["ogive_vs_cone25"] = oc;
  }
  return s;
}

}  // namespace molesim::analysis
