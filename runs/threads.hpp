#pragma once
// The thread policy of the runners: what run.threads = 0 means, and how the independent runs of a
// study share the cores.
#include <cstddef>

#include "scenarios/scenario.hpp"

namespace molesim::runs {

int threads(const scenarios::Scenario& sc);
// Studies of independent runs (run.concurrent_runs): how many run side by side in this process
// (1 when off or when there is a single run), and the scenario of one such run (run.threads = 1 when
// on: each run on one thread, whatever the number of cores, so its result does not depend on it).
// Why side by side: two runs on one thread each keep both cores busy with no synchronisation; one
// run on two threads waits at every step's barriers (docs/performance.md).
int concurrent_workers(const scenarios::Scenario& sc, std::size_t runs);
scenarios::Scenario study_run(const scenarios::Scenario& sc);
// The thread count run.threads = 0 stands for (a resumed run keeps its original count).
void set_default_threads(int n);

}  // namespace molesim::runs
