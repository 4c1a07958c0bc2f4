#pragma once
// Geometry of a disc against a rigid body (Poeschel & Buchholtz polygon particle, paper Sec. 3.2):
// the overlap is the disc radius minus the distance from the disc centre to the body surface, and
// the normal is the direction from the closest surface point to the disc centre.
#include <cmath>
#include <vector>

#include "granular/contact_law.hpp"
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

// One disc against one body: the whole grain-body contact (geometry, Eq. 3 with k = k_factor k, Eq. 4 or
// the spring law with k_t = kt_factor k), as the native force stage and the LAMMPS engine's body stage
// (coupling/lammps_bed.cpp) both evaluate it, so that the two engines share the law bit for bit.
struct BodyKinematics {  // the body's pose and velocity at the force evaluation, with what the law needs
  double X, Y, W;          // position (m), angular velocity (rad/s)
  double VX, VY;           // velocity (m/s)
  double cs, sn;           // cos, sin of its angle
  double k, ktb;           // normal and tangential stiffness of its contacts (N/m)
  double inv_mb;           // 1/mass, 0 for a prescribed body
};
struct DiscAtBody {        // the disc, its position relative to the body's origin (periodic image taken)
  double dxw, dyw;         // m, world frame
  double vx, vy, om, r;    // m/s, rad/s, m (om = 0 unless rotation is on)
  double inv_m;            // 1/kg
};
struct DiscBodyForce {
  bool touching = false;
  double fx = 0.0, fy = 0.0;  // N, on the disc (world); the body gets -(fx, fy)
  double tq_disc = 0.0;       // N m, on the disc (rotation on)
  double tq_body = 0.0;       // N m, on the body about its origin
};
// xi: the contact's spring (Spring law; read and written; reset to 0 when the disc does not touch).
// dts: the step (the spring's advance).  rot: the rotation effect is on.
inline DiscBodyForce disc_body_force(const ContactLaw& c, bool rot, const Body& body, const std::vector<EdgeGeom>& edges,
                                     const BodyKinematics& bk, const DiscAtBody& d, double& xi, double dts) {
  DiscBodyForce out;
  const double cs = bk.cs, sn = bk.sn;
  // into the body frame: R(-TH)
  const double px = cs * d.dxw + sn * d.dyw, py = -sn * d.dxw + cs * d.dyw;
  const SurfaceContact sc = disc_vs_body(body, edges, px, py, d.r);
  const bool sp = c.spring();
  if (!sc.touching) {
    if (sp) xi = 0.0;
    return out;
  }
  const double nx = cs * sc.nx - sn * sc.ny, ny = sn * sc.nx + cs * sc.ny;  // world, body -> disc
  const double cx = cs * sc.px - sn * sc.py, cy = sn * sc.px + cs * sc.py;  // contact arm
  const double vbx = bk.VX - bk.W * cy, vby = bk.VY + bk.W * cx;  // body point velocity
  double vdx = d.vx, vdy = d.vy;
  if (rot) {  // disc contact point at -r n: omega x (-r n) = omega r (ny, -nx)
    vdx += d.om * d.r * ny;
    vdy -= d.om * d.r * nx;
  }
  const double rvx = vbx - vdx, rvy = vby - vdy;
  const double vn = rvx * nx + rvy * ny;       // body approaching the disc: loading
  const double vt = -(rvx * -ny + rvy * nx);   // slip of the disc relative to the body along t
  const double mr = 1.0 / (d.inv_m + bk.inv_mb);
  const double mu = sc.edge >= 0 ? body.edge_mu[static_cast<std::size_t>(sc.edge)] : body.circle_mu;
  const double fn = normal_force(c, bk.k, mr, sc.delta, vn);
  double ft;  // on the disc along t
  if (sp) {
    // Projected frame: the normal turns with the body (edges) or, on a circle, as the line of centres
    double turn = 1.0;
    if (c.frame == SpringFrame::Projected) {
      if (body.vertices.empty()) {  // a circle: the line of centres body -> disc, moved by (v_i - V) dt
        turn = projection_factor(d.dxw, d.dyw, std::hypot(d.dxw, d.dyw), (d.vx - bk.VX) * dts, (d.vy - bk.VY) * dts);
      } else {  // an edge: its normal turns with the body, by W dt
        turn = std::cos(bk.W * dts);
      }
    }
    ft = tangential_spring(mu, c.eta_t, bk.ktb, 1.0 / bk.ktb, mr, fn, vt, turn * xi + vt * dts, xi, c.tensile_cap());
  } else {
    ft = tangential_force(mu, c.eta_t, mr, fn, vt, c.tensile_cap());
  }
  out.touching = true;
  out.fx = fn * nx - ft * ny;
  out.fy = fn * ny + ft * nx;
  if (rot) out.tq_disc = -d.r * ft;  // (-r n) x (ft t) = -r ft, since n x t = 1
  out.tq_body = -(cx * out.fy - cy * out.fx);
  return out;
}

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
