#include "diagnosis/report.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace molesim::diagnosis {

using nlohmann::json;

namespace {
std::string num(double v, const char* f = "%.3g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
std::string mm(const json& v) { return v.is_number() ? num(1e3 * v.get<double>(), "%.2f") : "-"; }
}  // namespace

std::string report_markdown(const json& j, const std::string& data_origin, const std::string& model_origin) {
  std::ostringstream os;
  os << "# Sim-to-real diagnosis\n\n";
  os << "Model `" << model_origin << "`, data `" << data_origin << "` (" << j["conditions"].size() << " conditions, command "
     << j["command"].get<std::string>() << "), " << j["model_runs"].get<long>() << " model runs.\n\n";
  const std::string v = j["verdict"];
  os << "## Verdict: **" << v << "**\n\n";
  if (v == "none") {
    os << "No cell of the residual map departs from the data beyond the noise (measurement noise combined with the "
          "model's own bed-to-bed scatter): the calibrated model explains these data.\n\n";
  } else {
    const json& g = j["gap"];
    os << "Where: **" << g["observable"].get<std::string>() << "**, phase **" << g["phase"].get<std::string>() << "**, ";
    if (g.contains("strokes"))
      os << "strokes " << g["strokes"][0].get<long>() << "-" << g["strokes"][1].get<long>();
    else
      os << "t = " << num(g["time_window_s"][0].get<double>(), "%.4f") << "-" << num(g["time_window_s"][1].get<double>(), "%.4f") << " s";
    os << ", depth band "
       << mm(g["depth_band_m"][0]) << "-" << mm(g["depth_band_m"][1]) << " mm: RMS residual " << mm(g["rms_residual"]) << " mm = "
       << num(g["rms_over_noise"].get<double>(), "%.2f") << " x noise (significance z = " << num(g["significance"].get<double>(), "%.1f")
       << ").\n\n";
    if (v == "effect" && !j["ranking"].empty()) {
      const json& b = j["ranking"][0];
      os << "Which: **" << b["effect"].get<std::string>() << "** with ";
      for (auto it = b["params"].begin(); it != b["params"].end(); ++it) {
        os << "`" << it.key() << " = " << num(it.value().get<double>(), "%.4g") << "`";
        if (b.contains("interval")) os << " (interval " << num(b["interval"][it.key()][0].get<double>(), "%.3g") << "-" << num(b["interval"][it.key()][1].get<double>(), "%.3g") << ")";
      }
      if (b.contains("calibration")) {  // fitted together with the effect
        os << ", fitted together with";
        for (auto it = b["calibration"].begin(); it != b["calibration"].end(); ++it)
          os << " `" << it.key() << " = " << num(it.value().get<double>(), "%.4g") << "`";
      }
      os << ".\n\nHow much closer on conditions it was not fitted to (leave one condition out): held-out gap "
         << num(b["heldout_gap_before"].get<double>(), "%.2f") << " -> " << num(b["heldout_gap_after"].get<double>(), "%.2f")
         << " (shrink " << num(100 * b["shrink"].get<double>(), "%.0f") << " %); in the gap region "
         << num(b["heldout_gap_before_region"].get<double>(), "%.2f") << " -> " << num(b["heldout_gap_after_region"].get<double>(), "%.2f") << ".\n\n";
    } else {
      os << "No candidate of the library closes the held-out gap (a shrink of at least 30 % that leaves at most 2 x the "
            "noise on conditions it was not fitted to): the cause is outside the library (or a combination it cannot "
            "express).  The ranking below shows how far each candidate got.\n\n";
    }
  }
  os << "![residual map](residual_map.png)\n\n![data, baseline and best candidate](overlays.png)\n\n";
  os << "## Ranking (best first)\n\n| effect | parameter | held-out gap before | after | shrink | in gap region before -> after | method |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : j["ranking"]) {
    std::string p;
    for (auto it = r["params"].begin(); it != r["params"].end(); ++it) p += it.key() + " = " + num(it.value().get<double>(), "%.4g") + " ";
    os << "| " << r["effect"].get<std::string>() << " | " << p << " | " << num(r["heldout_gap_before"].get<double>(), "%.2f") << " | "
       << num(r["heldout_gap_after"].get<double>(), "%.2f") << " | " << num(100 * r["shrink"].get<double>(), "%.0f") << " % | "
       << num(r["heldout_gap_before_region"].get<double>(), "%.2f") << " -> " << num(r["heldout_gap_after_region"].get<double>(), "%.2f")
       << " | " << r["method"].get<std::string>() << (r.value("verified_with_runs", false) ? ", verified with held-out runs" : "") << " |\n";
  }
  if (!j["pair"].is_null()) {
    const json& p = j["pair"];
    os << "\nBest pair " << p["effects"][0].get<std::string>() << " + " << p["effects"][1].get<std::string>() << ": held-out gap "
       << num(p["heldout_gap_after"].get<double>(), "%.2f") << " (shrink " << num(100 * p["shrink"].get<double>(), "%.0f") << " %), "
       << (p["better_than_best_single"].get<bool>() ? "better" : "not better") << " than the best single effect.\n";
  }
  os << "\n## Calibration (the baseline, without any effect)\n\n";
  for (auto it = j["calibration"]["fitted"].begin(); it != j["calibration"]["fitted"].end(); ++it)
    os << "- `" << it.key() << "` = " << num(it.value().get<double>(), "%.5g") << "\n";
  os << "\n## Residual map (observable x phase x depth band)\n\n| observable | phase | depth band (mm) | samples | RMS/noise | z | significant |\n|---|---|---|---|---|---|---|\n";
  for (const auto& c : j["cells"])
    os << "| " << c["observable"].get<std::string>() << " | " << c["phase"].get<std::string>() << " | " << mm(c["depth_band_m"][0]) << "-"
       << mm(c["depth_band_m"][1]) << " | " << c["samples"].get<long>() << " | " << num(c["rms_over_noise"].get<double>(), "%.2f") << " | "
       << num(c["significance"].get<double>(), "%.1f") << " | " << (c["significant"].get<bool>() ? "**yes**" : "no") << " |\n";
  os << "\nGaps are RMS residuals in units of the combined noise (1 = at the noise level). Method: docs/diagnosis.md.\n";
  return os.str();
}

std::string selfcheck_markdown(const json& s) {
  std::ostringstream os;
  auto f = [&](const char* k) { return s[k].is_null() ? std::string("-") : num(s[k].get<double>(), "%.2f"); };
  os << "# Diagnosis self-check (withheld effects)\n\n| metric | value | target |\n|---|---|---|\n";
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
