#include "mole/tip.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace molesim::mole {

namespace {
constexpr double deg = std::numbers::pi / 180.0;
double psi_b(const TipSpec& t) { return 0.5 * t.ogive_base_angle_deg * deg; }
double psi_p(const TipSpec& t) { return std::acos(std::cos(psi_b(t)) - 0.5 * t.base_width / t.ogive_radius); }
}  // namespace

std::string TipSpec::name() const {
  if (kind == TipKind::Ogive) return "ogive";
  std::ostringstream os;
  os << "cone" << angle_deg;
  return os.str();
}

void validate(const TipSpec& t) {
  if (!(t.base_width > 0.0)) throw std::invalid_argument("tip base_width must be > 0");
  if (t.kind == TipKind::Cone) {
    if (!(t.angle_deg > 0.0 && t.angle_deg < 180.0)) throw std::invalid_argument("tip angle_deg must be in (0, 180)");
  } else {
    if (!(t.ogive_base_angle_deg > 0.0 && t.ogive_base_angle_deg < 180.0))
      throw std::invalid_argument("ogive base angle must be in (0, 180)");
    const double c = std::cos(psi_b(t)) - 0.5 * t.base_width / t.ogive_radius;
    if (!(c > -1.0 && c < std::cos(psi_b(t)))) throw std::invalid_argument("ogive radius too small for the base width");
    if (t.segments < 2) throw std::invalid_argument("ogive segments must be >= 2");
  }
}

double tip_length(const TipSpec& t) {
  if (t.kind == TipKind::Cone) return 0.5 * t.base_width / std::tan(0.5 * t.angle_deg * deg);
  return t.ogive_radius * (std::sin(psi_p(t)) - std::sin(psi_b(t)));
}

double point_angle_deg(const TipSpec& t) {
  return t.kind == TipKind::Cone ? t.angle_deg : 2.0 * psi_p(t) / deg;
}

double tip_area(const TipSpec& t) {
  if (t.kind == TipKind::Cone) return 0.5 * t.base_width * tip_length(t);
  // area = 2 * int x dy, x(psi) = rho (cos psi - cos psi_p), dy = rho cos psi dpsi over [psi_b, psi_p]
  const double r = t.ogive_radius, a = psi_b(t), b = psi_p(t), cp = std::cos(b);
  auto F = [&](double p) { return 0.5 * (p + std::sin(p) * std::cos(p)) - cp * std::sin(p); };
  return 2.0 * r * r * (F(b) - F(a));
}

std::vector<Point2> tip_outline(const TipSpec& t, double body_height) {
  validate(t);
  const double L = tip_length(t), hw = 0.5 * t.base_width;
  std::vector<Point2> right;  // from the point to the base, right flank
  if (t.kind == TipKind::Cone) {
    right.push_back({0.0, -L});
    right.push_back({hw, 0.0});
  } else {
    const double r = t.ogive_radius, pb = psi_b(t), pp = psi_p(t);
    for (int k = 0; k <= t.segments; ++k) {
      const double p = pp + (pb - pp) * k / t.segments;
      right.push_back({r * (std::cos(p) - std::cos(pp)), -L + r * (std::sin(pp) - std::sin(p))});
    }
    right.back() = {hw, 0.0};
  }
  std::vector<Point2> v = right;  // CCW: point, right flank up to the base, body, left flank down
  v.push_back({hw, body_height});
  v.push_back({-hw, body_height});
  for (std::size_t k = right.size() - 1; k >= 1; --k) v.push_back({-right[k].x, right[k].y});
  return v;
}

}  // namespace molesim::mole
