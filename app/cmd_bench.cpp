// `molesim bench`: DEM throughput on the paper's bed.
#include "app/app.hpp"

#include <H5Cpp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "io/h5.hpp"
#include "io/results_h5.hpp"
#include "parallel/spread.hpp"
#include "runs/bench.hpp"

namespace molesim::app {

using namespace molesim::io;
using namespace molesim::runs;
using namespace molesim::parallel;

// molesim bench: the measured workload of issue 5 - the paper's bed (bidisperse discs, Eq. 3/4, periodic
// sides, absorbing bottom) with a disc projectile impact (r = 22.3 mm, 32.2 g, 3.6 m/s, as the peer
// measurements in ../shared/reference/peers.md), velocity Verlet at 2e-5 s.  Only the stepping loop is timed.

int cmd_bench(const BenchOpts& b) {
  if (!spread_is_root()) return 0;  // a throughput measurement of one process: rank 0 only
  prepare_out(b.out);
  BenchOptions o = b.run;
  o.verbose = !b.quiet;
  const ProgressHandle prog = progress_fn(b.quiet, "step");
  const BenchResult r = run_bench(o, prog.fn);
  prog.finish();
  struct rusage ru {};
  ::getrusage(RUSAGE_SELF, &ru);
  // The first eight keys are the contract read by bench/compare_lammps; the rest are diagnostics.
  json s = {{"command", "bench"}, {"particles", r.particles}, {"steps", r.steps}, {"threads", r.threads},
            {"integrator", o.integrator}, {"dt_s", r.dt}, {"particle_steps_per_s", r.particle_steps_per_s},
            {"force_evaluations_per_s", r.force_evaluations_per_s}, {"neighbour_rebuilds", r.rebuilds},
            {"peak_rss_bytes", static_cast<long>(ru.ru_maxrss) * 1024L}, {"wall_s", r.wall_s},
            {"cpu_s", r.cpu_s}, {"particle_steps_per_cpu_s", static_cast<double>(r.particles) * r.steps / r.cpu_s},
            {"pairs_per_disc", r.pairs_per_disc}, {"width_m", r.width}, {"tile", o.tile},
            {"time_split_s", {{"neighbour", r.t_neighbour}, {"pair_forces", r.t_pairs}, {"walls_bodies", r.t_walls_bodies},
                              {"integration", r.t_integration}}},
            {"bed_from_cache", r.bed_from_cache}};
  h5::write_text_atomic(b.out + "/summary.json", s.dump(2) + "\n");
  if (!b.quiet)
    std::printf("%zu discs x %ld steps (%s, %d threads): %.3g particle-steps/s, %.1f s wall, %.1f s cpu, %ld rebuilds\n",
                r.particles, r.steps, o.integrator.c_str(), r.threads, r.particle_steps_per_s, r.wall_s, r.cpu_s,
                r.rebuilds);
  return 0;
}

}  // namespace molesim::app
