#pragma once
// The tip study (paper Sec. 4, Figs. 9-13): every tip from one shared initial bed.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "granular/state.hpp"
#include "runs/impact.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

struct TipsResult {
  std::vector<ImpactResult> tips;
  std::vector<ImpactResult> wall_contrast;  // standard, absorbing (if requested)
  nlohmann::json summary;                   // tips[], trend checks, wall contrast
  std::string incomplete;                   // empty, or the blow-up that stopped the study
};

// The tip list of the study: cones of tips.angles_deg, plus (tips.ogive) the 25 deg cone and the ogive.
std::vector<std::pair<std::string, double>> tip_list(const Scenario& sc);
class Checkpoints;  // scenarios/checkpoint.hpp: run k of the study (tips, then wall contrast) is slot k
TipsResult run_tips(const Scenario& sc, const granular::BedState& bed, const Progress& progress = {},
                    Checkpoints* ck = nullptr);

}  // namespace molesim::scenarios
