// Inserting the mole (runs/hammer.cpp, casing_cut): mole.clearance widens the hole beside the hull
// only; under the tip base the grains are cut with their own radius and keep touching the tip.
// One small bed per process (as in test_coupled.cpp), not cached.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "coupling/mole_coupler.hpp"
#include "granular/body_contact.hpp"
#include "granular/deposition.hpp"
#include "granular/forces.hpp"
#include "granular/simulation.hpp"
#include "runs/bed.hpp"
#include "runs/hammer.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim;
using namespace molesim::scenarios;

namespace {
const char* kBase = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false

[bed]
width = 0.08
particles = 2500
bottom = "absorbing"
relax_max_time = 1.0
cache = false

[material]
k = 1.5e3

[mole]
length = 0.12
initial_depth = 0.04
clearance = 0.002
)";

struct Site {
  granular::Body casing;
  double x0 = 0.0, y_base = 0.0, width = 0.0, half_width = 0.0;
};

// The casing as run_hammer builds it, placed as run_hammer places it.
Site site(const Scenario& sc, const granular::BedState& bed) {
  const HammerSpec hs = hammer_spec(sc);
  const mole::TipSpec tip = mole_tip(sc);
  const coupling::SliceMapping map{hs.slice_thickness, hs.diameter};
  const mole::MoleParams ps = coupling::scale_to_slice(mole_params(sc), map);
  const coupling::CasingGeometry geo{tip, hs.length, hs.hull_mu, hs.tip_mu, hs.k_factor};
  Site s{casing_body(sc, geo, ps.m_casing), 0.0, 0.0, sc.f("bed.width")};
  s.x0 = 0.5 * s.width;
  s.half_width = 0.5 * hs.diameter;
  s.y_base = granular::free_surface_near(bed, s.width, s.x0, runs::kSurfaceHalfWidth) - hs.initial_depth + mole::tip_length(tip);
  return s;
}

// How far the upright casing at (x0, y_base) can move straight down before its outline first touches
// a grain (granular::first_touch_height; < 0: something already overlaps it).
double fall(const Site& st, const granular::BedState& s) {
  double touch = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.n; ++i) {
    const double dx = granular::wrap_dx(s.x()[i] - st.x0, st.width);
    if (std::abs(dx) >= st.half_width + s.r[i]) continue;  // not under the casing
    if (s.y()[i] >= st.y_base) continue;  // beside the hull (grains slumped into the gap touch it sideways, never from below)
    touch = std::max(touch, granular::first_touch_height(st.casing, 0.0, dx, s.y()[i], s.r[i]));
  }
  return st.y_base - touch;
}
}  // namespace

TEST_CASE("insertion: mole.clearance widens the hole along the hull only, the tip keeps its grains", "[runs][hammer]") {
  const Scenario sc = Scenario::from_string(kBase, {}, "test_insertion");
  const granular::BedState bed0 = runs::make_bed(sc);
  const Site st = site(sc, bed0);
  const double c = sc.f("mole.clearance");
  granular::BedState bed = bed0;
  granular::remove_discs(bed, runs::casing_cut(bed, st.casing, st.width, st.x0, st.y_base, c));
  // the rule before: every disc within the clearance of the casing, tip included
  granular::BedState old = bed0;
  {
    std::vector<bool> drop(old.n, false);
    for (std::size_t i = 0; i < old.n; ++i)
      drop[i] = granular::disc_vs_body(st.casing, granular::wrap_dx(old.x()[i] - st.x0, st.width), old.y()[i] - st.y_base, old.r[i] + c).touching;
    granular::remove_discs(old, drop);
  }
  // beside the hull nothing is within the clearance; under the tip base grains come within half a
  // radius of the tip (cut at r, the nearest remaining ones sit at a fraction of a grain from it)
  int hull_within = 0, tip_near = 0;
  for (std::size_t i = 0; i < bed.n; ++i) {
    const double dx = granular::wrap_dx(bed.x()[i] - st.x0, st.width), dy = bed.y()[i] - st.y_base;
    if (dy >= 0.0 && granular::disc_vs_body(st.casing, dx, dy, bed.r[i] + c).touching) ++hull_within;
    if (dy < 0.0 && granular::disc_vs_body(st.casing, dx, dy, 1.5 * bed.r[i]).touching) ++tip_near;
  }
  const double fall_old = fall(st, old), fall_cut = fall(st, bed);
  // then the grains settle against the fixed casing (as run_hammer does, mole.settle_time = 0.05 s)
  const std::size_t b = bed.add_body();
  bed.body(b)[granular::BX] = st.x0;
  bed.body(b)[granular::BY] = st.y_base;
  granular::Simulation sim(bed_model(sc), {st.casing}, bed, integrator(sc), sc.f("run.dt"), 1);
  sim.freeze_wall_preload();
  sim.advance(sc.f("mole.settle_time"));
  const granular::BedState& s = sim.state();
  int tip_contacts = 0, hull_contacts = 0;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double dx = granular::wrap_dx(s.x()[i] - st.x0, st.width), dy = s.y()[i] - st.y_base;
    const auto k = granular::disc_vs_body(st.casing, dx, dy, s.r[i]);
    if (k.touching) ++(k.py < 0.0 ? tip_contacts : hull_contacts);
  }
  const double fall_new = fall(st, s);
  std::printf("[insertion] clearance %.4g m: discs within it beside the hull %d, within 0.5 r of the tip %d; after %.3g s of "
              "settling: tip contacts %d, hull contacts %d, free fall %.3g m (%.3g m before settling; the old rule: %.3g m)\n",
              c, hull_within, tip_near, sc.f("mole.settle_time"), tip_contacts, hull_contacts, fall_new, fall_cut, fall_old);
  CHECK(hull_within == 0);
  CHECK(tip_near > 0);
  CHECK(tip_contacts > 0);
  // No fall: the casing rests on grains (touching: fall <= 0).  Under the old rule every grain was at
  // least the clearance away along the tip's normal, so the vertical fall was >= c.
  CHECK(fall_new <= 0.0);
  CHECK(fall_old >= c);
}

TEST_CASE("insertion against the +x wall (a mole pinned by the arm): the whole gap on the scoop's side, the hull touching the wall",
          "[runs][hammer][pinning]") {
  // run_hammer with mole.lateral_load > 0 and lateral_load_stiffness > 0 puts the casing's axis at
  // x0 + c and cuts with clearance 0 on +x and 2 c on -x: the same hole 2 c wider than the mole
  const Scenario sc = Scenario::from_string(kBase, {}, "test_insertion");
  const granular::BedState bed0 = runs::make_bed(sc);
  Site st = site(sc, bed0);
  const double c = sc.f("mole.clearance");
  st.x0 += c;
  granular::BedState bed = bed0;
  granular::remove_discs(bed, runs::casing_cut(bed, st.casing, st.width, st.x0, st.y_base, 0.0, 2.0 * c));
  int overlapping = 0, minus_within = 0, plus_near = 0, tip_near = 0;
  for (std::size_t i = 0; i < bed.n; ++i) {
    const double dx = granular::wrap_dx(bed.x()[i] - st.x0, st.width), dy = bed.y()[i] - st.y_base;
    if (granular::disc_vs_body(st.casing, dx, dy, bed.r[i]).touching) ++overlapping;
    if (dy >= 0.0 && dx < 0.0 && granular::disc_vs_body(st.casing, dx, dy, bed.r[i] + 2.0 * c).touching) ++minus_within;
    if (dy >= 0.0 && dx > 0.0 && granular::disc_vs_body(st.casing, dx, dy, 1.5 * bed.r[i]).touching) ++plus_near;
    if (dy < 0.0 && granular::disc_vs_body(st.casing, dx, dy, 1.5 * bed.r[i]).touching) ++tip_near;
  }
  std::printf("[insertion pinned] axis at x0 + %.3g m: overlapping %d, within 2c on the scoop's side %d, within 0.5 r on the wall's side %d, "
              "within 0.5 r of the tip %d\n", c, overlapping, minus_within, plus_near, tip_near);
  CHECK(overlapping == 0);   // nothing cut too little
  CHECK(minus_within == 0);  // the scoop's side: the whole 2 c gap
  CHECK(plus_near > 0);      // the wall's side: grains against the hull
  CHECK(tip_near > 0);       // the tip still rests on its grains
}
