#include "granular/neighbor.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace molesim::granular {

int CellGrid::cell_x(double x) const {
  int c = static_cast<int>(std::floor(x / cell_w));
  c %= nx;
  if (c < 0) c += nx;
  return c;
}

int CellGrid::cell_y(double y) const {
  const int c = static_cast<int>(std::floor((y - y0) / cell_h));
  return std::clamp(c, 0, ny - 1);
}

void build_grid(CellGrid& g, const BedState& s, double width, double cell) {
  const std::size_t n = s.n;
  const double* y = s.y();
  double ymin = 0.0, ymax = 0.0;
  if (n > 0) {
    ymin = ymax = y[0];
    for (std::size_t i = 1; i < n; ++i) {
      ymin = std::min(ymin, y[i]);
      ymax = std::max(ymax, y[i]);
    }
  }
  g.nx = std::max(1, static_cast<int>(std::floor(width / cell)));
  if (g.nx < 3) throw std::invalid_argument("bed width must be at least 3 neighbour cells");
  g.cell_w = width / g.nx;
  g.cell_h = cell;
  g.y0 = ymin - 0.5 * cell;
  g.ny = std::max(1, static_cast<int>(std::ceil((ymax - g.y0) / cell)) + 1);
  const std::size_t ncell = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  g.start.assign(ncell + 1, 0);
  g.items.resize(n);
  std::vector<std::uint32_t> cell_of(n);
  const double* x = s.x();
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<std::uint32_t>(g.cell_y(y[i]) * g.nx + g.cell_x(x[i]));
    cell_of[i] = c;
    ++g.start[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) g.start[c + 1] += g.start[c];
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) g.items[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
}

std::vector<std::uint32_t> cell_order(const CellGrid& g) { return g.items; }

void build_pairs(NeighborList& nl, const BedState& s, double width, double skin, double wall_y) {
  const std::size_t n = s.n;
  const double* x = s.x();
  const double* y = s.y();
  const double* r = s.r.data();
  const CellGrid& g = nl.grid;
  nl.start.assign(n + 1, 0);
  nl.j.clear();
  nl.shift.clear();
  nl.near_bottom.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = g.cell_x(x[i]);
    const int cy = g.cell_y(y[i]);
    for (int dy = -1; dy <= 1; ++dy) {
      const int yy = cy + dy;
      if (yy < 0 || yy >= g.ny) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        int xx = cx + dx;
        std::int8_t sh = 0;
        if (xx < 0) { xx += g.nx; sh = -1; }
        if (xx >= g.nx) { xx -= g.nx; sh = 1; }
        const std::size_t c = static_cast<std::size_t>(yy * g.nx + xx);
        for (std::uint32_t k = g.start[c]; k < g.start[c + 1]; ++k) {
          const std::uint32_t jj = g.items[k];
          if (jj <= i) continue;
          const double ddx = x[jj] + sh * width - x[i];
          const double ddy = y[jj] - y[i];
          const double cut = r[i] + r[jj] + skin;
          if (ddx * ddx + ddy * ddy < cut * cut) {
            nl.j.push_back(jj);
            nl.shift.push_back(sh);
          }
        }
      }
    }
    nl.start[i + 1] = static_cast<std::uint32_t>(nl.j.size());
    if (y[i] - r[i] < wall_y + skin) nl.near_bottom.push_back(static_cast<std::uint32_t>(i));
  }
  nl.x_ref.assign(x, x + n);
  nl.y_ref.assign(y, y + n);
  ++nl.builds;
}

double max_displacement(const NeighborList& nl, const BedState& s) {
  const double* x = s.x();
  const double* y = s.y();
  double m2 = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double dx = x[i] - nl.x_ref[i];
    const double dy = y[i] - nl.y_ref[i];
    m2 = std::max(m2, dx * dx + dy * dy);
  }
  return std::sqrt(m2);
}

namespace {
template <class T>
void permute(std::vector<T>& v, const std::vector<std::uint32_t>& perm, std::size_t offset = 0) {
  std::vector<T> tmp(perm.size());
  for (std::size_t k = 0; k < perm.size(); ++k) tmp[k] = v[offset + perm[k]];
  std::copy(tmp.begin(), tmp.end(), v.begin() + static_cast<std::ptrdiff_t>(offset));
}
}  // namespace

void permute_discs(BedState& s, const std::vector<std::uint32_t>& perm) {
  for (std::size_t blk = 0; blk < 6; ++blk) permute(s.q, perm, blk * s.n);
  permute(s.r, perm);
  permute(s.m, perm);
  permute(s.inv_m, perm);
  permute(s.inv_I, perm);
  permute(s.wall_preload, perm);
  permute(s.id, perm);
  permute(s.species, perm);
}

}  // namespace molesim::granular
