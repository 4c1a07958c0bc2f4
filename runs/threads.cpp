#include "runs/threads.hpp"

#include <omp.h>

#include <algorithm>

#include "coupling/lammps_bed.hpp"

namespace molesim::runs {
using namespace molesim::scenarios;

void set_default_threads(int n) {
  if (n > 0) omp_set_num_threads(n);
}

int threads(const Scenario& sc) {
  const long t = sc.i("run.threads");
  return t > 0 ? static_cast<int>(t) : omp_get_max_threads();
}

int concurrent_workers(const Scenario& sc, std::size_t runs) {
  // one bed over all ranks (the LAMMPS engine's domains): its runs go one after another, each on all ranks
  if (!sc.b("run.concurrent_runs") || runs < 2 || coupling::lammps_domains()) return 1;
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads(sc)), runs));
}

Scenario study_run(const Scenario& sc) {
  Scenario one = sc;
  if (sc.b("run.concurrent_runs")) one.set("run.threads=1");
  return one;
}

}  // namespace molesim::runs
