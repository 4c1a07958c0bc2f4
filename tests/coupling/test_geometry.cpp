// Tip geometry (mole/tip.hpp) against closed forms, and the polygon the bed sees
// (coupling::make_tip_body, granular::polygon_area).  Tolerances are derived in the comments.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "coupling/penetrator.hpp"
#include "granular/body_contact.hpp"
#include "mole/tip.hpp"

using namespace molesim;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<granular::Vec2> to_vec2(const std::vector<mole::Point2>& p) {
  std::vector<granular::Vec2> v;
  for (const auto& q : p) v.push_back({q.x, q.y});
  return v;
}

mole::TipSpec cone(double a) {
  mole::TipSpec t;
  t.kind = mole::TipKind::Cone;
  t.angle_deg = a;
  return t;
}
mole::TipSpec ogive(int segments = 24) {
  mole::TipSpec t;
  t.kind = mole::TipKind::Ogive;
  t.segments = segments;
  return t;
}
}  // namespace

TEST_CASE("Cone tips: length, area and outline against the closed forms", "[granular][geometry]") {
  const double w = 0.02, H = 0.02;  // paper: 20 mm base width, 20 mm base height
  for (const double a : {120.0, 90.0, 60.0, 45.0, 30.0, 25.0}) {
    const mole::TipSpec t = cone(a);
    const double L = 0.5 * w / std::tan(0.5 * a * kDeg), A = 0.5 * w * L;
    INFO("cone " << a);
    // closed forms evaluated the same way: equal to roundoff (1e-12 relative)
    CHECK(mole::tip_length(t) == Approx(L).epsilon(1e-12));
    CHECK(mole::tip_area(t) == Approx(A).epsilon(1e-12));
    CHECK(mole::point_angle_deg(t) == Approx(a).epsilon(1e-12));
    const auto poly = to_vec2(mole::tip_outline(t, H));
    CHECK(poly.size() == 5);  // apex, base right, top right, top left, base left
    CHECK(granular::polygon_is_convex_ccw(poly));
    // shoelace of 5 vertices of size ~0.05 m: roundoff ~1e-17 m^2 on ~1e-3 m^2
    CHECK(granular::polygon_area(poly) == Approx(A + w * H).epsilon(1e-12));
    // apex at (0, -L), width w
    const auto lo = std::min_element(poly.begin(), poly.end(), [](auto& p, auto& q) { return p.y < q.y; });
    CHECK(lo->x == Approx(0.0).epsilon(0).margin(1e-15));
    CHECK(lo->y == Approx(-L).epsilon(1e-12));
    double hw = 0.0;
    for (const auto& p : poly) hw = std::max(hw, std::abs(p.x));
    CHECK(hw == Approx(0.5 * w).epsilon(1e-12));
    // the bed body built from it carries the same polygon
    const granular::Body b = coupling::make_tip_body(t, H, 0.1, 0.674, 100.0, granular::BodyMotion::Vertical);
    CHECK(granular::polygon_area(b.vertices) == Approx(A + w * H).epsilon(1e-12));
    CHECK(b.edge_mu.size() == b.vertices.size());
    std::printf("[tip cone%g] L = %.4f mm, area = %.4f mm^2\n", a, 1e3 * mole::tip_length(t), 1e6 * mole::tip_area(t));
  }
  // ordering: a sharper cone is longer
  CHECK(mole::tip_length(cone(30)) > mole::tip_length(cone(45)));
  CHECK_THROWS_AS(mole::validate(cone(180.0)), std::invalid_argument);
  CHECK_THROWS_AS(mole::validate(cone(0.0)), std::invalid_argument);
}

TEST_CASE("Ogive tip: paper numbers, convex outline, polygon area converges as 1/segments^2", "[granular][geometry]") {
  const mole::TipSpec t = ogive();
  const double L = mole::tip_length(t), L25 = mole::tip_length(cone(25.0));
  const double shorter = 1.0 - L / L25;
  std::printf("[tip ogive] L = %.4f mm (cone25 %.4f mm, %.2f %% shorter), point angle %.3f deg, area %.4f mm^2\n", 1e3 * L,
              1e3 * L25, 100.0 * shorter, mole::point_angle_deg(t), 1e6 * mole::tip_area(t));
  // paper's numbers (rho = 200 mm, 25 deg base, 20 mm base): L = 32.1 mm (rounding: +-0.05 mm),
  // "30 % shorter" than the 25 deg cone -> 26-30 %, point angle 44.3 deg (+-0.05) ("45 deg" in the paper)
  CHECK(L == Approx(32.1e-3).epsilon(0).margin(0.05e-3));
  CHECK(shorter > 0.26);
  CHECK(shorter < 0.30);
  CHECK(mole::point_angle_deg(t) == Approx(44.3).epsilon(0).margin(0.05));
  // exact check of the angle relation cos(psi_p) = cos(psi_b) - w / (2 rho)
  CHECK(std::cos(0.5 * mole::point_angle_deg(t) * kDeg) == Approx(std::cos(12.5 * kDeg) - 0.01 / 0.2).epsilon(1e-12));

  const double w = 0.02, H = 0.02;
  auto poly_err = [&](int segs) {
    const auto poly = to_vec2(mole::tip_outline(ogive(segs), H));
    REQUIRE(granular::polygon_is_convex_ccw(poly));
    double hw = 0.0, ymin = 0.0;
    for (const auto& p : poly) {
      hw = std::max(hw, std::abs(p.x));
      ymin = std::min(ymin, p.y);
    }
    CHECK(hw == Approx(0.5 * w).epsilon(1e-12));  // half-width 10 mm
    CHECK(ymin == Approx(-L).epsilon(1e-12));     // the point is the polygon's apex
    return mole::tip_area(t) + w * H - granular::polygon_area(poly);
  };
  // The chords cut circular segments off each arc: exactly 2 * s * (rho^2/2) (phi - sin phi) with
  // phi = (psi_p - psi_b)/s, i.e. ~ rho^2 Phi^3 / (6 s^2): error > 0 and ratio 4 per doubling, up to
  // O(phi^2) = 1e-5 corrections.  The exact segment formula is checked to 1e-6 relative (the area
  // difference ~5e-8 m^2 is computed from areas ~8e-4 m^2, roundoff 1e-19 m^2).
  const double Phi = 0.5 * (mole::point_angle_deg(t) - 25.0) * kDeg, rho = t.ogive_radius;
  double prev = 0.0;
  for (const int s : {6, 12, 24, 48, 96}) {
    const double err = poly_err(s), phi = Phi / s;
    const double exact = s * rho * rho * (phi - std::sin(phi));
    std::printf("[tip ogive] segments %3d: area error %.4e m^2 (chord segments %.4e)%s\n", s, err, exact,
                prev > 0 ? (" ratio " + std::to_string(prev / err)).c_str() : "");
    INFO("segments " << s);
    CHECK(err > 0.0);
    CHECK(err == Approx(exact).epsilon(1e-6));
    if (prev > 0.0) CHECK(prev / err == Approx(4.0).epsilon(1e-3));
    prev = err;
  }
  CHECK_THROWS_AS(mole::validate([] { auto o = ogive(); o.ogive_radius = 0.001; return o; }()), std::invalid_argument);
  CHECK_THROWS_AS(mole::validate(ogive(1)), std::invalid_argument);
}
