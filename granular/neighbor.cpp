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

void build_grid(CellGrid& g, const BedState& s, double width, double cell, int threads) {
  const std::size_t n = s.n;
  const double* y = s.y();
  double ymin = n > 0 ? y[0] : 0.0, ymax = ymin;
  // the two per-disc passes (extent, cell of each disc) in parallel: serial, they were the largest
  // serial part of a rebuild on 2 threads; the counting sort itself stays serial (one add per disc)
#pragma omp parallel for num_threads(threads) schedule(static) reduction(min : ymin) reduction(max : ymax)
  for (std::size_t i = 0; i < n; ++i) {
    ymin = std::min(ymin, y[i]);
    ymax = std::max(ymax, y[i]);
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
  bool sorted = true;
  std::uint32_t* cell_of = g.cell_of.data();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (std::size_t i = 0; i < n; ++i) cell_of[i] = static_cast<std::uint32_t>(g.cell_y(y[i]) * g.nx + g.cell_x(x[i]));
  std::uint32_t prev = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = cell_of[i];
    sorted = sorted && c >= prev;
    prev = c;
    ++g.start[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) g.start[c + 1] += g.start[c];
  if (sorted) {
    for (std::size_t i = 0; i < n; ++i) g.items[i] = static_cast<std::uint32_t>(i);
  } else {
    std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) g.items[fill[g.cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  g.sorted = sorted;
}

std::vector<std::uint32_t> cell_order(const CellGrid& g) { return g.items; }

void sort_by_cell(CellGrid& g, BedState& s, int threads, PermuteScratch* scratch) {
  if (g.sorted) return;
  permute_discs(s, g.items, threads, scratch);
  // the cells of the sorted discs: non-decreasing, cell c holding indices [start[c], start[c+1])
  const std::size_t ncell = g.start.size() - 1;
  std::uint32_t* cell_of = g.cell_of.data();
  std::uint32_t* items = g.items.data();
  const std::uint32_t* cs = g.start.data();
  const std::size_t m = g.items.size();
#pragma omp parallel num_threads(std::max(1, threads))
  {
#pragma omp for schedule(static) nowait
    for (std::size_t c = 0; c < ncell; ++c)
      for (std::uint32_t k = cs[c]; k < cs[c + 1]; ++k) cell_of[k] = static_cast<std::uint32_t>(c);
#pragma omp for schedule(static) nowait
    for (std::size_t k = 0; k < m; ++k) items[k] = static_cast<std::uint32_t>(k);
  }
  g.sorted = true;
}

void build_pairs(NeighborList& nl, const BedState& s, double width, double skin, double wall_y, int threads) {
  const std::size_t n = s.n;
  const double* x = s.x();
  const double* y = s.y();
  const double* r = s.r.data();
  const CellGrid& g = nl.grid;
  // Cell ranges are ranges of positions in g.items; when the discs are sorted by cell (the
  // Simulation sorts at every build) items[p] = p and the indirection reads a sequential array.
  // pos[i]: position of disc i in items (only needed when unsorted).
  std::vector<std::uint32_t> pos;
  if (!g.sorted) {
    pos.resize(n);
    for (std::size_t p = 0; p < n; ++p) pos[g.items[p]] = static_cast<std::uint32_t>(p);
  }
  const std::uint32_t* items = g.items.data();
  const std::uint32_t* cs = g.start.data();
  const int nx = g.nx;
  const int T = std::max(1, threads);
  nl.start.resize(n + 1);
  nl.start[0] = 0;
  if (nl.scratch.size() != static_cast<std::size_t>(T)) nl.scratch.assign(static_cast<std::size_t>(T), {});
  std::vector<std::size_t> offset(static_cast<std::size_t>(T) + 1, 0), offset_b(static_cast<std::size_t>(T) + 1, 0);
  std::vector<std::size_t> count(static_cast<std::size_t>(T), 0);
#pragma omp parallel num_threads(T)
  {
    // Contiguous range of discs per thread (discs are stored cell by cell, so a range is a band of
    // rows); the pieces are joined in thread order below.
    const int tid = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    const std::size_t i0 = n * static_cast<std::size_t>(tid) / static_cast<std::size_t>(nt);
    const std::size_t i1 = n * static_cast<std::size_t>(tid + 1) / static_cast<std::size_t>(nt);
    NeighborList::Scratch& sc = nl.scratch[static_cast<std::size_t>(tid)];
    sc.near_bottom.clear();
    std::size_t cnt = 0;
    for (std::size_t i = i0; i < i1; ++i) {
      const double xi = x[i], yi = y[i], ri = r[i];
      const int c = static_cast<int>(g.cell_of[i]);
      const int cx = c % nx, cy = c / nx;
      // Half stencil over index ranges (discs sorted by cell make every cell, and every run of
      // cells within a row, a contiguous range of indices): the rest of the own cell and the east
      // cell, then the three cells of the row above; split where the row wraps around the period.
      struct Range { std::uint32_t lo, hi; std::int8_t sh; };
      Range rg[4];
      int nr = 0;
      const int row = cy * nx;
      const std::uint32_t after = (pos.empty() ? static_cast<std::uint32_t>(i) : pos[i]) + 1;
      if (cx + 1 < nx) {
        rg[nr++] = {after, cs[c + 2], 0};
      } else {
        rg[nr++] = {after, cs[c + 1], 0};
        rg[nr++] = {cs[row], cs[row + 1], 1};
      }
      if (cy + 1 < g.ny) {
        const int up = c + nx, urow = row + nx;
        if (cx == 0) {
          rg[nr++] = {cs[up], cs[up + 2], 0};
          rg[nr++] = {cs[urow + nx - 1], cs[urow + nx], -1};
        } else if (cx + 1 == nx) {
          rg[nr++] = {cs[up - 1], cs[up + 1], 0};
          rg[nr++] = {cs[urow], cs[urow + 1], 1};
        } else {
          rg[nr++] = {cs[up - 1], cs[up + 2], 0};
        }
      }
      for (int q = 0; q < nr; ++q) {
        const Range& R = rg[q];
        if (R.hi <= R.lo) continue;
        if (sc.j.size() < cnt + (R.hi - R.lo)) {
          sc.j.resize(2 * (cnt + (R.hi - R.lo)) + 64);
          sc.shift.resize(sc.j.size());
        }
        std::uint32_t* oj = sc.j.data();
        std::int8_t* os = sc.shift.data();
        const double xs = R.sh * width - xi;
        // Branch-free append: write every candidate, advance only for those within the cut-off.
        for (std::uint32_t p = R.lo; p < R.hi; ++p) {
          const std::uint32_t jj = items[p];
          const double ddx = x[jj] + xs;
          const double ddy = y[jj] - yi;
          const double cut = ri + r[jj] + skin;
          oj[cnt] = jj;
          os[cnt] = R.sh;
          cnt += (ddx * ddx + ddy * ddy < cut * cut) ? 1 : 0;
        }
      }
      nl.start[i + 1] = static_cast<std::uint32_t>(cnt);  // local count; offset added below
      if (yi - ri < wall_y + skin) sc.near_bottom.push_back(static_cast<std::uint32_t>(i));
    }
    count[static_cast<std::size_t>(tid)] = cnt;
#pragma omp barrier
#pragma omp single
    {
      for (int t = 0; t < nt; ++t) {
        offset[static_cast<std::size_t>(t) + 1] = offset[static_cast<std::size_t>(t)] + count[static_cast<std::size_t>(t)];
        offset_b[static_cast<std::size_t>(t) + 1] = offset_b[static_cast<std::size_t>(t)] + nl.scratch[static_cast<std::size_t>(t)].near_bottom.size();
      }
      nl.j.resize(offset[static_cast<std::size_t>(nt)]);
      nl.i.resize(offset[static_cast<std::size_t>(nt)]);
      nl.shift.resize(offset[static_cast<std::size_t>(nt)]);
      nl.near_bottom.resize(offset_b[static_cast<std::size_t>(nt)]);
      nl.x_ref.resize(n);
      nl.y_ref.resize(n);
    }  // implicit barrier
    const std::size_t o = offset[static_cast<std::size_t>(tid)];
    for (std::size_t i = i0; i < i1; ++i) nl.start[i + 1] += static_cast<std::uint32_t>(o);
    // first partner of each pair, for the flat force loop (start[i0] == o: this thread's own entries)
    for (std::size_t i = i0; i < i1; ++i)
      std::fill(nl.i.begin() + nl.start[i], nl.i.begin() + nl.start[i + 1], static_cast<std::uint32_t>(i));
    std::copy(sc.j.begin(), sc.j.begin() + static_cast<std::ptrdiff_t>(cnt), nl.j.begin() + static_cast<std::ptrdiff_t>(o));
    std::copy(sc.shift.begin(), sc.shift.begin() + static_cast<std::ptrdiff_t>(cnt), nl.shift.begin() + static_cast<std::ptrdiff_t>(o));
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
// Gather v[offset + perm[k]] into a scratch vector kept between calls (no allocation, no zeroing),
// then copy back: the arrays keep their storage, so pointers into the state stay valid.
template <class T>
void permute(std::vector<T>& v, const std::vector<std::uint32_t>& perm, int threads, std::vector<T>& tmp,
             std::size_t offset = 0) {
  const std::size_t m = perm.size();
  if (tmp.size() < m) tmp.resize(m);
  T* t = tmp.data();
  T* src = v.data() + offset;
  const std::uint32_t* p = perm.data();
#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < m; ++k) t[k] = src[p[k]];
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < m; ++k) src[k] = t[k];
  }
}
}  // namespace

void permute_discs(BedState& s, const std::vector<std::uint32_t>& perm, int threads, PermuteScratch* scratch) {
  threads = std::max(1, threads);
  PermuteScratch local;
  PermuteScratch& sc = scratch ? *scratch : local;
  for (std::size_t blk = 0; blk < 6; ++blk) permute(s.q, perm, threads, sc.d, blk * s.n);
  permute(s.r, perm, threads, sc.d);
  permute(s.m, perm, threads, sc.d);
  permute(s.inv_m, perm, threads, sc.d);
  permute(s.inv_I, perm, threads, sc.d);
  permute(s.wall_preload, perm, threads, sc.d);
  permute(s.id, perm, threads, sc.u);
  permute(s.species, perm, threads, sc.b);
}

}  // namespace molesim::granular
