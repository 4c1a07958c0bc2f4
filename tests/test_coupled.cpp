// Coupled bed + mole runs (scenarios/hammer.hpp, coupling/mole_coupler.hpp) on a SMALL bed.
// The mole alone is tested in test_three_mass.cpp; here only what needs the grains.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "scenarios/hammer.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim::scenarios;

namespace {

// Small bed: 10 cm wide, 4000 discs (~9 cm deep), absorbing bottom; a 12 cm mole whose tip starts
// 5 cm deep.  Every other key is the schema default; material.k is pinned so that the tests do not
// follow a change of the default calibration.
const char* kBase = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 2
plot = false

[bed]
width = 0.1
particles = 4000
bottom = "absorbing"
relax_max_time = 1.0

[material]
k = 1.5e3

[mole]
length = 0.12
initial_depth = 0.05
settle_time = 0.03

[hammer]
strokes = 3
stroke_max_time = 0.06
)";

Scenario scenario(const std::vector<std::string>& sets = {}) { return Scenario::from_string(kBase, sets, "test_coupled"); }

// One relaxed bed per process, cached on disk (ctest runs every TEST_CASE in its own process).
const molesim::granular::BedState& shared_bed() {
  static const molesim::granular::BedState bed = [] {
#ifdef MOLESIM_TEST_CACHE
    setenv("MOLESIM_CACHE", MOLESIM_TEST_CACHE, 0);
#endif
    const auto t0 = std::chrono::steady_clock::now();
    BedInfo info;
    auto b = make_bed(scenario(), &info);
    std::printf("[bed] %zu discs, %s, relax %.3f s simulated (converged %d), %.1f s wall\n", b.n,
                info.from_cache ? "from cache" : "built", info.relax.time, int(info.relax.converged),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return b;
  }();
  return bed;
}

HammerResult hammer(const Scenario& sc, const char* label) {
  HammerResult r = run_hammer(sc, shared_bed(), mole_tip(sc));
  std::printf("[%s] %zu discs, slice fraction %.4f, %ld steps, %.1f s wall, final depth %.5f m, mean progress %.3e m/stroke\n",
              label, r.particles, r.slice_fraction, r.steps, r.wall_s, r.final_depth, r.mean_progress);
  for (const auto& s : r.strokes)
    std::printf("  stroke %d: depth %.5f progress %+.3e recoil %.3e v_peak %.3f dur %.4f rest %d | E_rel %.4e "
                "W_bed %.4e W_bed(bed) %.4e W_g %.3e closure %.2e | max overlap/r %.4f\n",
                s.index, s.depth, s.progress, s.recoil, s.v_peak, s.duration, int(s.at_rest), s.released, s.work_bed,
                s.work_bed_bedside, s.work_gravity, s.closure, s.max_overlap_fraction);
  return r;
}

}  // namespace

TEST_CASE("coupled: explore", "[coupled][hammer]") {
  const HammerResult r = hammer(scenario(), "held");
  CHECK(r.strokes.size() == 3);
}
