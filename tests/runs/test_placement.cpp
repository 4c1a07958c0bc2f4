// Where a penetrator starts (runs::place_body, key penetrator.gap_from): by its exact first touch with
// the bed -- the height at which its outline (circle, or polygon in its orientation) moving straight
// down first touches a grain (granular::first_touch_height) -- plus `gap` (the paper's placement), or
// `gap` above the local mean free surface (a lab's release height), raised to the first touch if a
// grain reaches higher.  Analytic cases with one disc under the body, then a relaxed bed: at gap = 0 the
// body touches one grain with zero overlap and overlaps none.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "coupling/penetrator.hpp"
#include "granular/body_contact.hpp"
#include "granular/deposition.hpp"
#include "granular/forces.hpp"
#include "granular/state.hpp"
#include "mole/tip.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/scenario.hpp"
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

// A bed of one disc of radius r at (x, y) in a periodic box of width W.
granular::BedState one_disc(double x, double y, double r) {
  granular::BedState s;
  s.resize(1, 0);
  s.x()[0] = x;
  s.y()[0] = y;
  s.r[0] = r;
  s.m[0] = 1e-5;
  s.inv_m[0] = 1e5;
  return s;
}

granular::Body cone(double angle_deg, double width) {
  mole::TipSpec t;
  t.kind = mole::TipKind::Cone;
  t.angle_deg = angle_deg;
  t.base_width = width;
  return coupling::make_tip_body(t, 0.02, 0.02, 0.674, 100.0, granular::BodyMotion::Vertical);
}

// Overlap (> 0) or gap (< 0) of the body at its state pose with disc i: r - distance to the outline.
double signed_overlap(const granular::BedState& s, std::size_t k, const granular::Body& b, std::size_t i, double W) {
  const double* bq = s.body(k);
  const double dx = granular::wrap_dx(s.x()[i] - bq[granular::BX], W), dy = s.y()[i] - bq[granular::BY];
  if (b.vertices.empty()) return b.circle_radius + s.r[i] - std::hypot(dx, dy);
  // distance from the disc centre to the polygon (outside): the nearest edge point
  double best = std::numeric_limits<double>::max();
  const auto& v = b.vertices;
  for (std::size_t e = 0; e < v.size(); ++e) {
    const auto& a = v[e];
    const auto& q = v[(e + 1) % v.size()];
    const double ex = q.x - a.x, ey = q.y - a.y;
    double t = ((dx - a.x) * ex + (dy - a.y) * ey) / (ex * ex + ey * ey);
    t = std::clamp(t, 0.0, 1.0);
    best = std::min(best, std::hypot(dx - a.x - t * ex, dy - a.y - t * ey));
  }
  const bool inside = granular::disc_vs_body(b, dx, dy, 1e-30).touching;  // centre inside or on the outline
  return inside ? s.r[i] + best : s.r[i] - best;
}
}  // namespace

TEST_CASE("First touch of a circle: one disc under it, analytic (3-4-5), periodic minimum image", "[runs]") {
  const granular::BedModel m = [] { granular::BedModel b; b.width = 0.05; return b; }();
  const double R = 3e-3, r = 2e-3;  // R + r = 5 mm; dx = 3 mm -> the centres 4 mm apart in y at the touch
  const granular::Body ball = coupling::make_disc_body(R, 0.01, 0.674, 100.0, granular::BodyMotion::Vertical);
  for (const double xg : {0.5 * m.width + 3e-3, 0.5 * m.width - 3e-3}) {
    granular::BedState s = one_disc(xg, 0.01, r);
    double surf = 0.0, touch = 0.0;
    const std::size_t k = runs::place_body(s, m, ball, 0.5, 0.0, 1.0, &surf, false, &touch);
    CHECK(s.body(k)[granular::BY] == Approx(0.01 + 4e-3).margin(1e-15));
    CHECK(touch == Approx(0.01 + 4e-3 - R).margin(1e-15));
    CHECK(std::abs(signed_overlap(s, k, ball, 0, m.width)) < 1e-12);
  }
  {  // across the periodic side: the disc at x = W - 1 mm, the body at x = 2 mm -> dx = 3 mm
    granular::BedState s = one_disc(m.width - 1e-3, 0.01, r);
    double surf = 0.0;
    const std::size_t k = runs::place_body(s, m, ball, 2e-3 / m.width, 0.0, 1.0, &surf);
    CHECK(s.body(k)[granular::BY] == Approx(0.01 + 4e-3).margin(1e-15));
  }
  {  // the gap is measured from the first touch
    granular::BedState s = one_disc(0.5 * m.width + 3e-3, 0.01, r);
    double surf = 0.0;
    const std::size_t k = runs::place_body(s, m, ball, 0.5, 1e-3, 1.0, &surf);
    CHECK(s.body(k)[granular::BY] == Approx(0.01 + 4e-3 + 1e-3).margin(1e-15));
  }
  // the old bounding-box placement would have put the ball's lowest point on the disc's top
  // (y + r = 12 mm): 4 + 10 - 3 = 11 mm is the exact one, 1 mm lower
}

TEST_CASE("First touch of a cone: apex on a disc, or flank on a disc, analytic", "[runs]") {
  granular::BedModel m;
  m.width = 0.08;
  const double alpha = 60.0, h = 0.5 * alpha * M_PI / 180.0, w = 0.02;
  const granular::Body b = cone(alpha, w);
  const double L = mole::tip_length(mole::TipSpec{mole::TipKind::Cone, alpha, w});  // apex at y = -L (body frame)
  const double r = 0.9e-3, yg = 0.03, x0 = 0.5 * m.width;
  // dx < r cos(h): the apex lands on the disc's upper arc, Y = y + L + sqrt(r^2 - dx^2)
  for (const double dx : {0.0, 0.3e-3, -0.5e-3}) {
    granular::BedState s = one_disc(x0 + dx, yg, r);
    double surf = 0.0, touch = 0.0;
    const std::size_t k = runs::place_body(s, m, b, 0.5, 0.0, 1.0, &surf, false, &touch);
    INFO("dx = " << dx);
    CHECK(s.body(k)[granular::BY] == Approx(yg + L + std::sqrt(r * r - dx * dx)).margin(1e-14));
    CHECK(touch == Approx(yg + std::sqrt(r * r - dx * dx)).margin(1e-14));  // the apex is the lowest point
    CHECK(std::abs(signed_overlap(s, k, b, 0, m.width)) < 1e-12);
  }
  // dx >= r cos(h): a flank lands on it, Y = y + L + (r - |dx| cos h) / sin h
  for (const double dx : {2e-3, -4e-3, 7e-3}) {
    granular::BedState s = one_disc(x0 + dx, yg, r);
    double surf = 0.0;
    const std::size_t k = runs::place_body(s, m, b, 0.5, 0.0, 1.0, &surf);
    INFO("dx = " << dx);
    CHECK(s.body(k)[granular::BY] == Approx(yg + L + (r - std::abs(dx) * std::cos(h)) / std::sin(h)).margin(1e-14));
    CHECK(std::abs(signed_overlap(s, k, b, 0, m.width)) < 1e-12);
  }
  // beyond the base (|dx| > w/2 + r): the sweep never touches it; rotated: the geometry follows theta
  CHECK(granular::first_touch_height(b, 0.0, 0.5 * w + r + 1e-4, yg, r) == -std::numeric_limits<double>::infinity());
  {  // a quarter turn: the cone's point faces +x, its side (the base-to-top edge, at y = -w/2) lands flat
    const double Y = granular::first_touch_height(b, 0.5 * M_PI, -0.01, yg, r);
    CHECK(Y == Approx(yg + r + 0.5 * w).margin(1e-14));
  }
}

TEST_CASE("Placement in a relaxed bed: the body touches exactly one grain, overlapping none", "[scenarios]") {
  const scenarios::Scenario sc = scenarios::Scenario::from_string(kBed, {}, "test");
  const granular::BedState bed = runs::make_bed(sc);
  const granular::BedModel m = scenarios::bed_model(sc);
  for (const bool polygon : {false, true}) {
    const granular::Body body = polygon ? cone(60.0, 0.02) : scenarios::penetrator_body(sc);
    for (const double xf : {0.3, 0.5, 0.97}) {
      granular::BedState a = bed;
      double surf = 0.0, touch = 0.0;
      const std::size_t k = runs::place_body(a, m, body, xf, 0.0, 1.5, &surf, false, &touch);
      double worst = -1.0;
      int touching = 0;
      for (std::size_t i = 0; i < a.n; ++i) {
        const double o = signed_overlap(a, k, body, i, m.width);
        worst = std::max(worst, o);
        if (std::abs(o) < 1e-12) ++touching;
      }
      INFO((polygon ? "cone60" : "disc") << " at x = " << xf << " of the width; largest overlap " << worst << " m");
      CHECK(std::abs(worst) < 1e-12);  // the first grain touches with zero overlap ...
      CHECK(touching >= 1);            // ... and no grain is overlapped
      CHECK(a.body(k)[granular::BY] - scenarios::lowest_point_offset(body) == Approx(touch).margin(1e-15));
      CHECK(a.body(k)[granular::BVY] == -1.5);
      CHECK(surf == Approx(granular::free_surface_near(bed, m.width, xf * m.width, runs::kSurfaceHalfWidth)).margin(1e-15));
      // one millimetre of gap: no grain within 1 mm - 1e-12 below it
      granular::BedState g = bed;
      const std::size_t kg = runs::place_body(g, m, body, xf, 1e-3, 1.5, &surf);
      CHECK(g.body(kg)[granular::BY] == Approx(a.body(k)[granular::BY] + 1e-3).margin(1e-15));
    }
  }
}

TEST_CASE("Placement from the mean free surface: depth record at -gap, raised to the first touch", "[scenarios]") {
  const scenarios::Scenario sc = scenarios::Scenario::from_string(kBed, {}, "test");
  const granular::BedState bed = runs::make_bed(sc);
  const granular::BedModel m = scenarios::bed_model(sc);
  const granular::Body body = scenarios::penetrator_body(sc);
  const double R = 0.004, gap = 2e-3;
  granular::BedState a = bed;
  double sa = 0.0, touch = 0.0;
  runs::place_body(a, m, body, 0.5, 0.0, 1.5, &sa, false, &touch);
  INFO("first touch of the lowest point " << touch << " m, mean surface " << sa << " m");
  REQUIRE(touch < sa + gap);  // this bed: the gap clears the roughness

  granular::BedState b = bed;
  double sb = 0.0;
  const std::size_t kb = runs::place_body(b, m, body, 0.5, gap, 1.5, &sb, true);
  CHECK(sb == Approx(sa).margin(1e-15));
  CHECK(sb - (b.body(kb)[granular::BY] - R) == Approx(-gap).margin(1e-12));  // the depth record starts at -gap

  // a gap below the first touch's height above the surface: raised to the first touch
  granular::BedState c = bed;
  double sc2 = 0.0;
  const double small = std::max(0.0, touch - sa - 1e-4);
  const std::size_t kc = runs::place_body(c, m, body, 0.5, small, 1.5, &sc2, true);
  CHECK(c.body(kc)[granular::BY] - R == Approx(std::max(sa + small, touch)).margin(1e-12));
}
