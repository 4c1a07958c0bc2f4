#include "analysis/tip_ranking.hpp"

#include <algorithm>
#include <cmath>

namespace molesim::analysis {

ConeRanking rank_cones(std::vector<ConeValue> cones) {
  ConeRanking r;
  std::sort(cones.begin(), cones.end(), [](const ConeValue& a, const ConeValue& b) { return a.angle_deg > b.angle_deg; });
  for (std::size_t k = 1; k < cones.size(); ++k)
    if (!(cones[k].value > cones[k - 1].value))
      r.disagreements.push_back({cones[k].angle_deg, cones[k - 1].angle_deg, cones[k].value, cones[k - 1].value});
  r.cones = std::move(cones);
  return r;
}

std::optional<double> closest_cone_deg(const ConeRanking& r, double value) {
  std::optional<double> out;
  double best = 1e300;
  for (const auto& c : r.cones)
    if (std::abs(c.value - value) < best) {
      best = std::abs(c.value - value);
      out = c.angle_deg;
    }
  return out;
}

}  // namespace molesim::analysis
