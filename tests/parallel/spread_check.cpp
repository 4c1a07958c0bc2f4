// parallel/spread.hpp on however many ranks it is started with (ctest runs it plain and under
// `mpirun -np 2`): the static round-robin assignment, results in order on every rank, local OpenMP
// workers, errors re-thrown on every rank with their type (never a hang: ctest's timeout), and the
// exact CBOR round trip of the results shipped between ranks (io/codec.hpp).
// A plain program, not Catch2: it must call MPI_Init itself, like app/main.cpp.
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#include "io/codec.hpp"
#include "scenarios/scenario.hpp"
#include "parallel/spread.hpp"

using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::parallel;

namespace {
int failures = 0;
void check(bool ok, const std::string& what) {
  if (!ok) {
    ++failures;
    std::fprintf(stderr, "rank %d: FAILED: %s\n", spread_rank(), what.c_str());
  }
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

int main(int argc, char** argv) {
  const bool mpi = std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
  if (mpi) {
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  }
  const int size = spread_size(), rank = spread_rank();
  check(spread_is_root() == (rank == 0), "spread_is_root");

  // 1. round robin and order: task i runs on rank i % size, every rank gets all results
  for (int workers : {1, 2}) {
    const std::size_t n = 7;
    const auto res = spread(n, [&](std::size_t i) { return std::to_string(i) + "@" + std::to_string(spread_rank()); }, workers);
    check(res.size() == n, "n results");
    for (std::size_t i = 0; i < n; ++i)
      check(res[i] == std::to_string(i) + "@" + std::to_string(i % static_cast<std::size_t>(size)),
            "result " + std::to_string(i) + " = '" + res[i] + "' (workers " + std::to_string(workers) + ")");
  }
  // local workers run a rank's tasks at the same time: 2 tasks of 300 ms each per rank take about
  // 300 ms with 2 workers, 600 ms one after the other (sleeps: independent of the machine's load)
  {
    const auto t0 = std::chrono::steady_clock::now();
    spread(2 * static_cast<std::size_t>(size), [](std::size_t) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      return std::string();
    }, 2);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    check(s < 0.5, "2 local workers: 2 tasks of 0.3 s took " + std::to_string(s) + " s");
  }
  check(spread(0, [](std::size_t) { return std::string("x"); }).empty(), "n = 0");
  check(spread(1, [](std::size_t) { return std::string("only"); }) == std::vector<std::string>{"only"}, "n < size");
  // binary bytes (zeros) and a few MB travel unchanged
  {
    const auto res = spread(3, [](std::size_t i) { return std::string(3u << 20, static_cast<char>(i)); });
    for (std::size_t i = 0; i < 3; ++i) check(res[i] == std::string(3u << 20, static_cast<char>(i)), "large payload");
  }

  // 2. errors: task 3 (rank 1 of 2) throws an InputError, task 4 a runtime_error; every rank must
  // get the lowest-index one, as InputError
  for (int workers : {1, 2}) {
    std::string got;
    try {
      spread(6, [](std::size_t i) -> std::string {
        if (i == 3) throw InputError("bad input in task 3");
        if (i == 4) throw std::runtime_error("failure in task 4");
        return "ok";
      }, workers);
      got = "no exception";
    } catch (const InputError& e) {
      got = std::string("InputError: ") + e.what();
    } catch (const std::exception& e) {
      got = std::string("other: ") + e.what();
    }
    check(got == "InputError: bad input in task 3", "error propagation (workers " + std::to_string(workers) + "): " + got);
  }
  // an error on the last rank only, in spread_on_every_rank
  {
    std::string got;
    try {
      spread_on_every_rank([&] {
        if (rank == size - 1) throw std::runtime_error("rank-local failure");
      });
      got = "no exception";
    } catch (const InputError&) {
      got = "InputError";
    } catch (const std::exception& e) {
      got = e.what();
    }
    check(got == "rank-local failure", "spread_on_every_rank: " + got);
  }

  // 3. the result codec is exact, NaN, -0 and subnormals included
  {
    ImpactResult r;
    r.name = "cone60";
    r.angle_deg = std::nan("");
    r.tip_length = -0.0;
    r.t = {0.0, 1e-310, 0.1, 1.0 / 3.0, std::numeric_limits<double>::max()};
    r.steps = 1234567890123L;
    r.stopped = true;
    r.snapshots.resize(2);
    r.snapshots[1].id = {5, -7};
    r.snapshots[1].x = {0.25, std::nextafter(0.25, 1.0)};
    const ImpactResult d = codec::decode_impact(codec::encode(r));
    check(d.name == r.name && std::isnan(d.angle_deg) && std::signbit(d.tip_length), "codec: name, NaN, -0");
    bool exact = d.t.size() == r.t.size();
    for (std::size_t k = 0; exact && k < r.t.size(); ++k) exact = same_bits(d.t[k], r.t[k]);
    check(exact, "codec: doubles bit for bit");
    check(d.steps == r.steps && d.stopped && d.snapshots.size() == 2 && d.snapshots[1].id == r.snapshots[1].id &&
              same_bits(d.snapshots[1].x[1], r.snapshots[1].x[1]),
          "codec: integers, flags, snapshots");
    HammerResult h;
    h.strokes.resize(3);
    h.strokes[2].closure_J = 1e-17;
    h.f_drive = {-2.5, 3.0e8};
    const HammerResult hd = codec::decode_hammer(codec::encode(h));
    check(hd.strokes.size() == 3 && same_bits(hd.strokes[2].closure_J, 1e-17) && hd.f_drive == h.f_drive, "codec: hammer");
  }

  if (rank == 0) std::printf("spread_check: %d rank(s), %s\n", size, failures ? "FAILED" : "all checks passed");
  if (mpi) {
    int all = 0;
    MPI_Allreduce(&failures, &all, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    failures = all;
    MPI_Finalize();
  }
  return failures ? 1 : 0;
}
