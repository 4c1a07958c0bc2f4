#pragma once
// The penetration phase of an impact (Ciamarra et al. 2004: a nearly constant deceleration between
// the first contact and the arrest): a least-squares line through v(t) over the samples with
// 0.2 v0 < v < 0.8 v0 before the first time v drops to 0.2 v0; deceleration = -slope, and R^2.
#include <optional>

#include "io/results.hpp"

namespace molesim::analysis {

struct PenetrationFit {
  double from_s = 0.0, to_s = 0.0;  // the samples the line is fitted through
  double deceleration = 0.0;        // m/s^2 (> 0 when the penetrator slows down)
  double r_squared = 0.0;
};

// Empty without samples, or with fewer than 3 in the window.
std::optional<PenetrationFit> penetration_fit(const io::ImpactResult& r);

}  // namespace molesim::analysis
