#include "parallel/spread.hpp"

#include <H5Cpp.h>
#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <chrono>
#include <exception>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "granular/health.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::parallel {
using namespace molesim::scenarios;

namespace {

// MPI is used only if the application initialised it (app/main.cpp does so under mpirun/srun).
bool mpi_on() {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  return init && !fin;
}

// Task status, shipped with every result.
enum Status : unsigned long long { kOk = 0, kInput = 1, kOther = 2, kSkipped = 3, kBlowUp = 4 };

// What an exception becomes when it crosses ranks: its kind and its message.
Status describe(const std::exception_ptr& ep, std::string& what) {
  try {
    std::rethrow_exception(ep);
  } catch (const InputError& e) {
    what = e.what();
    return kInput;
  } catch (const granular::BlowUp& e) {  // rebuilt from its parts (the app exits 3 on it)
    what = nlohmann::json{{"t", e.t}, {"where", e.where}, {"cause", e.cause}}.dump();
    return kBlowUp;
  } catch (const std::exception& e) {
    what = e.what();
  } catch (const H5::Exception& e) {
    what = "HDF5 error: " + e.getDetailMsg();
  } catch (...) {
    what = "unknown exception";
  }
  return kOther;
}

[[noreturn]] void raise(unsigned long long status, const std::string& what) {
  if (status == kInput) throw InputError(what);
  if (status == kBlowUp) {
    const auto j = nlohmann::json::parse(what);
    throw granular::BlowUp(j.at("t").get<double>(), j.at("where").get<std::string>(), j.at("cause").get<std::string>());
  }
  throw std::runtime_error(what);
}

// Broadcast a byte string of any length from `root`: MPI-3 counts are int, so in chunks of 1 GiB.
void bcast_bytes(std::string& s, std::size_t len, int root) {
  s.resize(len);
  constexpr std::size_t chunk = std::size_t{1} << 30;
  for (std::size_t off = 0; off < len; off += chunk)
    MPI_Bcast(s.data() + off, static_cast<int>(std::min(chunk, len - off)), MPI_BYTE, root, MPI_COMM_WORLD);
}

// Wait for all ranks while sleeping: OpenMPI's blocking collectives poll at 100 % CPU, which on a
// shared machine takes a core from the ranks still running (or from other jobs) for as long as the
// slowest task (or rank 0's bed build) lasts.  A non-blocking barrier tested every 2 ms costs
// nothing measurable against runs of seconds; the data exchange after it is then short.
void sleepy_barrier() {
  MPI_Request req;
  MPI_Ibarrier(MPI_COMM_WORLD, &req);
  int done = 0;
  for (;;) {
    MPI_Test(&req, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace

void spread_barrier() {
  if (mpi_on() && spread_size() > 1) sleepy_barrier();
}

int spread_rank() {
  if (!mpi_on()) return 0;
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int spread_size() {
  if (!mpi_on()) return 1;
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

bool spread_is_root() { return spread_rank() == 0; }

namespace {
std::atomic<bool> g_replicated{false};
}  // namespace
void spread_set_replicated(bool on) { g_replicated = on; }
bool spread_replicated() { return g_replicated; }

bool spread_root_decides(const std::function<bool()>& f) {
  int yes = 0;
  if (spread_is_root()) yes = f() ? 1 : 0;
  if (mpi_on() && spread_size() > 1) MPI_Bcast(&yes, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return yes != 0;
}

std::vector<std::string> spread(std::size_t n, const std::function<std::string(std::size_t)>& task,
                                int local_workers) {
  const bool mpi = mpi_on();
  const int size = spread_size(), rank = spread_rank();
  if (g_replicated && mpi && size > 1) {  // every task on every rank, serially (the serial loop's semantics)
    std::vector<std::string> out(n);
    spread_on_every_rank([&] {
      for (std::size_t i = 0; i < n; ++i) out[i] = task(i);
    });
    return out;
  }
  std::vector<std::string> data(n);  // result bytes, or the error message of a failed task
  std::vector<unsigned long long> status(n, kOk);
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::size_t> mine;  // static round robin: the assignment depends only on (n, size)
  for (std::size_t i = static_cast<std::size_t>(rank); i < n; i += static_cast<std::size_t>(size)) mine.push_back(i);

  // After a failure the rank's not-yet-started tasks are skipped.  Tasks start in increasing index
  // (in order, or claimed one by one by the dynamic schedule), so every task below a failed one has
  // run: the lowest failing index is the serial loop's first failure.
  std::atomic<bool> failed{false};
  auto run_one = [&](std::size_t i) {
    if (failed.load()) {
      status[i] = kSkipped;
      return;
    }
    try {
      data[i] = task(i);
    } catch (...) {
      errors[i] = std::current_exception();
      status[i] = describe(errors[i], data[i]);
      failed.store(true);
    }
  };
  const long m = static_cast<long>(mine.size());
  if (local_workers > 1 && m > 1) {
    // Each worker owns whole tasks and writes only its own slots; exceptions never leave the region.
#pragma omp parallel for num_threads(std::min<long>(local_workers, m)) schedule(dynamic, 1)
    for (long k = 0; k < m; ++k) run_one(mine[static_cast<std::size_t>(k)]);
  } else {
    for (long k = 0; k < m; ++k) run_one(mine[static_cast<std::size_t>(k)]);
  }

  if (mpi && size > 1) {
    sleepy_barrier();
    // Every result goes from its owner to all ranks: header (length, status), then the bytes.
    for (std::size_t i = 0; i < n; ++i) {
      const int owner = static_cast<int>(i % static_cast<std::size_t>(size));
      unsigned long long hdr[2] = {data[i].size(), status[i]};
      MPI_Bcast(hdr, 2, MPI_UNSIGNED_LONG_LONG, owner, MPI_COMM_WORLD);
      status[i] = hdr[1];
      bcast_bytes(data[i], static_cast<std::size_t>(hdr[0]), owner);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (status[i] == kOk || status[i] == kSkipped) continue;
    if (errors[i]) std::rethrow_exception(errors[i]);  // this rank's own: keep the original type
    raise(status[i], data[i]);
  }
  return data;
}

void spread_on_every_rank(const std::function<void()>& f) {
  std::exception_ptr ep;
  try {
    f();
  } catch (...) {
    ep = std::current_exception();
  }
  if (!mpi_on() || spread_size() == 1) {
    if (ep) std::rethrow_exception(ep);
    return;
  }
  const int size = spread_size(), rank = spread_rank();
  int mine = ep ? rank : size, first = size;
  sleepy_barrier();
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (first == size) return;
  std::string what;
  unsigned long long hdr[2] = {0, kOk};
  if (rank == first) {
    hdr[1] = describe(ep, what);
    hdr[0] = what.size();
  }
  MPI_Bcast(hdr, 2, MPI_UNSIGNED_LONG_LONG, first, MPI_COMM_WORLD);
  bcast_bytes(what, static_cast<std::size_t>(hdr[0]), first);
  if (rank == first) std::rethrow_exception(ep);
  raise(hdr[1], what);
}

}  // namespace molesim::parallel
