#pragma once
// The benchmark workload (issue 5): the paper's bed (bidisperse discs, Eq. 3/4, periodic sides,
// absorbing bottom) with a disc projectile impact (r = 22.3 mm, 32.2 g, 3.6 m/s: the case of the peer
// measurements in ../shared/reference/peers.md), velocity Verlet at 2e-5 s (RK4 at 3e-5 s).
// Only the stepping loop is timed; the bed comes from the cache when it exists.
//
// Big beds for the scaling curve (tile > 1): depositing and relaxing 200,000 discs one by one takes
// far longer than the benchmark itself, so the relaxed (cached) bed of `particles` discs is copied
// `tile` times side by side.  Because the bed is periodic in x, the copies join seamlessly: the tiled
// bed is an exactly relaxed periodic bed of tile*width (same depth, same packing, same contacts).
#include <cstddef>
#include <string>
#include <vector>

#include "runs/progress.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::runs {

struct BenchOptions {
  long particles = 15000;          // discs of the (unit) bed
  long steps = 5000;
  int threads = 0;                 // 0 = all
  std::string integrator = "verlet";
  int tile = 1;                    // copies of the unit bed side by side (periodic in x)
  std::vector<std::string> sets;   // scenario overrides (key=value), e.g. bed.skin, bed.width, bed.file
  bool verbose = false;
};

struct BenchResult {
  std::size_t particles = 0;
  long steps = 0;
  int threads = 0;
  double dt = 0.0;
  double particle_steps_per_s = 0.0;
  double force_evaluations_per_s = 0.0;  // disc force evaluations per second (4 per RK4 step)
  long rebuilds = 0;
  double wall_s = 0.0;
  double cpu_s = 0.0;                    // process CPU time of the timed loop (all threads)
  double pairs_per_disc = 0.0;           // Verlet-list entries per disc at the end
  double width = 0.0;                    // m, of the (tiled) bed
  bool bed_from_cache = false;
  double t_neighbour = 0.0, t_pairs = 0.0, t_walls_bodies = 0.0, t_integration = 0.0;  // s, wall-clock split
};

// The bench's scenario: defaults + the bench's own settings + `sets` ("key=value", applied last; e.g.
// bed.file, or material.damping=always and bed.bottom=standard for bench/compare_lammps).  The
// projectile is placed as the impact runner places it (penetrator.x, .gap, .speed).
scenarios::Scenario bench_scenario(long particles, const std::string& integrator, int threads,
                        const std::vector<std::string>& sets = {});

BenchResult run_bench(const BenchOptions& o, const Progress& progress = {});

}  // namespace molesim::runs
