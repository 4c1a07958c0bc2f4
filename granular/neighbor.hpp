#pragma once
// O(N) neighbour search: a cell grid (cell side >= largest contact distance + skin) feeds a Verlet
// list of candidate pairs within r_i + r_j + skin.  The list is valid while no disc has moved more
// than skin/2 since it was built (then no pair can have closed the skin gap).  Periodic in x: each
// pair stores the image shift (-1, 0, +1 box widths) chosen when the list was built; positions are
// wrapped into [0, width) only at rebuilds, so the shift stays consistent between them.
//
// Performance notes (docs/performance.md): the impact makes the list expire every few steps, so
// the build is on the hot path.  The discs are re-ordered cell by cell at every build (cheap, and it
// keeps neighbours close in memory for the force loop), so that every cell and every run of cells in
// a row is a contiguous index range; the build visits each pair of cells once (a half stencil: own
// cell, east, and the three cells of the row above) and runs over contiguous ranges of discs in
// parallel; the per-thread pieces are joined in thread order, so the list is identical for any
// thread count.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "granular/state.hpp"

namespace molesim::granular {

struct CellGrid {
  double y0 = 0.0, cell_w = 1.0, cell_h = 1.0;
  int nx = 0, ny = 0;
  std::vector<std::uint32_t> start;  // nx*ny + 1, CSR into items
  std::vector<std::uint32_t> items;  // disc indices, cell by cell (row-major: cy*nx + cx)
  std::vector<std::uint32_t> cell_of;  // cell of each disc at the last build
  bool sorted = false;                 // discs are stored cell by cell (items[k] == k)
  int cell_x(double x) const;
  int cell_y(double y) const;
};

struct PermuteScratch {  // work arrays of permute_discs, kept between calls
  std::vector<double> d;
  std::vector<std::uint32_t> u;
  std::vector<std::uint8_t> b;
};

struct NeighborList {
  std::vector<std::uint32_t> start;  // n + 1, CSR: neighbours of i are j[start[i] .. start[i+1])
  std::vector<std::uint32_t> j;      // partner index (each pair once: a half list; j may be < i)
  std::vector<std::uint32_t> i;      // the disc whose list holds entry k (i[k] = i for start[i] <= k < start[i+1])
  std::vector<std::int8_t> shift;    // x image of j: x_j + shift*width
  std::vector<std::uint32_t> near_bottom;  // discs that may touch the bottom wall
  std::vector<double> x_ref, y_ref;  // positions at build
  CellGrid grid;
  std::size_t builds = 0;
  struct Scratch {  // per-thread pieces of a build, kept to avoid re-allocation
    std::vector<std::uint32_t> j, near_bottom;
    std::vector<std::int8_t> shift;
  };
  std::vector<Scratch> scratch;
  PermuteScratch permute_scratch;
};

// Bin discs into a grid covering their current y range; cells at least `cell` wide and high.
void build_grid(CellGrid& g, const BedState& s, double width, double cell, int threads = 1);
// Permutation that orders discs cell by cell (for cache locality of the force loop).
std::vector<std::uint32_t> cell_order(const CellGrid& g);
// Re-order the discs cell by cell (permute_discs with the grid's order; the grid stays valid).
void sort_by_cell(CellGrid& g, BedState& s, int threads = 1, PermuteScratch* scratch = nullptr);
// Build the half list from the grid (the grid must be current; fastest when sorted: sort_by_cell).
void build_pairs(NeighborList& nl, const BedState& s, double width, double skin, double wall_y, int threads = 1);
// Largest displacement of any disc since the last build.
double max_displacement(const NeighborList& nl, const BedState& s);

// Apply a permutation to every per-disc array of the state (new index k holds old disc perm[k]).
void permute_discs(BedState& s, const std::vector<std::uint32_t>& perm, int threads = 1,
                   PermuteScratch* scratch = nullptr);

}  // namespace molesim::granular
