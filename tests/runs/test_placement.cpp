// Where a penetrator starts (runs::place_body, key penetrator.gap_from): its lowest point `gap`
// above the highest grain under it (the paper's placement), or `gap` above the local mean free surface
// (a lab's release height, so that the depth record starts at -gap in every packing), lifted 10 um clear
// of a grain that reaches higher.  Geometry only: the expected heights are recomputed here from the
// discs, exact to rounding.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "granular/deposition.hpp"
#include "granular/state.hpp"
#include "granular/forces.hpp"
#include "scenarios/scenario.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

using namespace molesim;

namespace {
const char* kBed = R"([run]
threads = 1
[bed]
particles = 600
width = 0.04
[penetrator]
shape = "disc"
radius = 0.004
speed = 1.5
)";

// the highest disc top within the penetrator's half-width (+ the disc's radius) of x0
double highest_grain(const granular::BedState& s, double width, double x0, double half) {
  double top = -1e300;
  for (std::size_t i = 0; i < s.n; ++i)
    if (std::abs(granular::wrap_dx(s.x()[i] - x0, width)) < half + s.r[i]) top = std::max(top, s.y()[i] + s.r[i]);
  return top;
}
}  // namespace

TEST_CASE("Placement: the gap is measured from the highest grain or from the mean free surface", "[scenarios]") {
  const scenarios::Scenario sc = scenarios::Scenario::from_string(kBed, {}, "test");
  const granular::BedState bed = runs::make_bed(sc);
  const granular::BedModel m = scenarios::bed_model(sc);
  const granular::Body body = scenarios::penetrator_body(sc);
  const double R = 0.004, x0 = 0.5 * m.width, gap = 2e-3;
  const double top = highest_grain(bed, m.width, x0, R);
  const double surf = granular::free_surface_near(bed, m.width, x0, 0.025);
  INFO("highest grain " << top << " m, mean surface " << surf << " m");
  REQUIRE(top + 1e-5 < surf + gap);  // this bed: the gap clears the roughness, no lift needed

  granular::BedState a = bed;
  double sa = 0.0;
  const std::size_t ka = runs::place_body(a, m, body, 0.5, gap, 1.5, &sa, false);
  CHECK(a.body(ka)[granular::BY] - R == Approx(top + gap).margin(1e-12));
  CHECK(a.body(ka)[granular::BX] == Approx(x0).margin(1e-15));
  CHECK(a.body(ka)[granular::BVY] == -1.5);
  CHECK(sa == Approx(surf).margin(1e-15));

  granular::BedState b = bed;
  double sb = 0.0;
  const std::size_t kb = runs::place_body(b, m, body, 0.5, gap, 1.5, &sb, true);
  CHECK(sb == Approx(surf).margin(1e-15));
  // the depth record (surface - lowest point) starts at -gap exactly
  CHECK(sb - (b.body(kb)[granular::BY] - R) == Approx(-gap).margin(1e-12));

  // a gap below the highest grain's height above the surface: lifted to 10 um above that grain
  granular::BedState c = bed;
  double sc2 = 0.0;
  const double small = std::max(0.0, top - surf - 1e-4);
  const std::size_t kc = runs::place_body(c, m, body, 0.5, small, 1.5, &sc2, true);
  CHECK(c.body(kc)[granular::BY] - R == Approx(std::max(surf + small, top + 1e-5)).margin(1e-12));
  CHECK(c.body(kc)[granular::BY] - R > top);
}
