#pragma once
// Penetrator tip geometry (paper Sec. 3.2 and Fig. 12), independent of the granular code.
//
// Frame: the x axis across the tip, y along the axis pointing UP (away from the point).  The origin
// is the centre of the tip's BASE, the line where the pointed part meets the straight body; the point
// (apex) is at (0, -length).  The base is the penetrator's reference point for depths (Figs. 10-11).
//
//  * cone (polygon tip): full cone angle alpha, base width w (20 mm in the paper), so the pointed
//    part has length L = (w/2) / tan(alpha/2); above the base a straight body of height H
//    (20 mm "base height" in the paper, the mole's hull length for a mole).
//  * ogive: each flank is a circular arc of radius rho (200 mm) whose tangent makes the half-angle
//    psi_b with the axis at the base (full 25 deg) and meets the axis region at the point; with the
//    half-width fixed at w/2 the point's half-angle follows from cos(psi_p) = cos(psi_b) - w/(2 rho),
//    i.e. 44.3 deg full for the paper's numbers (the paper says 45 deg), and the length is
//    L = rho (sin psi_p - sin psi_b) = 32.1 mm, 29 % shorter than the 25 deg cone (45.1 mm) as the paper
//    says ("30 % shorter").  The arcs are polygonised with `segments` chords per flank.
#include <string>
#include <vector>

namespace molesim::mole {

struct Point2 {
  double x = 0.0, y = 0.0;
};

enum class TipKind { Cone, Ogive };

struct TipSpec {
  TipKind kind = TipKind::Cone;
  double angle_deg = 60.0;            // cone: full angle alpha
  double base_width = 0.02;           // m
  double ogive_radius = 0.2;          // m
  double ogive_base_angle_deg = 25.0; // full angle at the base
  int segments = 24;                  // chords per ogive flank
  std::string name() const;           // "cone60", "ogive"
};

double tip_length(const TipSpec& t);        // m, length of the pointed part (exact)
double tip_area(const TipSpec& t);          // m^2, area of the pointed part (exact, 2D section)
double point_angle_deg(const TipSpec& t);   // full angle at the point (alpha for a cone)
// Convex outline, counter-clockwise: pointed part plus a straight body of height body_height above the base.
std::vector<Point2> tip_outline(const TipSpec& t, double body_height);
// Throws std::invalid_argument naming the field if the spec is impossible.
void validate(const TipSpec& t);

}  // namespace molesim::mole
