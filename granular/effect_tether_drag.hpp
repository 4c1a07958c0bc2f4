#pragma once
// Tether-drag effect: a force of constant magnitude F opposing the body's velocity, smoothed near rest,
//   F_drag = -F tanh(|v| / v_reg) v / |v|,
// a cable dragged behind the penetrator (Coulomb friction of the tether in its borehole or on the
// surface).  tanh keeps the force continuous through v = 0 so that an explicit step cannot make a
// resting body chatter: its slope F / v_reg is a damping rate F / (m v_reg), stable while
// dt F / (m v_reg) < 2 (checked by the Simulation for its bodies and by the hammering run for the
// casing; 0.15 for the 100 g penetrator at the defaults and dt = 30 us, 1.3 for the 11.2 g steel ball).
// Hook: Body::drag_force / drag_vreg, applied by Simulation::body_derivatives to vertical and free
// bodies at every force evaluation; a prescribed body's drag is applied by whoever prescribes its
// motion (the mole's casing: runs/hammer.cpp, along the casing axis).  Energy: none (dissipative; the
// hammering run books its work as work_tether_drag).  Scenario side: scenarios/effects/tether_drag.cpp.
#include <cmath>

#include "granular/model.hpp"

namespace molesim::granular {

// F tanh(v / v_reg): the magnitude of the drag at speed v >= 0, odd in v (the drag along a line at
// signed velocity v is its negative).
inline double tether_drag_magnitude(double force, double v_reg, double v) { return force * std::tanh(v / v_reg); }

inline Vec2 tether_drag(double force, double v_reg, double vx, double vy) {
  const double v = std::hypot(vx, vy);
  if (!(force > 0.0) || v == 0.0) return {0.0, 0.0};
  const double mag = tether_drag_magnitude(force, v_reg, v);
  return {-mag * vx / v, -mag * vy / v};
}

// The near-rest damping number dt F / (m v_reg) (stable below 2), and the smallest stable v_reg.
inline double tether_drag_rate(double dt, double force, double mass, double v_reg) { return dt * force / (mass * v_reg); }
inline double tether_drag_min_vreg(double dt, double force, double mass) { return dt * force / (2.0 * mass); }

}  // namespace molesim::granular
