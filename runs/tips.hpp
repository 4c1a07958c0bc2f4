#pragma once
// The tip study (paper Sec. 4, Figs. 9-13): every tip from one shared initial bed.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "granular/state.hpp"
#include "runs/impact.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::io {
class Checkpoints;  // io/checkpoint.hpp: run k of the study (tips, then wall contrast) is slot k
}  // namespace molesim::io

namespace molesim::runs {

struct TipsResult {
  std::vector<io::ImpactResult> tips;
  std::vector<io::ImpactResult> wall_contrast;  // standard, absorbing (if requested)
  nlohmann::json summary;                   // tips[], trend checks, wall contrast
  std::string incomplete;                   // empty, or the blow-up that stopped the study
};

// The tip list of the study: cones of tips.angles_deg, plus (tips.ogive) the 25 deg cone and the ogive.
std::vector<std::pair<std::string, double>> tip_list(const scenarios::Scenario& sc);
TipsResult run_tips(const scenarios::Scenario& sc, const granular::BedState& bed, const Progress& progress = {},
                    io::Checkpoints* ck = nullptr);

}  // namespace molesim::runs
