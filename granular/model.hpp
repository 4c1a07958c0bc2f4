#pragma once
// The immutable part of a granular simulation (MuJoCo's "model"): parameters that do not change
// while the bed evolves.  The mutable part is BedState (state.hpp).
#include <cstddef>
#include <string>
#include <vector>

#include "granular/contact_law.hpp"
#include "granular/effects.hpp"

namespace molesim::granular {

struct Vec2 {
  double x = 0.0, y = 0.0;
};

// One kind of disc of the bidisperse sand.  Masses are the paper's "3D-equivalent" masses
// (Sec. 3.2): a 2D disc carries the mass of the composite 3D grain it stands for.
struct Species {
  double radius = 0.0;  // m
  double mass = 0.0;    // kg
};

// Bottom boundary.  Left/right are always periodic (Sec. 3.2); the top is open.
enum class BottomKind { Standard, Absorbing };

struct BottomWall {
  BottomKind kind = BottomKind::Absorbing;
  double y = 0.0;          // m, wall plane
  double k_factor = 1.0;   // standard wall: stiffness k_factor * grain k (reflecting_bottom effect)
  // Absorbing wall, Eq. 10: F = (k_w*delta + m*eta_n*v_n)*theta(v_n), k_w = 1 N/m (paper): the wall
  // pushes only while the disc moves into it.  On its own Eq. 10 cannot carry a bed at rest
  // (theta(0) = 0, so a resting disc feels no force and sinks at v = weight/(m*eta_n)).  We therefore
  // add, as the classical viscous (Lysmer-Kuhlemeyer) absorbing boundary does, the STATIC reaction
  // of each bottom disc, frozen when the absorbing wall is switched on (BedState::wall_preload),
  // plus an elastic backstop (grain k) for overlaps beyond backstop_fraction*radius so that a disc
  // that arrives later cannot sink through.  A resting bed therefore stays at rest, a downgoing
  // wave meets only the dashpot (no spring to send it back), see docs/physics.md.
  double k_absorb = 1.0;          // N/m (Eq. 10's k)
  double backstop_fraction = 0.1; // of the disc radius
};

// A rigid body in the bed: a penetrator tip (convex polygon) or a disc/ball projectile (circle).
enum class BodyMotion {
  Vertical,    // default: moves along y only (the paper's penetrator falls straight)
  Free,        // planar rigid motion: x, y and rotation
  Prescribed,  // kinematics set from outside every step (the mole coupling drives the casing)
};

struct Body {
  std::string name;
  std::vector<Vec2> vertices;  // convex polygon, counter-clockwise, body frame; empty for a circle
  std::vector<double> edge_mu; // friction coefficient of edge i (vertices[i] -> vertices[i+1])
  double circle_radius = 0.0;  // > 0 for a disc/ball projectile
  double circle_mu = 0.674;
  double mass = 0.1;           // kg
  double inertia = 1e-5;       // kg m^2 (used for BodyMotion::Free)
  BodyMotion motion = BodyMotion::Vertical;
  double k_factor = 100.0;     // tip-grain stiffness = k_factor * grain k (paper: "two orders higher")
  bool gravity = true;         // gravity acts on the body
  // Tether drag effect: F = -drag_force tanh(|v|/drag_vreg) v/|v| (granular/effect_tether_drag.hpp),
  // applied by the Simulation to Vertical/Free bodies with the body velocity of every force
  // evaluation; a Prescribed body's drag is applied by whoever prescribes its motion.
  double drag_force = 0.0;     // N (0: off)
  double drag_vreg = 1e-3;     // m/s
  double bounding_radius() const;
};

struct BedModel {
  double width = 0.25;     // m, periodic in x over [0, width)
  double gravity = 9.81;   // m/s^2, acts in -y
  ContactLaw grain;        // grain-grain law (Eq. 3/4); also grain-wall, and tip-grain with k scaled
  BottomWall bottom;
  Effects effects;
  double skin = 0.5e-3;    // m, Verlet skin of the grain neighbour list (docs/performance.md)
  double body_skin = 2e-3; // m, skin of the body-grain candidate lists
};

}  // namespace molesim::granular
