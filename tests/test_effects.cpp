// Switchable effects, each tested on its own.  Rotation (paper Eq. 8 with the omega x r term of Eq. 2).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "granular/simulation.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

namespace {
// One small disc resting on the standard wall at its static overlap, sliding at vx0.
BedState slider(const BedModel& m, double vx0) {
  const double delta = kSmall.mass * m.gravity / m.grain.k;
  return make_state({{kSmall, 0.01, kSmall.radius - delta, vx0, 0.0}});
}
}  // namespace

TEST_CASE("rotation effect: a sliding disc ends rolling at 2/3 of its speed", "[granular][effects]") {
  BedModel m;
  m.width = 0.02;
  m.bottom.kind = BottomKind::Standard;
  m.effects.rotation.enabled = true;  // I = 0.5 m r^2
  const double v0 = 0.1;
  BedState s = slider(m, v0);
  Simulation sim(m, {}, s, Integrator::RK4, 2e-6);
  sim.advance(0.02);  // slip ends after v0 / (3 mu g) = 5 ms; then the viscous branch removes the rest
  const double v = s.vx()[0], w = s.w()[0], r = s.r[0];
  std::printf("[rolling] v/v0 = %.6f (2/3 = %.6f), slip v + w r = %.3g m/s\n", v / v0, 2.0 / 3.0, v + w * r);
  // Friction at the contact point exerts no torque about it, so m v r + I w is conserved:
  // v_f = v0 m r^2 / (m r^2 + I) = 2/3 v0.  The friction torque uses the radius r while the contact point
  // sits r - delta below the centre (delta/r = 4e-4): tolerance 1e-3 relative.
  CHECK(v / v0 == Approx(2.0 / 3.0).epsilon(1e-3));
  // rolling without slipping: bottom point at rest (w < 0: clockwise for motion along +x)
  CHECK(std::abs(v + w * r) < 1e-6 * v0);
  CHECK(w < 0.0);
}

TEST_CASE("rotation effect off (the paper's default): no spin, the disc slides to rest", "[granular][effects]") {
  BedModel m;
  m.width = 0.02;
  m.bottom.kind = BottomKind::Standard;
  BedState s = slider(m, 0.1);
  Simulation sim(m, {}, s, Integrator::RK4, 2e-6);
  sim.advance(0.03);  // Coulomb stop after v0 / (mu g) = 15 ms
  CHECK(s.w()[0] == 0.0);
  CHECK(std::abs(s.vx()[0]) < 1e-9);
}
