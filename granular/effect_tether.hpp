#pragma once
// Tether-drag effect: a force of constant magnitude F opposing the body's velocity, smoothed near rest,
//   F_drag = -F tanh(|v| / v_reg) v / |v|,
// a cable dragged behind the penetrator (Coulomb friction of the tether in its borehole or on the
// surface).  tanh keeps the force continuous through v = 0 so that an explicit step cannot make a
// resting body chatter: its slope F / v_reg is a damping rate F / (m v_reg), stable while
// dt F / (m v_reg) < 2 (checked by the Simulation; 0.15 for the 100 g penetrator at the defaults and
// dt = 30 us, 1.3 for the 11.2 g steel ball).
#include <cmath>

#include "granular/model.hpp"

namespace molesim::granular {

inline Vec2 tether_drag(double force, double v_reg, double vx, double vy) {
  const double v = std::hypot(vx, vy);
  if (!(force > 0.0) || v == 0.0) return {0.0, 0.0};
  const double mag = force * std::tanh(v / v_reg);
  return {-mag * vx / v, -mag * vy / v};
}

}  // namespace molesim::granular
