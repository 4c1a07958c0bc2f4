// The Spring tangential law (granular/contact_law.hpp: Cundall-Strack, LAMMPS gran/hooke/history)
// against closed forms: the tangential oscillation of a disc on the wall and of two stacked discs (the
// linear ODE solved exactly by a matrix exponential), a block of discs on a slope that sticks below
// tan^-1(mu) and slides above with a = g (sin - mu cos), the slide-to-roll transition with spins, and
// the springs' survival through neighbour-list rebuilds, disc re-ordering and a hand-over to a new
// Simulation.  Every tolerance is derived in the comment next to it.
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "granular/contact_history.hpp"
#include "granular/simulation.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

namespace {

constexpr double kG = 9.81;

BedModel wall_model(TangentialLaw law, double eta_t) {
  BedModel m;
  m.width = 0.1;
  m.gravity = kG;
  m.bottom.kind = BottomKind::Standard;
  m.bottom.y = 0.0;
  m.grain.k = 1e3;  // paper
  m.grain.eta_t = eta_t;
  m.grain.tangential = law;
  return m;
}

}  // namespace

TEST_CASE("spring law: a disc on the wall oscillates tangentially as m x'' = -k_t x - m eta_t x'", "[granular][friction]") {
  // eta_t = 1e3 1/s (the paper's 8e3 overdamps the oscillator: gamma = 4e3 > w = 3.6e3 1/s)
  const BedModel m = wall_model(TangentialLaw::Spring, 1e3);
  const double M = kSmall.mass, kt = m.grain.kt_factor * m.grain.k;
  // at rest on the wall (overlap M g / k): the normal dashpot (loading only) never acts
  const double y0 = kSmall.radius - M * kG / m.grain.k;
  // v0 such that |F_t| <= kt v0/w + M eta_t v0 = 5e-5 N stays below mu M g = 1.45e-4 N: never on the cap
  const double v0 = 5e-4;
  BedState s = make_state({{kSmall, 0.05, y0, v0, 0.0}});
  const double dt = 1e-6;
  Simulation sim(m, {}, s, Integrator::Verlet, dt);
  const double w0 = std::sqrt(kt / M), g = 0.5 * m.grain.eta_t, wd = std::sqrt(w0 * w0 - g * g);
  const double x0 = s.x()[0];
  double worst = 0.0;
  // Verlet: phase error ~ (w dt)^2 t w / 24 and the half-step velocity in the dashpot an O(gamma dt)
  // relative error: over 3 periods (~5e-3 s) both are < 1e-3 of the amplitude v0/w
  const long steps = std::lround(3.0 * 2.0 * std::numbers::pi / wd / dt);
  for (long k = 0; k < steps; ++k) {
    sim.step();
    const double t = s.t;
    const double exact = v0 / wd * std::exp(-g * t) * std::sin(wd * t);
    worst = std::max(worst, std::abs(s.x()[0] - x0 - exact));
  }
  std::printf("[friction] wall oscillator: w %.1f 1/s, amplitude %.3e m, worst error %.3e m\n", wd, v0 / wd, worst);
  CHECK(worst < 1e-3 * v0 / wd);
  // the viscous law (Eq. 4) has no spring: the disc slides on and stops only by the dashpot, never returns
  BedState s2 = make_state({{kSmall, 0.05, y0, v0, 0.0}});
  Simulation sim2(wall_model(TangentialLaw::Viscous, 1e3), {}, s2, Integrator::Verlet, dt);
  for (long k = 0; k < steps; ++k) sim2.step();
  CHECK(s2.x()[0] - 0.05 == Approx(v0 / m.grain.eta_t).epsilon(1e-2));  // x = v0/eta_t (1 - e^{-eta_t t})
}

TEST_CASE("spring law: two stacked discs oscillate as the closed-form two-mass system", "[granular][friction]") {
  // disc A (large) on the wall, disc B (small) on A; both at their static overlaps, so the vertical
  // stays at rest and the horizontal motion is the linear system (slip of B on A: u = x_B - x_A)
  //   m_A x_A'' = -k_tw x_A - m_A eta_t x_A' + k_t u + m_r eta_t u',   m_B x_B'' = -k_t u - m_r eta_t u'
  // solved exactly, X(t) = exp(A t) X(0).
  const BedModel m = wall_model(TangentialLaw::Spring, 1e3);
  const double mA = kLarge.mass, mB = kSmall.mass, mr = mA * mB / (mA + mB);
  const double k = m.grain.k, kt = m.grain.kt_factor * k, et = m.grain.eta_t;
  const double yA = kLarge.radius - (mA + mB) * kG / k;
  const double yB = yA + kLarge.radius + kSmall.radius - mB * kG / k;
  const double v0 = 3e-4;  // B's start; forces stay < 0.4 of the caps mu m_B g, mu (m_A + m_B) g
  BedState s = make_state({{kLarge, 0.05, yA, 0.0, 0.0}, {kSmall, 0.05, yB, v0, 0.0}});
  const double dt = 5e-7;
  Simulation sim(m, {}, s, Integrator::Verlet, dt);
  Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
  A(0, 2) = A(1, 3) = 1.0;
  A(2, 0) = (-kt - kt) / mA;  // wall spring k_tw = kt_factor k (k_factor 1) plus the pair spring
  A(2, 1) = kt / mA;
  A(2, 2) = (-mA * et - mr * et) / mA;
  A(2, 3) = mr * et / mA;
  A(3, 0) = kt / mB;
  A(3, 1) = -kt / mB;
  A(3, 2) = mr * et / mB;
  A(3, 3) = -mr * et / mB;
  const Eigen::Vector4d X0(0.0, 0.0, 0.0, v0);
  double worst = 0.0, amp = 0.0;
  for (long n = 0; n < 8000; ++n) {  // 4 ms: a few periods of both modes (2 pi / w ~ 1.3-2.6 ms)
    sim.step();
    const Eigen::Vector4d X = (A * s.t).exp() * X0;
    const std::size_t a = idx(s, 0), b = idx(s, 1);
    worst = std::max({worst, std::abs(s.x()[a] - 0.05 - X(0)), std::abs(s.x()[b] - 0.05 - X(1))});
    amp = std::max(amp, std::abs(X(1)));
  }
  std::printf("[friction] stacked discs: amplitude %.3e m, worst error %.3e m\n", amp, worst);
  CHECK(amp > 0.5 * v0 / std::sqrt(kt / mB));  // the system did oscillate (not a trivial pass)
  CHECK(worst < 2e-3 * amp);  // Verlet's O((w dt)^2) and O(gamma dt) = 5e-4 relative, as above
}

namespace {

// A row of three small discs on a plane tilted by theta (a static polygon body, k_factor 1), rotation
// off (the discs slide, they cannot roll).  Returns the displacement along the slope over [t1, t2]
// and the acceleration along it from the velocities at t1 and t2.
struct SlopeRun {
  double creep = 0.0, accel = 0.0;
};

SlopeRun slope(TangentialLaw law, double theta, double t1, double t2) {
  BedModel m = wall_model(law, 8e3);  // the paper's eta_t
  m.bottom.y = -1.0;                  // out of the way
  m.width = 0.2;
  const double cs = std::cos(theta), sn = std::sin(theta);
  const double len = 0.06, th = 0.002;
  Body plane;
  plane.name = "slope";
  plane.vertices = {{-len, -th}, {len, -th}, {len, 0.0}, {-len, 0.0}};  // top face at body y = 0
  plane.edge_mu.assign(4, m.grain.mu);
  plane.mass = 1.0;
  plane.motion = BodyMotion::Prescribed;
  plane.k_factor = 1.0;
  plane.gravity = false;
  const double r = kSmall.radius, M = kSmall.mass;
  const double lift = r - M * kG * cs / m.grain.k;  // static overlap of the normal load
  std::vector<DiscInit> d;
  for (int k = 0; k < 3; ++k) {
    const double a = (2 * k - 2) * r;  // along the plane, touching neighbours
    d.push_back({kSmall, 0.1 + a * cs + lift * sn, 0.5 - a * sn + lift * cs, 0.0, 0.0});
  }
  BedState s = make_state(d);
  s.add_body();
  s.body(0)[BX] = 0.1;
  s.body(0)[BY] = 0.5;
  s.body(0)[BTH] = -theta;  // the plane descends towards +x
  const double dt = 2e-6;
  Simulation sim(m, {plane}, s, Integrator::Verlet, dt);
  auto along = [&] {  // mean position and velocity along the downhill direction (cos, -sin)
    double p = 0.0, v = 0.0;
    for (std::size_t i = 0; i < s.n; ++i) {
      p += (s.x()[i] * cs - s.y()[i] * sn) / 3.0;
      v += (s.vx()[i] * cs - s.vy()[i] * sn) / 3.0;
    }
    return std::pair{p, v};
  };
  sim.advance(t1);
  const auto [p1, v1] = along();
  sim.advance(t2 - t1);
  const auto [p2, v2] = along();
  return {p2 - p1, (v2 - v1) / (t2 - t1)};
}

}  // namespace

TEST_CASE("spring law: a block of discs on a slope sticks below atan(mu) and slides above", "[granular][friction]") {
  const double mu = ContactLaw{}.mu, crit = std::atan(mu);  // 34.0 deg
  const double below = crit - 3.0 * std::numbers::pi / 180.0, above = crit + 3.0 * std::numbers::pi / 180.0;
  // below: after 50 ms (the spring's transient, overdamped at 1/gamma ~ 0.25 ms, is long gone) the
  // block must not move: over the next 100 ms less than 1e-9 m (the elastic offset itself is
  // M g sin / k_t = 4e-7 m and constant)
  const SlopeRun stick = slope(TangentialLaw::Spring, below, 0.05, 0.15);
  // the viscous law creeps: M eta_t v = M g sin (body contact: m_r = M), v = g sin / eta_t = 6.3e-4 m/s
  const SlopeRun creep = slope(TangentialLaw::Viscous, below, 0.05, 0.15);
  // above: the block slides with a = g (sin - mu cos) on the Coulomb cap; the dashpot is inside the cap,
  // so only the normal force's tiny oscillation perturbs it: 1 %
  const SlopeRun slide = slope(TangentialLaw::Spring, above, 0.01, 0.05);
  const double a_exact = kG * (std::sin(above) - mu * std::cos(above));
  std::printf("[friction] slope %.1f deg: spring creep %.3e m, viscous creep %.3e m; %.1f deg: a %.4f m/s2 (exact %.4f)\n",
              below * 180 / std::numbers::pi, stick.creep, creep.creep, above * 180 / std::numbers::pi, slide.accel, a_exact);
  CHECK(std::abs(stick.creep) < 1e-9);
  CHECK(creep.creep == Approx(kG * std::sin(below) / 8e3 * 0.1).epsilon(0.02));  // the dashpot is linear: 2 %
  CHECK(slide.accel == Approx(a_exact).epsilon(1e-2));
}

TEST_CASE("spring law with rotation: a sliding disc ends rolling at v0 m r^2/I / (1 + m r^2/I)", "[granular][friction]") {
  // impulse balance: m (v0 - v) = J, I w = J r, rolling v = w r  =>  v = v0 (m r^2/I) / (1 + m r^2/I) = 2/3 v0
  // for the solid disc (I = m r^2 / 2, make_state's inertia factor 0.5)
  BedModel m = wall_model(TangentialLaw::Spring, 8e3);
  m.effects.rotation.enabled = true;
  const double v0 = 0.02;
  BedState s = make_state({{kSmall, 0.05, kSmall.radius - kSmall.mass * kG / m.grain.k, v0, 0.0}});
  Simulation sim(m, {}, s, Integrator::Verlet, 2e-6);
  sim.advance(0.05);  // sliding lasts v0 / (3 mu g) = 1 ms
  const double v = s.vx()[0], slip = s.vx()[0] + s.w()[0] * s.r[0];
  std::printf("[friction] slide to roll: v %.6f m/s (2/3 v0 = %.6f), slip %.2e m/s\n", v, 2.0 / 3.0 * v0, slip);
  // the normal force's own oscillation and the spring's stick transient exchange ~1e-4 of the momentum
  CHECK(v == Approx(2.0 / 3.0 * v0).epsilon(1e-3));
  CHECK(std::abs(slip) < 1e-6);
}

TEST_CASE("spring law: springs survive rebuilds and re-ordering, and travel with the state", "[granular][friction]") {
  // A disc pressed on the wall by gravity holds a tangential spring; many neighbour-list rebuilds (the
  // skin set tiny so the list expires every step) with discs re-ordered must not change the trajectory,
  // and a second Simulation on the same state must pick the springs up where the first left them.
  auto run = [](double skin, bool hand_over) {
    BedModel m = wall_model(TangentialLaw::Spring, 1e3);
    m.skin = skin;
    std::vector<DiscInit> d;
    // two stacked columns of two discs (pair + wall springs), far enough apart to be re-ordered by cell
    for (int c = 0; c < 2; ++c) {
      const double x = 0.02 + 0.05 * c;
      const double yA = kLarge.radius - (kLarge.mass + kSmall.mass) * kG / m.grain.k;
      d.push_back({kLarge, x, yA, 0.0, 0.0});
      d.push_back({kSmall, x, yA + kLarge.radius + kSmall.radius - kSmall.mass * kG / m.grain.k, 3e-4 * (c + 1), 0.0});
    }
    BedState s = make_state(d);
    {
      Simulation sim(m, {}, s, Integrator::Verlet, 5e-7);
      sim.advance(5e-4);
      if (!hand_over) sim.advance(5e-4);
    }
    if (hand_over) {
      CHECK(!s.spring_xi.empty());  // the first Simulation left its springs in the state
      Simulation sim(m, {}, s, Integrator::Verlet, 5e-7);
      sim.advance(5e-4);
    }
    std::vector<double> x(4);
    for (std::uint32_t o = 0; o < 4; ++o) x[o] = s.x()[idx(s, o)];
    return x;
  };
  const auto ref = run(0.5e-3, false);
  const auto tiny = run(1e-12, false);   // a rebuild every step
  const auto handed = run(0.5e-3, true);  // the springs through BedState::spring_*
  for (int o = 0; o < 4; ++o) {
    // the same arithmetic in a different pair order: rounding only (1e-15 m); without the carry the
    // springs restart at 0 and the discs lie ~1e-7 m elsewhere
    CHECK(tiny[o] == Approx(ref[o]).margin(1e-13));
    CHECK(handed[o] == Approx(ref[o]).margin(1e-13));
  }
}

TEST_CASE("spring law, projected frame: the factor is n_old . n_new of the line of centres", "[granular][friction]") {
  // a contact whose line of centres (length 1.4 mm) turns by 0.02 rad in a step, moving radially too
  const double d0 = 1.4e-3, d1 = 1.41e-3, a0 = 0.3, a1 = 0.32;
  const double ox = d0 * std::cos(a0), oy = d0 * std::sin(a0), rx = d1 * std::cos(a1), ry = d1 * std::sin(a1);
  // exact to rounding: cos(0.02), whatever the radial motion (r_old = r - dr dt)
  CHECK(projection_factor(rx, ry, d1, rx - ox, ry - oy) == Approx(std::cos(a1 - a0)).epsilon(1e-14));
  CHECK(projection_factor(rx, ry, d1, 0.0, 0.0) == Approx(1.0).epsilon(1e-15));  // no motion: no turn
}
