#pragma once
// The benchmark workload (issue 5): the paper's bed (bidisperse discs, Eq. 3/4, periodic sides,
// absorbing bottom) with a disc projectile impact (r = 22.3 mm, 32.2 g, 3.6 m/s: the case of the peer
// measurements in ../shared/reference/peers.md), velocity Verlet at 2e-5 s (RK4 at 3e-5 s).
// Only the stepping loop is timed; the bed comes from the cache when it exists.
#include <cstddef>
#include <string>
#include <vector>

#include "scenarios/progress.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

struct BenchResult {
  std::size_t particles = 0;
  long steps = 0;
  int threads = 0;
  double dt = 0.0;
  double particle_steps_per_s = 0.0;
  double force_evaluations_per_s = 0.0;  // disc force evaluations per second (4 per RK4 step)
  long rebuilds = 0;
  double wall_s = 0.0;
  bool bed_from_cache = false;
};

// The bench's scenario: defaults + the bench's own settings + `sets` ("key=value", applied last; e.g.
// bed.file, or material.damping=always and bed.bottom=standard for bench/compare_lammps).  The
// projectile is placed as the impact runner places it (penetrator.x, .gap, .speed).
Scenario bench_scenario(long particles, const std::string& integrator, int threads,
                        const std::vector<std::string>& sets = {});

BenchResult run_bench(long particles, long steps, int threads, const std::string& integrator, bool verbose,
                      const std::vector<std::string>& sets = {}, const Progress& progress = {});

}  // namespace molesim::scenarios
