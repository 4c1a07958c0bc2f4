#pragma once
// How the tips of a study rank: the paper's single-impact finding (Sec. 4, Fig. 11) is that a sharper
// cone goes deeper; over many hammer strokes the same question is asked of the progress per stroke.
// And the ogive against the cones (Fig. 13: the ogive goes about as deep as the 25 deg cone).
#include <optional>
#include <utility>
#include <vector>

namespace molesim::analysis {

struct ConeValue {
  double angle_deg = 0.0;
  double value = 0.0;  // final depth (impacts) or mean progress per stroke (hammering), m
};

// A neighbouring pair, blunter then sharper, where the sharper cone does not exceed the blunter one.
struct RankDisagreement {
  double sharper_deg = 0.0, blunter_deg = 0.0;
  double sharper_value = 0.0, blunter_value = 0.0;
};

struct ConeRanking {
  std::vector<ConeValue> cones;                 // sorted from the bluntest to the sharpest
  std::vector<RankDisagreement> disagreements;  // empty: the value increases as the angle decreases
  bool sharper_goes_further() const { return disagreements.empty(); }
};

ConeRanking rank_cones(std::vector<ConeValue> cones);

// The cone whose value is closest to `value` (the first of equals, in ranking order); empty without cones.
std::optional<double> closest_cone_deg(const ConeRanking& r, double value);

}  // namespace molesim::analysis
