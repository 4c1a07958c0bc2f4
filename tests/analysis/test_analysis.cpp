// The analysis of run records (analysis/): the penetration-phase fit against a trajectory with a
// known constant deceleration, and the cone ranking with its disagreements and the closest cone.
#include <catch2/catch.hpp>

#include <cmath>

#include "analysis/penetration.hpp"
#include "analysis/tip_ranking.hpp"

using namespace molesim::analysis;

TEST_CASE("penetration fit: a constant deceleration is recovered exactly over 0.8 v0 > v > 0.2 v0", "[analysis]") {
  // v(t) = v0 - a t until rest, then a rebound (negative): the rebound and the first-contact
  // transient (v >= 0.8 v0) must stay out of the fit
  molesim::io::ImpactResult r;
  const double v0 = 2.0, a = 150.0, dt = 1e-4;
  for (int k = 0; k < 300; ++k) {
    const double t = k * dt;
    r.t.push_back(t);
    r.velocity.push_back(t < v0 / a ? v0 - a * t : -0.3);
  }
  const auto f = penetration_fit(r);
  REQUIRE(f);
  CHECK(f->deceleration == Approx(a).epsilon(1e-9));
  CHECK(f->r_squared == Approx(1.0).epsilon(1e-12));
  // the window: from the first sample below 0.8 v0 to the last above 0.2 v0
  CHECK(f->from_s > 0.2 * v0 / a - dt);
  CHECK(f->from_s <= 0.2 * v0 / a + dt);
  CHECK(f->to_s < 0.8 * v0 / a + dt);
  CHECK(f->to_s >= 0.8 * v0 / a - dt);
  molesim::io::ImpactResult few;
  few.t = {0.0, 1e-3};
  few.velocity = {1.0, 0.5};
  CHECK_FALSE(penetration_fit(few));
}

TEST_CASE("cone ranking: sorted blunt to sharp, each pair where the sharper cone does not go further is named", "[analysis]") {
  const ConeRanking ok = rank_cones({{30, 0.05}, {120, 0.01}, {60, 0.03}});
  CHECK(ok.sharper_goes_further());
  REQUIRE(ok.cones.size() == 3);
  CHECK(ok.cones.front().angle_deg == 120);
  CHECK(ok.cones.back().angle_deg == 30);
  const ConeRanking bad = rank_cones({{120, 0.01}, {60, 0.03}, {30, 0.03}});  // 30 deg only ties 60 deg
  REQUIRE(bad.disagreements.size() == 1);
  CHECK(bad.disagreements[0].sharper_deg == 30);
  CHECK(bad.disagreements[0].blunter_deg == 60);
  CHECK(closest_cone_deg(ok, 0.028) == 60.0);
  CHECK_FALSE(closest_cone_deg(rank_cones({}), 0.1));
}
