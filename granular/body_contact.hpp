#pragma once
// Geometry of a disc against a rigid body (Poeschel & Buchholtz polygon particle, paper Sec. 3.2):
// the overlap is the disc radius minus the distance from the disc centre to the body surface, and
// the normal is the direction from the closest surface point to the disc centre.
#include "granular/model.hpp"

namespace molesim::granular {

struct SurfaceContact {
  bool touching = false;
  double delta = 0.0;      // overlap, > 0 when touching
  double nx = 0.0, ny = 0.0;  // unit normal, body -> disc, body frame
  double px = 0.0, py = 0.0;  // closest surface point, body frame
  int edge = -1;           // polygon edge index (-1 for a circle)
};

// p: disc centre in the body frame; r: disc radius.
SurfaceContact disc_vs_body(const Body& b, double px, double py, double r);

// A polygon's edges with what the contact test needs of each (start a, direction e = next - a, |e|^2,
// |e|), worked out once for many discs: the force stage tests a few hundred discs against the same
// casing every step, and the square root per edge and disc was most of that stage's cost.  The same
// expressions as disc_vs_body computes for itself, so the same numbers.
struct EdgeGeom {
  double ax, ay, ex, ey, len2, len;
};
void body_edges(const Body& b, std::vector<EdgeGeom>& out);
// as disc_vs_body, with the edges from body_edges (empty for a circle)
SurfaceContact disc_vs_body(const Body& b, const std::vector<EdgeGeom>& edges, double px, double py, double r);

// First touch of a straight-down sweep (runs/bed.cpp, place_body): the height of the body's origin at
// which the body, translated straight down with its orientation theta (rad) fixed, first touches the
// disc of radius r whose centre is (dx, y): dx its horizontal offset from the body's origin (the
// periodic minimum image is the caller's), y its height in the same frame as the returned height.
// -infinity when the sweep never touches it.  Circle of radius R: y + sqrt((R + r)^2 - dx^2) for
// |dx| < R + r.  Polygon (any simple polygon, vertices counter-clockwise): the largest of the vertex
// vs circle heights (vertex w with |dx - w_x| <= r: y + sqrt(r^2 - (dx - w_x)^2) - w_y) and the edge vs
// circle heights (the disc centre at distance r on the outward side of the edge's line, with the foot
// of the perpendicular within the edge); every such height is a touching position, and the first touch
// is one of them, so the largest is the first touch.
double first_touch_height(const Body& b, double theta, double dx, double y, double r);

// Polygon helpers used by the tip geometry tests.
double polygon_area(const std::vector<Vec2>& v);
bool polygon_is_convex_ccw(const std::vector<Vec2>& v);

}  // namespace molesim::granular
