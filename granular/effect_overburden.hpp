#pragma once
// Overburden effect: a line load q (N/m) on the free surface.  The box is cut into columns one
// largest-disc diameter wide; the highest disc (by its top, y + r) of each occupied column carries an
// equal share of q * width downwards, so the total surcharge is exactly q * width.
// Hook: Simulation::refresh_surface_load (granular/simulation.cpp) finds the surface discs at every
// neighbour-list rebuild (after any re-ordering: a disc has then moved at most skin/2 since its
// column's top was found); the derivative assembly adds their loads.  Energy: none in elastic_energy
// (the load's work is external).  Scenario side: scenarios/effects/overburden.cpp.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace molesim::granular {

struct OverburdenEffect {
  bool enabled = false;
  double load = 0.0;  // N/m
};

// The surface discs of n discs at (x, y) with radii r in a periodic box of `width`, and the downward
// force on each: out = (disc index, N).  r_max: the largest radius (the column width).
inline void overburden_surface_load(const OverburdenEffect& o, double width, double r_max, std::size_t n,
                                    const double* x, const double* y, const double* r,
                                    std::vector<std::pair<std::uint32_t, double>>& out) {
  out.clear();
  if (!o.enabled || n == 0) return;
  const int nc = std::max(1, static_cast<int>(std::floor(width / (2.0 * r_max))));
  const double cw = width / nc;
  std::vector<long> top(static_cast<std::size_t>(nc), -1);
  std::vector<double> ytop(static_cast<std::size_t>(nc), -1e300);
  for (std::size_t i = 0; i < n; ++i) {
    double xi = std::fmod(x[i], width);
    if (xi < 0.0) xi += width;
    const auto c = static_cast<std::size_t>(std::min(nc - 1, static_cast<int>(xi / cw)));
    if (y[i] + r[i] > ytop[c]) { ytop[c] = y[i] + r[i]; top[c] = static_cast<long>(i); }
  }
  long occupied = 0;
  for (long t : top) occupied += t >= 0;
  const double share = o.load * width / static_cast<double>(occupied);
  for (long t : top)
    if (t >= 0) out.emplace_back(static_cast<std::uint32_t>(t), share);
}

}  // namespace molesim::granular
