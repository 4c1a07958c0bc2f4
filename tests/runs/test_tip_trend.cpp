// The tip study's headline trend (paper Sec. 4, Figs. 9-10) on a small, fast bed: sharper cones go
// deeper.  Three cones (120, 60, 30 deg) impact copies of ONE relaxed bed (runs/tips.hpp).
#include <catch2/catch.hpp>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "scenarios/scenario.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"
#include "runs/tips.hpp"

using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::runs;

namespace {

// 10 cm wide, 5000 discs (~11 cm deep: the 30 deg cone's point must stay well clear of the bottom),
// absorbing bottom, 20 g tips 20 mm wide at 3.6 m/s (tip_study.toml's penetrator), velocity Verlet.
const char* kTips = R"(
[run]
dt = 2e-5
integrator = "verlet"
duration = 0.3          # the 30 deg cone is still sinking at 0.15 s
snapshots = 0
threads = 2
plot = false

[bed]
width = 0.1
particles = 5000
bottom = "absorbing"
relax_max_time = 1.0
cache = false

[material]
k = 1.5e3

[penetrator]
mass = 0.02
mass_mode = "slice"     # 20 g in the slice (a 60 deg tip_study.toml tip), no 3D mapping
speed = 3.6

[tips]
angles_deg = [120, 60, 30]
ogive = false
wall_contrast = false
)";

}  // namespace

TEST_CASE("tip study: depth increases as the cone angle decreases (small bed)", "[granular][tips]") {
  const Scenario sc = Scenario::from_string(kTips, {}, "test_tip_trend");
  const auto t0 = std::chrono::steady_clock::now();
  const auto bed = make_bed(sc);
  std::printf("[bed] %zu discs, surface %.4f m, %.1f s wall\n", bed.n, bed.surface_y,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  const TipsResult res = run_tips(sc, bed);
  REQUIRE(res.tips.size() == 3);
  for (const auto& r : res.tips)
    std::printf("[%s] tip length %.4f m, final depth (base) %.5f m, final tip depth %.5f m, max depth %.5f m, point depth (window mean) %.5f m, "
                "stopped %d at %.4f s, passed through %d, %ld steps, %.1f s wall\n",
                r.name.c_str(), r.tip_length, r.final_depth, r.tip_depth.back(), r.max_depth, r.final_depth + r.tip_length, int(r.stopped),
                r.stop_time, int(r.passed_through), r.steps, r.wall_s);
  // The base depths of the three cones come out in the REVERSE order (measured 32.3, 26.9, 16.7 mm
  // for 120, 60, 30 deg): a long sharp tip carries its base less deep although its point goes deeper,
  // so the trend is checked on the depth of the point, final_depth + tip_length (the mean over the
  // last run.stop_window, like final_depth).  Measured: 38.1, 44.2, 54.1 mm.
  // Each sharper cone must go deeper by more than one mean grain diameter (1.5 mm): depths are only
  // resolved to about a grain (the point rests on individual discs).
  const double grain = sc.f("bed.small_radius") + sc.f("bed.large_radius");
  double prev = -1.0;
  for (const auto& r : res.tips) {  // tips.angles_deg order: 120, 60, 30
    const double point = r.final_depth + r.tip_length;
    INFO(r.name << ": point depth " << point << " m, previous " << prev << " m");
    CHECK(!r.passed_through);
    if (prev >= 0.0) CHECK(point > prev + grain);
    prev = point;
  }
  // The runs must have settled: the point's last sample is within a grain of its mean over the final
  // window (measured 0.6, 0.6, 1.1 mm).
  for (const auto& r : res.tips) {
    INFO(r.name << ": last tip depth " << r.tip_depth.back() << " m, window mean " << r.final_depth + r.tip_length);
    CHECK(std::abs(r.tip_depth.back() - (r.final_depth + r.tip_length)) < grain);
  }
}

// run.concurrent_runs: the runs of a study side by side, one thread each.  Each run's result must be
// the one of that run alone on one thread, bit for bit, whatever run.threads (so whatever the cores),
// and the same as the study run one after another with run.threads = 1.  (Bit-equality is the right
// test: the same arithmetic in the same order; a shared buffer or a race between the concurrent runs
// would show up as any difference at all.)
TEST_CASE("tip study: concurrent runs equal the serial single-thread runs bit for bit, on any core count", "[granular][tips]") {
  const std::string base = R"(
[run]
dt = 2e-5
integrator = "verlet"
duration = 0.02
snapshots = 0
plot = false
[bed]
width = 0.05
particles = 1500
bottom = "absorbing"
relax_max_time = 0.5
cache = false
[penetrator]
mass = 0.02
mass_mode = "slice"     # 20 g in the slice (a 60 deg tip_study.toml tip), no 3D mapping
speed = 3.6
[tips]
angles_deg = [90, 45]
ogive = false
wall_contrast = true
)";
  const Scenario sc = Scenario::from_string(base, {}, "test_tip_concurrent");
  const auto bed = make_bed(sc);
  auto study = [&](const char* concurrent, const char* threads) {
    Scenario s = sc;
    s.set(std::string("run.concurrent_runs=") + concurrent);
    s.set(std::string("run.threads=") + threads);
    return run_tips(s, bed);
  };
  const TipsResult serial = study("false", "1");
  // nested parallel regions allowed: a concurrent run that kept run.threads = 2 would then really run
  // on two threads (another summation order) instead of being flattened to one by the runtime
  const int levels = omp_get_max_active_levels();
  omp_set_max_active_levels(2);
  const TipsResult side2 = study("true", "2");
  omp_set_max_active_levels(levels);
  const TipsResult side1 = study("true", "1");
  REQUIRE(serial.tips.size() == 2);
  REQUIRE(serial.wall_contrast.size() == 2);
  auto same = [](const ImpactResult& a, const ImpactResult& b) {
    INFO(a.name << ": final depth " << a.final_depth << " vs " << b.final_depth << " m");
    CHECK(a.depth == b.depth);
    CHECK(a.velocity == b.velocity);
    CHECK(a.force == b.force);
    CHECK(a.steps == b.steps);
  };
  for (const TipsResult* other : {&side2, &side1}) {
    REQUIRE(other->tips.size() == serial.tips.size());
    REQUIRE(other->wall_contrast.size() == serial.wall_contrast.size());
    for (std::size_t i = 0; i < serial.tips.size(); ++i) same(serial.tips[i], other->tips[i]);
    for (std::size_t i = 0; i < serial.wall_contrast.size(); ++i) same(serial.wall_contrast[i], other->wall_contrast[i]);
  }
  // and the runs did move: a study of frozen penetrators would pass the comparisons trivially
  for (const auto& r : serial.tips) CHECK(r.max_depth > 0.005);
}
