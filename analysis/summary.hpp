#pragma once
// summary.json: what a run says about itself, built from the typed run records (io/results.hpp) in
// ONE place for every command -- the impact, the tip study, the hammering mole (one tip or a
// comparison of tips), and the bed behind them.  Units are in the key names (_m, _s, _J, _mps).
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/results.hpp"

namespace molesim::analysis {

// Where the bed came from: bed_file, bed_cache, bed_from_cache, bed_relax_*, bed_build_wall_s.
nlohmann::json bed_json(const io::BedInfo& b);

// One impact: depths, stop, flags, counts, the penetration-phase fit (penetration.hpp).
nlohmann::json impact_json(const io::ImpactResult& r);

// The tip study: every tip run (kind and angle from the study's tip list, the penetrator's mass),
// the paper's trend (depth increases as the cone angle decreases), the ogive against the 25 deg cone,
// and the wall contrast (probe RMS velocity after 20 ms: a reflecting bottom keeps the bed ringing).
struct TipRuns {
  const std::vector<io::ImpactResult>* tips = nullptr;           // in the order of `list`, maybe fewer (a blow-up)
  const std::vector<std::pair<std::string, double>>* list = nullptr;  // (kind, angle_deg) per tip
  const std::vector<double>* masses = nullptr;                   // kg, per tip
  const std::vector<io::ImpactResult>* wall_contrast = nullptr;  // standard, absorbing (maybe fewer, or none)
};
nlohmann::json tips_json(const TipRuns& runs);

// One hammering run, and its strokes.
nlohmann::json hammer_json(const io::HammerResult& r);
nlohmann::json strokes_json(const io::HammerResult& r);
// Several tips hammered (hammer.compare_tips): each run with its strokes under "tips", the multi-cycle
// ranking against the single-impact finding and the ogive against the 25 deg cone.
nlohmann::json hammer_tips_json(const std::vector<io::HammerResult>& runs);

}  // namespace molesim::analysis
