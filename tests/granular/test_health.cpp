// Blow-up detection (granular/health.hpp): a run that blows up stops at once with the time, the disc or
// body and the likely cause; a sound run is never stopped.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "granular/health.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

namespace {

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// A small heap: 6 layers of 20 large discs, slightly apart, above a standard wall in gravity.
BedState heap() {
  std::vector<DiscInit> d;
  const double r = kLarge.radius;
  for (int row = 0; row < 6; ++row)
    for (int c = 0; c < 20; ++c) d.push_back({kLarge, (2.0 * c + 1.0 + 0.5 * (row % 2)) * r * 1.02, r * (1.0 + 2.02 * row)});
  return make_state(d);
}

BedModel heap_model() {
  BedModel m;
  m.width = 40.0 * kLarge.radius * 1.02;
  m.bottom.kind = BottomKind::Standard;
  m.bottom.y = 0.0;
  return m;
}

}  // namespace

TEST_CASE("Health: a sound heap settling under gravity is never stopped", "[granular][health]") {
  BedState s = heap();
  Simulation sim(heap_model(), {}, s, Integrator::Verlet, 2e-5);
  REQUIRE(sim.health_every() > 0);
  REQUIRE_NOTHROW(sim.advance(0.05));
  CHECK(!find_blow_up(sim.model(), sim.bodies(), s, sim.neighbors(), sim.forces(), sim.dt()));
}

TEST_CASE("Health: dt beyond the stability limit blows up and is stopped with the time, the disc and dt as the cause",
          "[granular][health]") {
  BedState s = heap();
  // dt = 2e-5 s is legal for these discs; then make them 1e6 times lighter: sqrt(k/m) grows 1000x, so
  // the same dt is ~60x the velocity-Verlet limit (2/omega) and the contacts' amplification explodes.
  Simulation sim(heap_model(), {}, s, Integrator::Verlet, 2e-5);
  for (std::size_t i = 0; i < s.n; ++i) {
    s.m[i] *= 1e-6;
    s.inv_m[i] *= 1e6;
  }
  const TimeStepLimits now = time_step_limits(sim.model(), species_of(s), sim.bodies());
  REQUIRE(sim.dt() > 10.0 * now.dt_max_verlet);
  std::string msg;
  double t_stop = -1.0;
  long steps = 0;
  try {
    for (; steps < 20000; ++steps) sim.step();  // bounded: a missed blow-up fails, never hangs
  } catch (const BlowUp& e) {
    msg = e.what();
    t_stop = e.t;
    CHECK(has(e.where, "disc "));
    CHECK(has(e.cause, "too large"));
  }
  INFO(msg);
  REQUIRE(t_stop > 0.0);
  // detected within a few checks of the instability: the amplification per step is > 60, so a
  // contact's error grows past any overlap threshold in a handful of steps
  CHECK(steps < 200);
  CHECK(t_stop == Approx(s.t));
  CHECK(has(msg, "blow-up at t = "));
  CHECK(has(msg, "reduce run.dt below"));
  CHECK(has(msg, "velocity-Verlet stability"));
  CHECK(has(msg, "Eq. 9"));
}

TEST_CASE("Health: a runaway overlap and a NaN are named with the disc", "[granular][health]") {
  const double r = kSmall.radius;
  // a small disc wholly inside a large one (overlap 2.1 r_small): beyond the threshold of 2
  BedState s = make_state({{kSmall, 0.05, 0.5}, {kLarge, 0.05 + kLarge.radius - 1.1 * r, 0.5}});
  Simulation sim(free_space_model(), {}, s, Integrator::Verlet, 1e-5);
  sim.set_health_check(1);
  try {
    sim.step();
    FAIL("no blow-up reported");
  } catch (const BlowUp& e) {
    INFO(e.what());
    CHECK(has(e.where, "overlaps disc"));
    CHECK(has(e.cause, "within the limits"));  // dt is fine: the input is the cause
  }
  // 150 % is a deep soft contact (a fast blunt tip reaches it), not a blow-up
  BedState ok = make_state({{kSmall, 0.05, 0.5}, {kSmall, 0.05 + 2.0 * r - 1.5 * r, 0.5}});
  Simulation sim2(free_space_model(), {}, ok, Integrator::Verlet, 1e-5);
  sim2.set_health_check(1);
  CHECK_NOTHROW(sim2.step());
  // a NaN velocity names the disc and the quantity
  BedState nan = make_state({{kSmall, 0.02, 0.5}, {kSmall, 0.08, 0.5}});
  nan.vx()[1] = std::numeric_limits<double>::quiet_NaN();
  Simulation sim3(free_space_model(), {}, nan, Integrator::Verlet, 1e-5);
  const auto bad = find_blow_up(sim3.model(), sim3.bodies(), nan, sim3.neighbors(), sim3.forces(), sim3.dt());
  REQUIRE(bad);
  CHECK(has(*bad, "disc 1"));
  CHECK(has(*bad, "non-finite vx"));
}
