#include "granular/neighbor.hpp"

#include <omp.h>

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
  // counting sort of the discs by cell (stable: within a cell, discs keep their index order)
  g.start.assign(ncell + 1, 0);
  g.items.resize(n);
  g.cell_of.resize(n);
  const double* x = s.x();
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<std::uint32_t>(g.cell_y(y[i]) * g.nx + g.cell_x(x[i]));
    g.cell_of[i] = c;
    ++g.start[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) g.start[c + 1] += g.start[c];
  std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) g.items[fill[g.cell_of[i]]++] = static_cast<std::uint32_t>(i);
}

std::vector<std::uint32_t> cell_order(const CellGrid& g) { return g.items; }

void build_pairs(NeighborList& nl, const BedState& s, double width, double skin, double wall_y, int threads) {
  const std::size_t n = s.n;
  const double* x = s.x();
  const double* y = s.y();
  const double* r = s.r.data();
  const CellGrid& g = nl.grid;
  const int T = std::max(1, threads);
  nl.start.resize(n + 1);
  nl.start[0] = 0;
  if (nl.scratch.size() != static_cast<std::size_t>(T)) nl.scratch.assign(static_cast<std::size_t>(T), {});
  std::vector<std::size_t> offset(static_cast<std::size_t>(T) + 1, 0), offset_b(static_cast<std::size_t>(T) + 1, 0);
#pragma omp parallel num_threads(T)
  {
    // Contiguous range of discs per thread (discs are stored cell by cell, so a range is a band of
    // rows); the pieces are joined in thread order below.
    const int tid = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    const std::size_t i0 = n * static_cast<std::size_t>(tid) / static_cast<std::size_t>(nt);
    const std::size_t i1 = n * static_cast<std::size_t>(tid + 1) / static_cast<std::size_t>(nt);
    NeighborList::Scratch& sc = nl.scratch[static_cast<std::size_t>(tid)];
    sc.j.clear();
    sc.shift.clear();
    sc.near_bottom.clear();
    for (std::size_t i = i0; i < i1; ++i) {
      const double xi = x[i], yi = y[i], ri = r[i];
      const int c = static_cast<int>(g.cell_of[i]);
      const int cx = c % g.nx, cy = c / g.nx;
      // Half stencil: each pair of neighbouring cells is visited from one side only.  Own cell
      // (partners with a larger index), then east, north-west, north, north-east.
      const int xe = cx + 1 == g.nx ? 0 : cx + 1;
      const int xw = cx == 0 ? g.nx - 1 : cx - 1;
      const std::int8_t she = cx + 1 == g.nx ? 1 : 0, shw = cx == 0 ? -1 : 0;
      const bool up = cy + 1 < g.ny;
      struct Cell { int c; std::int8_t sh; };
      const Cell cells[5] = {{c, 0}, {cy * g.nx + xe, she}, {up ? (cy + 1) * g.nx + xw : -1, shw},
                             {up ? (cy + 1) * g.nx + cx : -1, 0}, {up ? (cy + 1) * g.nx + xe : -1, she}};
      for (int q = 0; q < 5; ++q) {
        if (cells[q].c < 0) continue;
        const double xs = cells[q].sh * width - xi;
        const std::size_t cc = static_cast<std::size_t>(cells[q].c);
        for (std::uint32_t k = g.start[cc]; k < g.start[cc + 1]; ++k) {
          const std::uint32_t jj = g.items[k];
          if (q == 0 && jj <= i) continue;
          const double ddx = x[jj] + xs;
          const double ddy = y[jj] - yi;
          const double cut = ri + r[jj] + skin;
          if (ddx * ddx + ddy * ddy < cut * cut) {
            sc.j.push_back(jj);
            sc.shift.push_back(cells[q].sh);
          }
        }
      }
      nl.start[i + 1] = static_cast<std::uint32_t>(sc.j.size());  // local count; offset added below
      if (yi - ri < wall_y + skin) sc.near_bottom.push_back(static_cast<std::uint32_t>(i));
    }
#pragma omp barrier
#pragma omp single
    {
      for (int t = 0; t < nt; ++t) {
        offset[static_cast<std::size_t>(t) + 1] = offset[static_cast<std::size_t>(t)] + nl.scratch[static_cast<std::size_t>(t)].j.size();
        offset_b[static_cast<std::size_t>(t) + 1] = offset_b[static_cast<std::size_t>(t)] + nl.scratch[static_cast<std::size_t>(t)].near_bottom.size();
      }
      nl.j.resize(offset[static_cast<std::size_t>(nt)]);
      nl.shift.resize(offset[static_cast<std::size_t>(nt)]);
      nl.near_bottom.resize(offset_b[static_cast<std::size_t>(nt)]);
      nl.x_ref.resize(n);
      nl.y_ref.resize(n);
    }  // implicit barrier
    const std::size_t o = offset[static_cast<std::size_t>(tid)];
    for (std::size_t i = i0; i < i1; ++i) nl.start[i + 1] += static_cast<std::uint32_t>(o);
    std::copy(sc.j.begin(), sc.j.end(), nl.j.begin() + static_cast<std::ptrdiff_t>(o));
    std::copy(sc.shift.begin(), sc.shift.end(), nl.shift.begin() + static_cast<std::ptrdiff_t>(o));
    std::copy(sc.near_bottom.begin(), sc.near_bottom.end(),
              nl.near_bottom.begin() + static_cast<std::ptrdiff_t>(offset_b[static_cast<std::size_t>(tid)]));
    std::copy(x + i0, x + i1, nl.x_ref.begin() + static_cast<std::ptrdiff_t>(i0));
    std::copy(y + i0, y + i1, nl.y_ref.begin() + static_cast<std::ptrdiff_t>(i0));
  }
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
