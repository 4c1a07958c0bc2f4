#pragma once
// Spreading independent runs (the tips of a tip study, the per-tip hammer runs, a diagnosis's
// candidate refits) over MPI ranks and, inside a rank, over OpenMP workers.  One run stays on one
// rank and on one thread count, so every result is bit-for-bit the result of the serial run with the
// same run.threads (see docs/parallel.md).  MPI is used only when app/main.cpp initialised it (the
// process was started by mpirun/srun); otherwise everything here runs the tasks in this process.
//
// Results travel as byte strings: the caller serialises (io/codec.hpp for the run results).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace molesim::parallel {

// Collective: every rank calls it with the same n.  task(i) runs on exactly one rank (static
// round-robin i % size, deterministic); with local_workers > 1, the tasks of one rank run
// concurrently on that many OpenMP threads (each task must then run its simulation with 1 thread).
// Returns all n results, in order, on EVERY rank.  Without MPI (or 1 rank) it simply runs them.
// An exception in a task is re-thrown on every rank (as scenarios::InputError if it was one) - never a hang.
// (A granular::BlowUp is re-thrown as a BlowUp too; anything else as std::runtime_error(what).)
// When several tasks fail, the one with the lowest index is reported (the one a serial loop meets
// first); after its first failure a rank skips its remaining tasks.
std::vector<std::string> spread(std::size_t n, const std::function<std::string(std::size_t)>& task,
                                int local_workers = 1);
// Replicated mode (one run spans all ranks: the LAMMPS engine's domain decomposition, docs/parallel.md):
// from the call on, spread() runs EVERY task on EVERY rank, in order, one at a time (local_workers is
// ignored), and each rank keeps its own results, which are the same on all ranks; a task's error is
// agreed as in spread_on_every_rank.  Off by default.
void spread_set_replicated(bool on);
bool spread_replicated();

// Collective: rank 0 evaluates f, every rank returns its answer (e.g. "is the bed in the cache?", so
// that all ranks take the same branch whatever their view of the file system).
bool spread_root_decides(const std::function<bool()>& f);

int spread_rank();      // 0 without MPI
int spread_size();      // 1 without MPI
bool spread_is_root();  // rank 0: the only rank that prints and writes files

// Collective: wait for all ranks, sleeping (not polling a core) while waiting.
void spread_barrier();

// Collective: every rank runs f (e.g. loading and validating the scenario).  If it throws on any
// rank, every rank throws the error of the lowest failing rank, so no rank is left waiting in a
// later collective.
void spread_on_every_rank(const std::function<void()>& f);

// Convenience over spread() for result objects: run(i) -> R on its rank, shipped with enc/dec
// (exact round trip required), all n results on every rank.  Without MPI nothing is serialised.
template <class R, class Run, class Enc, class Dec>
std::vector<R> spread_map(std::size_t n, Run run, Enc enc, Dec dec, int local_workers = 1) {
  std::vector<R> out(n);
  const bool ship = spread_size() > 1 && !spread_replicated();  // replicated: every rank ran every run
  auto bytes = spread(
      n,
      [&](std::size_t i) {
        R r = run(i);
        if (ship) return enc(r);
        out[i] = std::move(r);
        return std::string();
      },
      local_workers);
  // Under MPI every result, also this rank's own, is rebuilt from its bytes: one code path for all.
  if (ship)
    for (std::size_t i = 0; i < n; ++i) out[i] = dec(bytes[i]);
  return out;
}

}  // namespace molesim::parallel
