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

// Polygon helpers used by the tip geometry tests.
double polygon_area(const std::vector<Vec2>& v);
bool polygon_is_convex_ccw(const std::vector<Vec2>& v);

}  // namespace molesim::granular
