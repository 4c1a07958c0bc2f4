// The moving window (hammer.window): the bed grows below the mole by its bottom slab mirrored about the
// wall (granular/bed_extend.hpp), so a long run needs no bed deep enough from the start.
// One small bed per process (ctest runs each TEST_CASE in its own), not cached.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "granular/bed_extend.hpp"
#include "granular/contact_history.hpp"
#include "runs/bed.hpp"
#include "runs/hammer.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim;
using namespace molesim::scenarios;

namespace {

// 6 cm wide, 2,500 discs (~9 cm deep), the spring law, the HP3 preset as in hammering.toml (strokes end
// at rest); the mole's tip starts 3 cm deep, ~6 cm above the bottom: its first stroke (~1.5 cm) brings
// it within the 5 cm margin, and the 2 cm slab always lies below it.
const char* kBase = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false
[bed]
width = 0.06
particles = 2500
bottom = "absorbing"
relax_max_time = 1.0
cache = false
[material]
tangential = "spring"
[mole]
initial_depth = 0.03
[hammer]
strokes = 3
stroke_max_time = 1.0
rest_damping = 60.0
window_margin = 0.05
window_shift = 0.02
)";

Scenario scenario(const std::vector<std::string>& sets = {}) { return Scenario::from_string(kBase, sets, "test_window"); }

const granular::BedState& shared_bed() {
  static const granular::BedState bed = [] {
    io::BedInfo info;
    return runs::make_bed(scenario(), &info);
  }();
  return bed;
}

// largest overlap of any pair (periodic in x) and of any disc with the wall at y_b
struct Overlaps {
  double pair = 0.0, wall = 0.0;
};
Overlaps overlaps(const granular::BedState& s, double W, double y_b) {
  Overlaps o;
  for (std::size_t i = 0; i < s.n; ++i) {
    o.wall = std::max(o.wall, s.r[i] - (s.y()[i] - y_b));
    for (std::size_t j = i + 1; j < s.n; ++j) {
      const double dy = s.y()[j] - s.y()[i], rr = s.r[i] + s.r[j];
      if (std::abs(dy) >= rr) continue;
      double dx = s.x()[j] - s.x()[i];
      dx -= W * std::round(dx / W);
      if (std::abs(dx) >= rr) continue;
      o.pair = std::max(o.pair, rr - std::sqrt(dx * dx + dy * dy));
    }
  }
  return o;
}

}  // namespace

TEST_CASE("window: the bottom slab mirrored about the wall overlaps no pair more than the bed did, and no disc the wall", "[runs][window]") {
  const Scenario sc = scenario();
  const double W = sc.f("bed.width"), y_b = 0.0, L = 0.02;
  granular::BedState s = shared_bed();
  REQUIRE(bed_model(sc).bottom.y == y_b);
  const std::size_t b = s.add_body();
  s.body(b)[granular::BY] = 0.05;
  // springs on the slab's contacts (the relaxation runs the viscous law: the bed brings none), so that
  // their images can be checked: xi = 1e-6 m x (a + 1) / (b + 1), distinct per pair
  for (std::size_t i = 0; i < s.n; ++i)
    for (std::size_t j = i + 1; j < s.n; ++j) {
      double dx = s.x()[j] - s.x()[i];
      dx -= W * std::round(dx / W);
      const double dy = s.y()[j] - s.y()[i];
      if (dx * dx + dy * dy >= (s.r[i] + s.r[j]) * (s.r[i] + s.r[j])) continue;
      const auto a = std::min(s.id[i], s.id[j]), c = std::max(s.id[i], s.id[j]);
      s.spring_a.push_back(a);
      s.spring_b.push_back(c);
      s.spring_xi.push_back(1e-6 * (a + 1.0) / (c + 1.0));
    }
  s.spring_wall.assign(granular::id_count(s), 1e-7);
  const granular::BedState before = s;
  std::size_t in_slab = 0;
  for (std::size_t i = 0; i < s.n; ++i) in_slab += s.y()[i] + s.r[i] <= y_b + L;
  const Overlaps o0 = overlaps(before, W, y_b);
  const std::size_t added = granular::extend_below(s, y_b, L);
  std::printf("[mirror] %zu discs, slab %zu, overlaps before: pair %.3e m, wall %.3e m\n", before.n, added, o0.pair, o0.wall);
  CHECK(added == in_slab);
  REQUIRE(s.n == before.n + added);
  CHECK(s.body(b)[granular::BY] == Approx(0.05 + L).epsilon(1e-14));
  CHECK(s.surface_y == Approx(before.surface_y + L).epsilon(1e-14));
  // the images' ids are new and distinct
  std::set<std::uint32_t> ids(s.id.begin(), s.id.end());
  CHECK(ids.size() == s.n);
  // The mirror's proof (bed_extend.hpp): an original i at height a_i = y_i - y_b >= 0 and the image of j
  // are a_i + a_j apart vertically, at least |a_i - a_j|, so no cross pair overlaps more than (i, j)
  // did, and (i, i') overlaps 2 delta_w where i overlapped the wall by delta_w; an image's lowest point
  // is at y_b or above.  Rounding: a few ulps of 0.1 m.
  const Overlaps o1 = overlaps(s, W, y_b);
  std::printf("[mirror] overlaps after: pair %.3e m, wall %.3e m\n", o1.pair, o1.wall);
  CHECK(o1.pair <= std::max(o0.pair, 2.0 * o0.wall) + 1e-15);
  CHECK(o1.wall <= 1e-15);
  // velocities and springs mirrored: a pair spring inside the slab has an image of the opposite sign
  std::map<std::pair<std::uint32_t, std::uint32_t>, double> xi;
  for (std::size_t c = 0; c < s.spring_xi.size(); ++c) xi[{s.spring_a[c], s.spring_b[c]}] = s.spring_xi[c];
  const auto id0 = static_cast<std::uint32_t>(granular::id_count(before));
  std::size_t imaged = 0;
  // the slab's discs in id order got the ids id0, id0 + 1, ...
  std::vector<std::uint32_t> slab_ids;
  for (std::size_t i = 0; i < before.n; ++i)
    if (before.y()[i] + before.r[i] <= y_b + L) slab_ids.push_back(before.id[i]);
  std::sort(slab_ids.begin(), slab_ids.end());
  std::map<std::uint32_t, std::uint32_t> image;
  for (std::size_t k = 0; k < slab_ids.size(); ++k) image[slab_ids[k]] = id0 + static_cast<std::uint32_t>(k);
  for (std::size_t c = 0; c < before.spring_xi.size(); ++c) {
    const auto ia = image.find(before.spring_a[c]), ib = image.find(before.spring_b[c]);
    if (ia == image.end() || ib == image.end()) continue;
    ++imaged;
    const auto it = xi.find({std::min(ia->second, ib->second), std::max(ia->second, ib->second)});
    REQUIRE(it != xi.end());
    CHECK(it->second == -before.spring_xi[c]);
  }
  std::printf("[mirror] %zu pair springs inside the slab, each imaged with the opposite sign\n", imaged);
  CHECK(imaged > added / 2);  // a relaxed bed under the spring law: most slab discs hold a spring
  for (std::size_t k = 0; k < added; ++k) {
    const std::size_t i = before.n + k;
    CHECK(s.y()[i] - s.r[i] >= y_b - 1e-15);
  }
  CHECK(s.spring_wall.empty());
}

TEST_CASE("window: the bed follows the hammering mole, and before the first extension the run is the run without it bit for bit", "[coupled][window]") {
  const Scenario on = scenario({"hammer.window=true"});
  const io::HammerResult r = runs::run_hammer(on, shared_bed(), mole_tip(on));
  const io::HammerResult off = runs::run_hammer(scenario({"hammer.strokes=1"}), shared_bed(), mole_tip(on));
  INFO(r.incomplete);
  REQUIRE(r.incomplete.empty());
  REQUIRE(r.strokes.size() == 3);
  REQUIRE(off.strokes.size() == 1);
  const double r_large = on.f("bed.large_radius"), W = on.f("bed.width"), Lw = on.f("hammer.window_shift");
  const double area_per_disc = W * (shared_bed().surface_y - 0.0) / static_cast<double>(shared_bed().n);
  long particles = static_cast<long>(r.particles), extensions = 0;
  for (const auto& s : r.strokes) {
    std::printf("  stroke %d: depth %.5f m, progress %+.3e m, closure %.2e, window %.3f m (+%ld discs, settled %.2e m under the tip), %ld discs\n",
                s.index, s.depth, s.progress, s.closure, s.window_shift, s.window_added, s.window_settle, s.particles);
    INFO("stroke " << s.index);
    // the ledger closes as without the window (test_coupled: CVODE's tolerances, measured ~3e-8)
    CHECK(s.closure < 1e-6);
    particles += s.window_added;
    CHECK(s.particles == particles);
    if (s.window_shift > 0.0) {
      ++extensions;
      // the images are as many as the slab's discs: the bed's packing density, within the slab's
      // granularity and the bottom layer's lower density (a flat wall): 20 %
      const double expected = W * s.window_shift / area_per_disc;
      CHECK(std::abs(static_cast<double>(s.window_added) - expected) < 0.2 * expected);
      CHECK(std::fmod(s.window_shift, Lw) == Approx(0.0).margin(1e-12));
      // the new bottom's gaps close by at most a large diameter; under the tip, 3 cm above the slab, less
      CHECK(std::abs(s.window_settle) < 2.0 * r_large);
    }
  }
  CHECK(extensions >= 1);
  CHECK(r.strokes[0].window_shift == 0.0);  // the tip starts ~6 cm above the bottom
  // stroke 1 ran before any extension: the same steps as the run without the window
  CHECK(r.strokes[0].depth == off.strokes[0].depth);
  CHECK(r.strokes[0].recoil == off.strokes[0].recoil);
  CHECK(r.strokes[0].work_bed == off.strokes[0].work_bed);
}
