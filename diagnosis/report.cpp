#include "diagnosis/report.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

namespace molesim::diagnosis {

using nlohmann::json;

namespace {
std::string num(double v, const char* f = "%.3g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string mm(double v) { return num(1e3 * v, "%.2f"); }
// a residual of an observable in its unit (depths in mm, velocity in mm/s, acceleration in m/s^2)
std::string in_unit(int obs, double v) {
  if (obs == kAcceleration) return num(v, "%.3g") + " m/s^2";
  return mm(v) + (obs == kVelocity ? " mm/s" : " mm");
}
// named values in the order diagnosis.json lists them (by name; a repeated name: the last value)
std::map<std::string, double> by_name(const std::vector<std::pair<std::string, double>>& values) {
  std::map<std::string, double> m;
  for (const auto& [k, v] : values) m[k] = v;
  return m;
}
}  // namespace

namespace {
// Where a cell lies along the run: a time window (s), or for stroke depths the strokes (from 1; a
// stroke-depth row's "time" is its stroke index).
void window_json(json& j, const GapCell& c) {
  if (c.obs == kStroke) j["strokes"] = {std::lround(c.t0) + 1, std::lround(c.t1) + 1};
  else j["time_window_s"] = {c.t0, c.t1};
}

json band_json(const Problem& p, int band) {
  const std::array<double, 2> b = depth_band(p, band);
  return {b[0], b[1]};
}

json values_json(const std::vector<std::pair<std::string, double>>& values) {
  json d;
  for (const auto& [k, v] : values) d[k] = v;
  return d;
}

json intervals_json(const std::vector<std::pair<std::string, std::array<double, 2>>>& iv) {
  json d = json::object();
  for (const auto& [k, v] : iv) d[k] = {v[0], v[1]};
  return d;
}

json fit_end_json(const FitEnd& e) {
  json j = {{"stopped", e.stopped}};
  if (e.stopped == "noise" || e.noise_floor > 0) {
    j["predicted_gain"] = e.predicted_gain;
    j["noise_floor"] = e.noise_floor;
  }
  return j;
}

json fit_json(const std::vector<FitStep>& log) {
  json a = json::array();
  for (const FitStep& s : log) {
    if (!s.rejected.empty()) {
      a.push_back({{"iteration", s.iteration}, {"rejected", s.rejected}});
      continue;
    }
    json step = values_json(s.values);
    step["iteration"] = s.iteration;
    step["cost"] = s.cost;
    a.push_back(step);
  }
  return a;
}

json ranked_json(const RankedEffect& r) {
  if (r.refitted)
    return {{"effect", r.effect}, {"params", {{r.param, r.strength}}},
            {"interval", {{r.param, {r.interval.lo, r.interval.hi}}}},
            {"interval_2sd", {{r.param, {r.interval.lo2, r.interval.hi2}}}},
            {"calibration_interval", intervals_json(r.calibration_interval)},
            {"interval_residual_rho", r.interval.residual_rho}, {"interval_from", r.interval.from},
            {"fold_params", r.fold_strengths},
            {"heldout_gap_before", r.gaps.before}, {"heldout_gap_after", r.gaps.after},
            {"shrink", r.gaps.shrink}, {"heldout_gap_before_region", r.gaps.before_region},
            {"heldout_gap_after_region", r.gaps.after_region}, {"shrink_region", r.gaps.shrink_region},
            {"fingerprint_rms", r.fingerprint_rms}, {"calibration", values_json(r.calibration)},
            {"method", r.method}, {"verified_with_runs", r.verified_with_runs}, {"fit_iterations", fit_json(r.fit_iterations)}};
  return {{"effect", r.effect}, {"params", {{r.param, r.strength}}},
          {"heldout_gap_before", r.gaps.before}, {"heldout_gap_after", r.gaps.after}, {"shrink", r.gaps.shrink},
          {"heldout_gap_before_region", r.gaps.before_region}, {"heldout_gap_after_region", r.gaps.after_region},
          {"fingerprint_rms", r.fingerprint_rms}, {"method", r.method}};
}

json cell_json(const Problem& P, const GapCell& c) {
  json j = {{"observable", observable_name(c.obs)}, {"phase", phase_name(P, c.phase)}, {"depth_band_m", band_json(P, c.band)},
            {"samples", c.idx.size()}, {"effective_samples", c.neff}, {"rms_over_noise", std::sqrt(c.chi2n)},
            {"significance", c.z}, {"significant", c.significant}, {"rms_residual", c.rms_si},
            {"mean_residual", c.bias_si}};
  window_json(j, c);
  return j;
}
}  // namespace

json to_json(const Diagnosis& d) {
  const Problem& P = d.problem;
  json j;
  j["verdict"] = d.verdict.verdict;
  // one condition: every "heldout" number below is in sample (Problem::in_sample)
  j["heldout_check"] = !P.in_sample;
  // what the verdict was judged by (docs/diagnosis.md, step 6)
  j["verdict_rule"] = {{"gap_cell_significance_z", d.verdict.significance}, {"gap_cell_rms_over_noise", d.verdict.cell_rms_over_noise},
                       {"effect_min_heldout_shrink", d.verdict.min_shrink}, {"effect_max_heldout_gap_after", d.verdict.max_gap_after},
                       {"nested_min_heldout_shrink", d.nested.ran ? json(d.verdict.min_shrink) : json(nullptr)},
                       {"ambiguous_below_dchi2", d.verdict.ambiguity_dchi2}};
  if (d.verdict.runner_up_dchi2 >= 0 || !d.verdict.runner_up.empty())
    j["runner_up"] = {{"effect", d.verdict.runner_up}, {"heldout_dchi2_effective", d.verdict.runner_up_dchi2}};
  if (d.nested.ran) {
    json folds = json::array();
    for (const FoldChoice& f : d.nested.folds)
      folds.push_back({{"held_out", P.cond_names[static_cast<std::size_t>(f.cond)]}, {"chose", f.effect.empty() ? json(nullptr) : json(f.effect)},
                       {"strength", f.effect.empty() ? json(nullptr) : json(f.strength)}, {"inner_gap_before", f.inner_before},
                       {"inner_gap_after", f.inner_after}, {"prediction_from_verification_run", f.from_verification}});
    j["nested_heldout"] = {{"heldout_gap_before", d.nested.before}, {"heldout_gap_after", d.nested.after}, {"shrink", d.nested.shrink},
                           {"folds_agreeing_with_best", d.nested.agree}, {"folds", folds}};
  } else {
    j["nested_heldout"] = nullptr;
  }

  if (d.gaps.worst >= 0) {
    const GapCell& w = d.gaps.cells[static_cast<std::size_t>(d.gaps.worst)];
    j["gap"] = {{"observable", observable_name(w.obs)}, {"phase", phase_name(P, w.phase)},
                {"depth_band_m", band_json(P, w.band)},
                {"significance", w.z}, {"rms_residual", w.rms_si}, {"mean_residual", w.bias_si},
                {"rms_over_noise", std::sqrt(w.chi2n)}};
    window_json(j["gap"], w);
  } else {
    j["gap"] = nullptr;
  }
  json cj = json::array();
  for (const auto& c : d.gaps.cells) cj.push_back(cell_json(P, c));
  j["cells"] = cj;
  json ranking = json::array();
  for (const auto& r : d.verdict.ranking) ranking.push_back(ranked_json(r));
  j["ranking"] = ranking;
  if (d.sensitivity.ran) {  // a "none": what could hide (docs/diagnosis.md, step 7)
    json hj = json::array();
    const auto opt_num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
    for (const auto& h : d.sensitivity.effects)
      hj.push_back({{"effect", h.effect}, {"param", h.param}, {"null_strength", opt_num(h.null_strength)},
                    {"default_strength", h.default_strength}, {"cell_significance_at_default", h.cell_z_default},
                    {"most_sensitive_cell", h.cell}, {"min_detectable_strength", opt_num(h.min_detectable)},
                    {"min_detectable_beyond_library_range", h.beyond_range}, {"absorbed_by_recalibration", h.absorbed},
                    {"absorbed_mostly_by", h.partner}, {"refused", h.refused},
                    {"extra_condition", h.extra_condition.empty() ? json(nullptr) : json(h.extra_condition)},
                    {"extra_condition_min_detectable_strength", h.extra_condition.empty() ? json(nullptr) : opt_num(h.extra_min_detectable)},
                    {"extra_condition_absorbed", h.extra_condition.empty() ? json(nullptr) : json(h.extra_absorbed)}});
    json oj = json::array();
    for (const auto& o : d.sensitivity.options) oj.push_back({{"set", o.set}, {"refused", o.refused}});
    j["what_could_hide"] = {{"significance", d.verdict.significance}, {"effects", hj}, {"extra_conditions_tried", oj},
                            {"extra_condition_runs", d.sensitivity.extra_runs}};
  }
  if (d.verification.pair) {
    const Pair& p = *d.verification.pair;
    const Candidate &a = d.screening.candidates[p.a], &b = d.screening.candidates[p.b];
    j["pair"] = {{"effects", {a.name, b.name}},
                 {"params", {{a.key, p.s_a}, {b.key, p.s_b}}},
                 {"heldout_gap_before", p.gap_before}, {"heldout_gap_after", p.gap_after}, {"shrink", p.shrink},
                 {"better_than_best_single", p.better_than_best_single}};
  } else {
    j["pair"] = nullptr;
  }
  json cal = {{"parameters", d.parameters.names}, {"iterations", fit_json(d.calibration.log)}};
  for (std::size_t q = 0; q < d.parameters.names.size(); ++q) {
    const long jj = static_cast<long>(q);
    const double t = d.calibration.theta(jj), sd = jj < d.calibration.theta_sd.size() ? d.calibration.theta_sd(jj) : 0.0;
    cal["fitted"][d.parameters.names[q]] = std::exp(t);
    cal["interval"][d.parameters.names[q]] = {std::exp(t - sd), std::exp(t + sd)};  // one standard deviation
  }
  j["calibration"] = cal;
  // the measurement's nuisance (docs/diagnosis.md, step 2b): prior widths, and per condition the fit at the baseline
  {  // how the residuals are weighted (docs/diagnosis.md, step 1)
    json rj = json::object();
    for (std::size_t o = 0; o < d.noise.rho.size(); ++o)
      if (!d.noise.rho[o].empty()) rj[observable_name(static_cast<int>(o))] = d.noise.rho[o];
    j["weights"] = {{"bed_covariance", d.noise.covariance}, {"correlation_by_lag", rj}};
  }
  j["nuisance"] = {{"depth_offset_sigma_m", d.nuisance.depth_offset_sigma}, {"time_origin_sigma_s", d.nuisance.time_origin_sigma},
                   {"bound_in_sigmas", 4.0}, {"best_entry_effect", d.nuisance_best.effect}};
  json conds = json::array();
  for (std::size_t c = 0; c < P.cond_names.size(); ++c) {
    conds.push_back({{"name", P.cond_names[c]}, {"set", P.cond_sets[c]},
                     {"noise_sigma_m", P.noise[c]}, {"noise_estimated", P.noise_estimated[c]},
                     {"phase_times_s", P.phase_times[c]}, {"heldout_gap_baseline", d.gaps.condition_gap[c]}});
    if (c < d.nuisance_fit.depth_offset.size()) {
      conds.back()["depth_offset_m"] = d.nuisance_fit.depth_offset[c];
      conds.back()["time_origin_s"] = d.nuisance_fit.time_origin[c];
    }
    if (c < d.nuisance_best.depth_offset.size()) {
      conds.back()["best_entry_depth_offset_m"] = d.nuisance_best.depth_offset[c];
      conds.back()["best_entry_time_origin_s"] = d.nuisance_best.time_origin[c];
    }
  }
  j["conditions"] = conds;
  j["heldout_gap_baseline"] = d.gaps.base_gap;
  {
    // the model's bed-to-bed scatter (m, m/s) per observable and phase, as the rows saw it
    std::map<std::string, std::pair<double, int>> sc;
    for (std::size_t i = 0; i < P.rows.size(); ++i) {
      const Row& r = P.rows[i];
      auto& e = sc[std::string(observable_name(r.obs)) + " / " + phase_name(P, r.phase)];
      e.first += d.noise.sig_model(static_cast<long>(i));
      e.second += 1;
    }
    json sj;
    for (const auto& [k, v] : sc) sj[k] = v.first / v.second;
    j["bed_to_bed_scatter"] = sj;
  }
  j["gap_units"] = "gaps are RMS residuals in units of the combined noise (measurement noise and the model's bed-to-bed scatter); 1 = at the noise level";
  j["command"] = P.command;
  j["model_runs"] = d.model_runs;
  j["model_runs_by_stage"] = json::array();  // in the order the stages ran
  for (const auto& [k, v] : d.runs_by_stage) j["model_runs_by_stage"].push_back({{"stage", k}, {"runs", v}});
  j["jacobian"] = d.broyden ? "broyden" : "finite-difference";
  j["stop_at_noise"] = d.noise_stop;
  {  // how each fit ended (a key of its own, so that the entries above keep their layout)
    json ends = {{"calibration", fit_end_json(d.calibration.end)}};
    json refits = json::object();
    for (const auto& r : d.verdict.ranking)
      if (r.refitted) refits[r.effect] = fit_end_json(r.fit_end);
    ends["refits"] = refits;
    j["fit_ends"] = ends;
  }
  j["ensemble_beds"] = d.noise.ensemble;
  j["sim_wall_s"] = d.sim_wall_s;
  j["candidates"] = json::array();
  for (const auto& e : d.screening.candidates) j["candidates"].push_back(e.name);
  return j;
}

std::string report_markdown(const Diagnosis& d, const std::string& data_origin, const std::string& model_origin) {
  const Problem& P = d.problem;
  std::ostringstream os;
  os << "# Sim-to-real diagnosis\n\n";
  os << "Model `" << model_origin << "`, data `" << data_origin << "` (" << P.cond_names.size() << " conditions, command "
     << P.command << "), " << d.model_runs << " model runs.\n\n";
  const std::string& v = d.verdict.verdict;
  const std::vector<RankedEffect>& ranking = d.verdict.ranking;
  os << "## Verdict: **" << v << "**\n\n";
  if (P.in_sample)
    os << "**One condition only: there is no condition to hold out.**  Every \"held-out\" number below is in "
          "sample (fitted to the data it is judged on), so a shrink shows that an effect can fit these data, not that "
          "it predicts data it was not fitted to.  Another condition (another speed, mass, depth or stroke energy) "
          "is what would test it.\n\n";
  if (v == "none") {
    os << "No cell of the residual map departs from the data beyond the noise (measurement noise combined with the "
          "model's own bed-to-bed scatter).  That is not proof that the calibrated model is right: an effect weaker "
          "than these data can show, or one that a recalibration mimics, would leave the same map.\n\n";
    if (d.sensitivity.ran) {
      os << "### What could hide here\n\nEach candidate at the library's default strength, after a recalibration "
            "absorbed what it can: the significance its trace would give the most sensitive cell of the residual map, "
            "the smallest strength that would make a cell significant (both bars of the map: z > "
         << num(d.verdict.significance, "%.0f") << " and an RMS above twice the noise), and the share of its "
            "fingerprint the recalibration mimics (near 100 %: degenerate with that parameter; a condition that moves "
            "the two apart, another mass, speed, depth or stroke energy, is what breaks it).\n\n"
            "The last column: of the extra conditions tried (the first condition with one control changed, run at the "
            "calibrated point), the one that would lower the smallest detectable strength most, with that strength and "
            "the share then mimicked.\n\n"
            "| effect | parameter (null -> default) | cell z at default (cell) | smallest detectable | mimicked by recalibration | mostly by | one more condition |\n"
            "|---|---|---|---|---|---|---|\n";
      for (const auto& h : d.sensitivity.effects) {
        os << "| " << h.effect << " | " << h.param << " (" << (std::isnan(h.null_strength) ? std::string("off") : num(h.null_strength, "%.3g"))
           << " -> " << num(h.default_strength, "%.3g") << ") | " << num(h.cell_z_default, "%.2f") << " (" << h.cell << ") | "
           << (!h.refused.empty() ? "refused by the model: " + h.refused
               : std::isnan(h.min_detectable) ? std::string("not detectable here")
                                              : num(h.min_detectable, "%.3g") + (h.beyond_range ? " (beyond the library's range)" : ""))
           << " | " << num(100 * h.absorbed, "%.0f") << " % | " << (h.partner.empty() ? "-" : "`" + h.partner + "`") << " | "
           << (h.extra_condition.empty() ? std::string(d.sensitivity.options.empty() ? "not tried" : "none lowers it")
                                         : "`" + h.extra_condition + "`: " + num(h.extra_min_detectable, "%.3g") + ", " +
                                               num(100 * h.extra_absorbed, "%.0f") + " % mimicked")
           << " |\n";
      }
      for (const auto& o : d.sensitivity.options)
        if (!o.refused.empty()) os << "\nExtra condition `" << o.set << "` refused by the model: " << o.refused << "\n";
      os << "\n";
    }
  } else {
    const GapCell& g = d.gaps.cells.at(static_cast<std::size_t>(d.gaps.worst));
    const std::array<double, 2> band = depth_band(P, g.band);
    os << "Where: **" << observable_name(g.obs) << "**, phase **" << phase_name(P, g.phase) << "**, ";
    if (g.obs == kStroke)
      os << "strokes " << std::lround(g.t0) + 1 << "-" << std::lround(g.t1) + 1;
    else
      os << "t = " << num(g.t0, "%.4f") << "-" << num(g.t1, "%.4f") << " s";
    os << ", depth band " << mm(band[0]) << "-" << mm(band[1]) << " mm: RMS residual " << in_unit(g.obs, g.rms_si) << " = "
       << num(std::sqrt(g.chi2n), "%.2f") << " x noise (significance z = " << num(g.z, "%.1f") << ").\n\n";
    if ((v == "effect" || v == "ambiguous") && !ranking.empty()) {
      if (v == "ambiguous")
        os << "**Ambiguous:** " << ranking[0].effect << " and " << d.verdict.runner_up << " both close the held-out gap, and "
           << "the runner-up's held-out chi^2 (in effective independent rows) is only " << num(d.verdict.runner_up_dchi2, "%.2g")
           << " above the best's (below " << num(d.verdict.ambiguity_dchi2, "%.0f") << "): these data do not tell them apart.  "
              "A condition where their fingerprints differ (another mass, speed, depth or stroke energy) is what would.\n\n";
      const RankedEffect& b = ranking[0];
      os << "Which: **" << b.effect << "** with ";
      os << "`" << b.param << " = " << num(b.strength, "%.4g") << "`";
      if (b.refitted) os << " (interval " << num(b.interval.lo, "%.3g") << "-" << num(b.interval.hi, "%.3g") << ")";
      if (b.refitted) {  // fitted together with the effect
        os << ", fitted together with";
        for (const auto& [k, x] : by_name(b.calibration)) os << " `" << k << " = " << num(x, "%.4g") << "`";
      }
      os << (P.in_sample ? ".\n\nHow much closer, in sample (one condition): gap "
                         : ".\n\nHow much closer on conditions it was not fitted to (leave one condition out): held-out gap ")
         << num(b.gaps.before, "%.2f") << " -> " << num(b.gaps.after, "%.2f")
         << " (shrink " << num(100 * b.gaps.shrink, "%.0f") << " %); in the gap region "
         << num(b.gaps.before_region, "%.2f") << " -> " << num(b.gaps.after_region, "%.2f") << ".\n\n";
      if (d.nested.ran)
        os << "The choice made inside each fold (nested: the held-out condition takes no part in choosing what predicts it): "
           << d.nested.agree << " of " << d.nested.folds.size() << " folds chose " << b.effect << "; the procedure's held-out gap "
           << num(d.nested.before, "%.2f") << " -> " << num(d.nested.after, "%.2f") << " (shrink " << num(100 * d.nested.shrink, "%.0f") << " %).\n\n";
    } else {
      os << "No candidate of the library closes the held-out gap (a shrink of at least 30 % that leaves at most 2 x the "
            "noise on conditions it was not fitted to, and the same shrink when the choice is made inside each fold): the "
            "cause is outside the library (or a combination it cannot express).  The ranking below shows how far each "
            "candidate got.\n\n";
      if (d.nested.ran)
        os << "Nested (the choice made inside each fold): held-out gap " << num(d.nested.before, "%.2f") << " -> "
           << num(d.nested.after, "%.2f") << " (shrink " << num(100 * d.nested.shrink, "%.0f") << " %).\n\n";
    }
  }
  os << "![residual map](residual_map.png)\n\n![data, baseline and best candidate](overlays.png)\n\n";
  os << "## Ranking (best first)\n\n| effect | parameter | held-out gap before | after | shrink | in gap region before -> after | method |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : ranking) {
    const std::string p = r.param + " = " + num(r.strength, "%.4g") + " ";
    os << "| " << r.effect << " | " << p << " | " << num(r.gaps.before, "%.2f") << " | "
       << num(r.gaps.after, "%.2f") << " | " << num(100 * r.gaps.shrink, "%.0f") << " % | "
       << num(r.gaps.before_region, "%.2f") << " -> " << num(r.gaps.after_region, "%.2f")
       << " | " << r.method << (r.verified_with_runs ? ", verified with held-out runs" : "") << " |\n";
  }
  if (d.verification.pair) {
    const Pair& p = *d.verification.pair;
    os << "\nBest pair " << d.screening.candidates[p.a].name << " + " << d.screening.candidates[p.b].name << ": held-out gap "
       << num(p.gap_after, "%.2f") << " (shrink " << num(100 * p.shrink, "%.0f") << " %), "
       << (p.better_than_best_single ? "better" : "not better") << " than the best single effect.\n";
  }
  os << "\n## Calibration (the baseline, without any effect)\n\n";
  std::vector<std::pair<std::string, double>> fitted;
  for (std::size_t q = 0; q < d.parameters.names.size(); ++q)
    fitted.emplace_back(d.parameters.names[q], std::exp(d.calibration.theta(static_cast<long>(q))));
  for (const auto& [k, x] : by_name(fitted)) os << "- `" << k << "` = " << num(x, "%.5g") << "\n";
  if (!d.nuisance_fit.depth_offset.empty()) {
    os << "\nNuisance of the measurement, fitted per condition with the baseline (priors: depth offset +-"
       << mm(d.nuisance.depth_offset_sigma) << " mm, time origin +-" << num(1e3 * d.nuisance.time_origin_sigma, "%.3g")
       << " ms, each bounded at 4 widths; docs/diagnosis.md, step 2b):\n\n| condition | depth offset (mm) | time origin (ms) |";
    const bool best = !d.nuisance_best.depth_offset.empty();
    if (best) os << " with " << d.nuisance_best.effect << ": depth offset (mm) | time origin (ms) |";
    os << "\n|---|---|---|" << (best ? "---|---|" : "") << "\n";
    for (std::size_t c = 0; c < P.cond_names.size(); ++c) {
      os << "| " << P.cond_names[c] << " | " << mm(d.nuisance_fit.depth_offset[c]) << " | "
         << num(1e3 * d.nuisance_fit.time_origin[c], "%.3f") << " |";
      if (best) os << " " << mm(d.nuisance_best.depth_offset[c]) << " | " << num(1e3 * d.nuisance_best.time_origin[c], "%.3f") << " |";
      os << "\n";
    }
    os << "\nA nuisance at its bound (4 widths) has absorbed part of the gap: the prior may be too wide, or the model lacks an effect.\n";
  }
  os << "\n## Residual map (observable x phase x depth band)\n\n| observable | phase | depth band (mm) | samples | RMS/noise | z | significant |\n|---|---|---|---|---|---|---|\n";
  for (const auto& c : d.gaps.cells) {
    const std::array<double, 2> band = depth_band(P, c.band);
    os << "| " << observable_name(c.obs) << " | " << phase_name(P, c.phase) << " | " << mm(band[0]) << "-"
       << mm(band[1]) << " | " << c.idx.size() << " | " << num(std::sqrt(c.chi2n), "%.2f") << " | "
       << num(c.z, "%.1f") << " | " << (c.significant ? "**yes**" : "no") << " |\n";
  }
  os << "\nGaps are RMS residuals in units of the combined noise (1 = at the noise level). Method: docs/diagnosis.md.\n";
  return os.str();
}

std::string selfcheck_markdown(const json& s) {
  std::ostringstream os;
  auto f = [&](const char* k) { return s[k].is_null() ? std::string("-") : num(s[k].get<double>(), "%.2f"); };
  os << "# Diagnosis self-check (withheld effects)\n\n";
  if (s.value("reality", std::string("native")) == "lammps")
    os << "Reality: **LAMMPS** (pair granular on the LAMMPS engine, another packing with 0.7 x the large grains' fraction, "
          "k and mu both off; hidden effects carried by LAMMPS where it has them; docs/diagnosis.md).\n\n";
  else
    os << "Reality: the model's own engine (another packing or time step: the twin).\n\n";
  os << "| metric | value | target |\n|---|---|---|\n";
  os << "| top-1 accuracy (" << s["n_effect_cases"].get<int>() << " effect cases) | " << f("top1_accuracy") << " | (targets: clearly detectable) |\n";
  os << "| null false-alarm rate (" << s["n_null_cases"].get<int>() << " null cases) | " << f("null_false_alarm_rate") << " | <= 0.05 |\n";
  os << "| median held-out shrink | " << f("median_heldout_shrink") << " | |\n";
  os << "| unexplained detection rate (" << s["n_out_of_library_cases"].get<int>() << " out-of-library cases) | " << f("unexplained_detection_rate") << " | |\n";
  if (s.contains("n_detectable")) {
    os << "| top-1 accuracy, clearly detectable (" << s["n_detectable"].get<int>() << " cases with z >= " << num(s["detectable_z_threshold"].get<double>(), "%.0f")
       << ") | " << f("top1_accuracy_detectable") << " | >= 0.85 |\n";
    os << "| median held-out shrink, clearly detectable | " << f("median_heldout_shrink_detectable") << " | >= 0.6 |\n";
    os << "| unexplained detection rate, clearly detectable (" << s["n_out_of_library_detectable"].get<int>() << " cases) | "
       << f("unexplained_detection_rate_detectable") << " | |\n";
  }
  if (s.contains("scores")) {  // over all cases, 95 % Wilson intervals
    const json& sc = s["scores"];
    auto rc = [&](const json& r) {
      if (r["rate"].is_null()) return std::string("- (0 cases)");
      return std::to_string(r["k"].get<int>()) + " of " + std::to_string(r["n"].get<int>()) + " = " + num(r["rate"].get<double>(), "%.2f") + " (" +
             num(r["ci95"][0].get<double>(), "%.2f") + "-" + num(r["ci95"][1].get<double>(), "%.2f") + ")";
    };
    os << "\n**Over all cases** (rate, 95 % Wilson interval):\n\n| score | value |\n|---|---|\n";
    os << "| top-1 (verdict effect, truth first), all effect cases | " << rc(sc["top1_all_effect_cases"]) << " |\n";
    os << "| truth in an ambiguous pair | " << rc(sc["truth_in_ambiguous_pair"]) << " |\n";
    os << "| null false alarms | " << rc(sc["null_false_alarms"]) << " |\n";
    os << "| out of library -> unexplained | " << rc(sc["unexplained_out_of_library"]) << " |\n";
    auto md = [&](const json& v) { return v.is_null() ? std::string("-") : num(v.get<double>(), "%.2f"); };
    os << "| median held-out shrink of the truth / nested (choice inside each fold) | " << md(sc["median_heldout_shrink_of_truth"]) << " / "
       << md(sc["median_nested_heldout_shrink"]) << " |\n";
    for (const auto& b : sc["power_curve"]["pooled_thirds_of_range"])
      os << "| power: top-1 with the true strength in " << num(b["relative_strength"][0].get<double>(), "%.2f") << "-"
         << num(b["relative_strength"][1].get<double>(), "%.2f") << " of its drawn range | " << rc(b) << " |\n";
    for (auto it = sc["interval_coverage"].begin(); it != sc["interval_coverage"].end(); ++it)
      os << "| coverage of " << it.key() << ": 1 sd (nominal 0.68) / 2 sd (0.95) | " << rc(it.value()["sd1"]) << " / " << rc(it.value()["sd2"]) << " |\n";
  }
  if (s.contains("by_twin"))
    for (auto it = s["by_twin"].begin(); it != s["by_twin"].end(); ++it) {
      const json& b = it.value();
      os << "\nReality on " << (it.key() == "bed.seed" ? "another packing (bed.seed)" : "the same packing with another dt") << ": top-1 "
         << (b["top1_accuracy"].is_null() ? std::string("-") : num(b["top1_accuracy"].get<double>(), "%.2f")) << " of " << b["effect_cases"].get<int>()
         << " effect cases, null false alarms " << (b["null_false_alarm_rate"].is_null() ? std::string("-") : num(b["null_false_alarm_rate"].get<double>(), "%.2f"))
         << " of " << b["null_cases"].get<int>() << ".";
    }
  os << "\n\nWall " << num(s["wall_s"].get<double>(), "%.0f") << " s.\n\n| case | kind | truth | detectability z | verdict | top | correct | shrink of truth |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : s["cases"]) {
    const json& t = c["truth"]["effect"];
    if (c.contains("skipped")) {
      os << "| " << c["case"].get<int>() << " | " << c["kind"].get<std::string>() << " | " << (t.is_string() ? t.get<std::string>() : "-")
         << " | | skipped: " << c["skipped"].get<std::string>() << " | | | |\n";
      continue;
    }
    os << "| " << c["case"].get<int>() << " | " << c["kind"].get<std::string>() << " | " << (t.is_string() ? t.get<std::string>() : "-") << " | "
       << (c.contains("detectability") ? num(c["detectability"]["z"].get<double>(), "%.1f") : std::string("-")) << " | "
       << c["verdict"].get<std::string>() << " | " << c["top"].get<std::string>() << " | " << (c["correct"].get<bool>() ? "yes" : "no") << " | "
       << num(c["heldout_shrink_of_truth"].get<double>(), "%.2f") << " |\n";
  }
  return os.str();
}

}  // namespace molesim::diagnosis
