#pragma once
// The tip study (paper Sec. 4, Figs. 9-13): every tip from one shared initial bed.
#include <string>
#include <utility>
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
  std::vector<std::pair<std::string, double>> list;  // (kind, angle_deg) of each tip run, as tip_list()
  std::vector<double> masses;               // kg, the penetrator of each tip run
  std::string incomplete;                   // empty, or the blow-up that stopped the study
};

// The tip list of the study: cones of tips.angles_deg, plus (tips.ogive) the 25 deg cone and the ogive.
std::vector<std::pair<std::string, double>> tip_list(const scenarios::Scenario& sc);
TipsResult run_tips(const scenarios::Scenario& sc, const granular::BedState& bed, const Progress& progress = {},
                    io::Checkpoints* ck = nullptr);

}  // namespace molesim::runs
