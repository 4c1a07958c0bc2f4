#include "granular/body_contact.hpp"

#include <algorithm>
#include <cmath>
#include <vector>
#include <limits>

namespace molesim::granular {

void body_edges(const Body& b, std::vector<EdgeGeom>& out) {
  const auto& v = b.vertices;
  const std::size_t m = v.size();
  out.resize(m);
  for (std::size_t e = 0; e < m; ++e) {
    const Vec2& a = v[e];
    const Vec2& q = v[(e + 1) % m];
    const double ex = q.x - a.x, ey = q.y - a.y;
    const double len2 = ex * ex + ey * ey;
    out[e] = {a.x, a.y, ex, ey, len2, std::sqrt(len2)};
  }
}

SurfaceContact disc_vs_body(const Body& b, double px, double py, double r) {
  if (b.vertices.empty()) return disc_vs_body(b, {}, px, py, r);
  std::vector<EdgeGeom> edges;
  body_edges(b, edges);
  return disc_vs_body(b, edges, px, py, r);
}

SurfaceContact disc_vs_body(const Body& b, const std::vector<EdgeGeom>& edges, double px, double py, double r) {
  SurfaceContact c;
  if (b.vertices.empty()) {  // circle
    const double d = std::sqrt(px * px + py * py);
    const double delta = b.circle_radius + r - d;
    if (delta <= 0.0 || d <= 0.0) return c;
    c.touching = true;
    c.delta = delta;
    c.nx = px / d;
    c.ny = py / d;
    c.px = c.nx * b.circle_radius;
    c.py = c.ny * b.circle_radius;
    return c;
  }
  const auto& v = b.vertices;
  const std::size_t m = v.size();
  bool inside = true;
  double best_d2 = std::numeric_limits<double>::max();
  double best_sd = -std::numeric_limits<double>::max();  // signed distance to the least-penetrated edge
  int best_edge = -1, deep_edge = -1;
  double bx = 0, by = 0;
  for (std::size_t e = 0; e < m; ++e) {
    const EdgeGeom& g = edges[e];
    const double ex = g.ex, ey = g.ey, len2 = g.len2;
    const Vec2 a{g.ax, g.ay};
    // outward normal of a CCW polygon edge: (ey, -ex)/len
    const double len = g.len;
    const double sd = ((px - a.x) * ey - (py - a.y) * ex) / len;
    if (sd > 0.0) inside = false;
    if (sd > best_sd) { best_sd = sd; deep_edge = static_cast<int>(e); }
    double t = ((px - a.x) * ex + (py - a.y) * ey) / len2;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    const double cx = a.x + t * ex, cy = a.y + t * ey;
    const double d2 = (px - cx) * (px - cx) + (py - cy) * (py - cy);
    if (d2 < best_d2) { best_d2 = d2; best_edge = static_cast<int>(e); bx = cx; by = cy; }
  }
  if (!inside) {
    const double d = std::sqrt(best_d2);
    if (d >= r || d <= 0.0) return c;
    c.touching = true;
    c.delta = r - d;
    c.nx = (px - bx) / d;
    c.ny = (py - by) / d;
    c.px = bx;
    c.py = by;
    c.edge = best_edge;
    return c;
  }
  // Centre inside the body (a very deep, non-physical overlap): push out through the nearest edge.
  const Vec2& a = v[static_cast<std::size_t>(deep_edge)];
  const Vec2& q = v[(static_cast<std::size_t>(deep_edge) + 1) % m];
  const double ex = q.x - a.x, ey = q.y - a.y;
  const double len = std::sqrt(ex * ex + ey * ey);
  c.touching = true;
  c.nx = ey / len;
  c.ny = -ex / len;
  c.delta = r - best_sd;
  c.px = px - best_sd * c.nx;
  c.py = py - best_sd * c.ny;
  c.edge = deep_edge;
  return c;
}

double first_touch_height(const Body& b, double theta, double dx, double y, double r) {
  double best = -std::numeric_limits<double>::infinity();
  if (b.vertices.empty()) {
    const double R = b.circle_radius + r;
    if (std::abs(dx) < R) best = y + std::sqrt(R * R - dx * dx);
    return best;
  }
  const double c = std::cos(theta), s = std::sin(theta);
  const std::size_t m = b.vertices.size();
  std::vector<Vec2> w(m);
  for (std::size_t k = 0; k < m; ++k) w[k] = {c * b.vertices[k].x - s * b.vertices[k].y, s * b.vertices[k].x + c * b.vertices[k].y};
  for (std::size_t k = 0; k < m; ++k) {  // vertex vs circle: the vertex lands on the disc's upper arc
    const double d = dx - w[k].x;
    if (std::abs(d) <= r) best = std::max(best, y + std::sqrt(r * r - d * d) - w[k].y);
  }
  for (std::size_t k = 0; k < m; ++k) {  // edge vs circle: the disc centre at distance r outside the edge
    const Vec2& a = w[k];
    const Vec2& q = w[(k + 1) % m];
    const double ex = q.x - a.x, ey = q.y - a.y;
    const double len = std::sqrt(ex * ex + ey * ey);
    if (len <= 0.0) continue;
    const double nx = ey / len, ny = -ex / len;  // outward normal of a CCW edge
    if (ny > -1e-12) continue;  // an edge facing sideways or up is never the first to land on a disc
    // (dx - a_x, y - (Y + a_y)) . n = r  ->  Y
    const double Y = ((dx - a.x) * nx + (y - a.y) * ny - r) / ny;
    // foot of the perpendicular, relative to a (at height Y + a_y), along the edge
    const double fx = dx - r * nx - a.x, fy = y - r * ny - (Y + a.y);
    const double t = (fx * ex + fy * ey) / (len * len);
    if (t >= 0.0 && t <= 1.0) best = std::max(best, Y);
  }
  return best;
}

double polygon_area(const std::vector<Vec2>& v) {
  double a = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec2& p = v[i];
    const Vec2& q = v[(i + 1) % v.size()];
    a += p.x * q.y - q.x * p.y;
  }
  return 0.5 * a;
}

bool polygon_is_convex_ccw(const std::vector<Vec2>& v) {
  const std::size_t m = v.size();
  if (m < 3) return false;
  for (std::size_t i = 0; i < m; ++i) {
    const Vec2& a = v[i];
    const Vec2& b = v[(i + 1) % m];
    const Vec2& c = v[(i + 2) % m];
    const double cross = (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
    if (cross < -1e-15) return false;
  }
  return polygon_area(v) > 0.0;
}

}  // namespace molesim::granular
