// Integrator tests (granular/simulation.cpp): energy conservation with dissipation off, and the
// convergence order of RK4 (4) and velocity Verlet (2).  Tolerances are derived in the comments.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "granular/deposition.hpp"
#include "granular/simulation.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

namespace {

ContactLaw conservative_law() {
  ContactLaw c;
  c.eta_n = 0.0;
  c.eta_t = 0.0;
  c.mu = 0.0;
  return c;
}

const char* name(Integrator i) { return i == Integrator::RK4 ? "RK4" : "Verlet"; }

}  // namespace

TEST_CASE("Energy is conserved with damping and friction off (200-disc agitated bed, both integrators)",
          "[granular][integrator]") {
  // 200 deposited paper discs on a standard wall, gravity on, each given a random velocity of up to
  // 5 cm/s, so that the bed is a dense agitated packing: ~ every disc collides many times in 0.1 s.
  DepositionParams dp;
  dp.width = 0.03;
  dp.species = {kSmall, kLarge};
  dp.fractions = {0.5, 0.5};
  dp.particles = 200;
  dp.seed = 7;
  const BedState bed0 = deposit(dp);
  BedModel m;
  m.width = dp.width;
  m.grain = conservative_law();
  m.bottom.kind = BottomKind::Standard;
  const double dt = 1e-5;
  const double w0 = std::sqrt(m.grain.k / (0.5 * kSmall.mass));  // stiffest pair (small-small): 9535 /s
  const long steps = 10'000;
  auto agitated = [&] {
    BedState s = bed0;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-0.05, 0.05);
    for (std::size_t i = 0; i < s.n; ++i) {
      s.vx()[i] = u(rng);
      s.vy()[i] = u(rng);
    }
    return s;
  };
  struct Run {
    double worst, scale;
  };
  auto run = [&](const BedModel& model, Integrator integ) {
    BedState s = agitated();
    Simulation sim(model, {}, s, integ, dt);
    const double e0 = sim.kinetic_energy() + sim.potential_energy() + sim.elastic_energy();
    Run r{0.0, 0.0};
    for (long k = 0; k < steps; ++k) {
      sim.step();
      if (k % 10 == 9) {
        const double ke = sim.kinetic_energy(), el = sim.elastic_energy();
        r.scale = std::max(r.scale, ke + el);
        r.worst = std::max(r.worst, std::abs(ke + sim.potential_energy() + el - e0));
      }
    }
    return r;
  };
  // Bound: the energy error of a second-order scheme on a contact of frequency w0 oscillates with
  // relative amplitude (w0 dt)^2/4 of the energy in the contact (harmonic oscillator: Verlet's shadow
  // energy differs from H by a factor 1 - (w0 dt)^2/4 on the potential part), with no secular drift.
  // E_scale = max(KE + elastic) bounds the energy that sits in contacts.  RK4 is 4th order between
  // contact events, but the Hookean force has a kink at delta = 0 that makes each contact start/end
  // locally second order, so it is held to the same bound (it does ~2x better).
  // With w0 dt = 0.095 the bound is 2.3e-3 E_scale; the paper's damping loses ~ all of E_scale.
  const double bound = 0.25 * (w0 * dt) * (w0 * dt);
  for (const auto integ : {Integrator::Verlet, Integrator::RK4}) {
    const Run r = run(m, integ);
    std::printf("[energy %s] E_scale = max(KE+elastic) %.4e J, max |E-E0| = %.3e J = %.3e E_scale (bound %.3e) over %ld steps\n",
                name(integ), r.scale, r.worst, r.worst / r.scale, bound, steps);
    INFO(name(integ));
    CHECK(r.worst / r.scale < bound);
  }
  // The same run with the paper's dissipation (eta_n, eta_t, mu) must violate the bound by far:
  BedModel damped = m;
  damped.grain = ContactLaw{};
  const Run d = run(damped, Integrator::Verlet);
  std::printf("[energy damped Verlet] max |E-E0| = %.3e E_scale\n", d.worst / d.scale);
  CHECK(d.worst / d.scale > 10.0 * bound);
}

namespace {

// A small paper disc resting on the standard wall (gravity on, eta = mu = 0), displaced by A = half
// its static overlap delta_eq = m g / k: it never leaves the wall, so it is an exact linear oscillator
// y = y_eq + A cos(w0 t), w0 = sqrt(k/m), a smooth problem where each integrator shows its true order.
// Returns the state error |(dy/A, dv/(A w0))| after 5 periods.
double oscillator_error(Integrator integ, int steps_per_period) {
  BedModel m;
  m.width = 0.02;
  m.grain = conservative_law();
  m.bottom.kind = BottomKind::Standard;
  const double d_eq = kSmall.mass * m.gravity / m.grain.k, A = 0.5 * d_eq;
  const double y_eq = kSmall.radius - d_eq, w0 = std::sqrt(m.grain.k / kSmall.mass);
  const double period = 2.0 * std::numbers::pi / w0, dt = period / steps_per_period;
  BedState s = make_state({{kSmall, 0.01, y_eq + A, 0.0, 0.0}});
  Simulation sim(m, {}, s, integ, dt);
  const long n = 5L * steps_per_period;
  for (long k = 0; k < n; ++k) sim.step();
  const double t = static_cast<double>(n) * dt;
  const double ey = (s.y()[0] - (y_eq + A * std::cos(w0 * t))) / A;
  const double ev = (s.vy()[0] + A * w0 * std::sin(w0 * t)) / (A * w0);
  return std::hypot(ey, ev);
}

// Elastic (eta = 0) head-on collision of a small and a large disc in free space at 0.5 m/s relative
// speed, run for 5e-4 s (contact ~2.9e-4 s, then free flight): relative velocity and separation at the end.
struct PairEnd {
  double dv, dx;
};
PairEnd elastic_pair(Integrator integ, double dt) {
  BedModel m = free_space_model();
  m.grain = conservative_law();
  const double M = kSmall.mass + kLarge.mass, v0 = 0.5;
  const double xa = 0.05, xb = xa + kSmall.radius + kLarge.radius + 1e-5;  // 10 um gap: contact at t = 2e-5 s
  BedState s = make_state({{kSmall, xa, 1.0, v0 * kLarge.mass / M, 0.0}, {kLarge, xb, 1.0, -v0 * kSmall.mass / M, 0.0}});
  Simulation sim(m, {}, s, integ, dt);
  const long n = std::lround(5e-4 / dt);
  for (long k = 0; k < n; ++k) sim.step();
  const std::size_t a = idx(s, 0), b = idx(s, 1);
  return {s.vx()[b] - s.vx()[a], wrap_dx(s.x()[b] - s.x()[a], m.width)};
}

}  // namespace

TEST_CASE("RK4 is 4th order and Verlet 2nd order on a disc oscillating on the wall", "[granular][integrator]") {
  // Smooth linear oscillator, exact solution known.  Leading error terms after N steps of w0 h:
  // RK4 phase error N (w0 h)^5 / 120, Verlet phase error N (w0 h)^3 / 24 (amplitude errors are of
  // higher order); halving h multiplies the error by 1/16 resp. 1/4, up to relative corrections
  // O((w0 h)^2) = 1.6 % at 50 steps per period -> ratios within 5 % of 16 and 4.
  const double rk[3] = {oscillator_error(Integrator::RK4, 50), oscillator_error(Integrator::RK4, 100), oscillator_error(Integrator::RK4, 200)};
  const double vv[3] = {oscillator_error(Integrator::Verlet, 50), oscillator_error(Integrator::Verlet, 100), oscillator_error(Integrator::Verlet, 200)};
  std::printf("[order RK4] oscillator error at 50/100/200 steps per period: %.4e %.4e %.4e, ratios %.3f %.3f\n", rk[0], rk[1], rk[2],
              rk[0] / rk[1], rk[1] / rk[2]);
  std::printf("[order Verlet] oscillator error at 50/100/200 steps per period: %.4e %.4e %.4e, ratios %.3f %.3f\n", vv[0], vv[1], vv[2],
              vv[0] / vv[1], vv[1] / vv[2]);
  for (int i = 0; i < 2; ++i) {
    CHECK(rk[i] / rk[i + 1] == Approx(16.0).epsilon(0.05));
    CHECK(vv[i] / vv[i + 1] == Approx(4.0).epsilon(0.05));
  }
  // and the size of the error is the leading term (5 % for the higher-order corrections)
  const double wh = 2.0 * std::numbers::pi / 100.0;
  CHECK(rk[1] == Approx(500.0 * std::pow(wh, 5) / 120.0).epsilon(0.05));
  CHECK(vv[1] == Approx(500.0 * std::pow(wh, 3) / 24.0).epsilon(0.05));
}

TEST_CASE("Elastic two-disc collision converges in dt (both integrators)", "[granular][integrator]") {
  // Against a reference at dt = 1e-8 s.  The Hookean force has a kink at delta = 0 (first touch and
  // separation fall inside a step), which limits both schemes to an O(h^2) error per event with a
  // coefficient depending on where in the step the event falls, so neither shows a clean 16 here.
  // Bound: |dv error| <= w0^2 v0 h^2 (jump of d^3x/dt^3 is w0^2 v0 at each of the two events, each
  // costing <= J h^2 / 2), and the error must fall at least 4x when h falls 4x.
  const double m_r = reduced_mass(1.0 / kSmall.mass, 1.0 / kLarge.mass);
  const double w0sq = 1e3 / m_r, v0 = 0.5;
  for (const auto integ : {Integrator::RK4, Integrator::Verlet}) {
    const PairEnd ref = elastic_pair(integ, 1e-8);
    const double hs[3] = {4e-7, 2e-7, 1e-7};
    double ev[3], ex[3];
    for (int i = 0; i < 3; ++i) {
      const PairEnd p = elastic_pair(integ, hs[i]);
      ev[i] = std::abs(p.dv - ref.dv);
      ex[i] = std::abs(p.dx - ref.dx);
      INFO(name(integ) << " h = " << hs[i]);
      CHECK(ev[i] <= w0sq * v0 * hs[i] * hs[i]);
    }
    std::printf("[collision %s] restitution (elastic) %.10f; dv error %.3e %.3e %.3e (bound at 1e-7: %.2e) | dx error %.3e %.3e %.3e\n",
                name(integ), ref.dv / v0, ev[0], ev[1], ev[2], w0sq * v0 * 1e-14, ex[0], ex[1], ex[2]);
    CHECK(ev[2] < ev[0] / 4.0);
    // energy conservation of the elastic law: restitution 1 within the reference's own bound
    CHECK(ref.dv / v0 == Approx(1.0).epsilon(0).margin(w0sq * 1e-16));  // bound above at h = 1e-8, over v0
  }
}

// ---------------------------------------------------------------------------------------------
// Time-step check (granular/timestep.hpp)

namespace {
// Independent iteration of the linear test oscillator x'' = -w2 x - c x' with the two schemes as
// they are implemented in Simulation: classical RK4, and velocity Verlet whose damping uses the
// half-step velocity, v_{n+3/2} = (1 - h c) v_{n+1/2} - h w2 x_{n+1}, x_{n+2} = x_{n+1} + h v_{n+3/2}.
// Returns the growth of the norm sqrt(w2 x^2 + v^2) over `steps` steps from (1, 0).
double iterate_growth(Integrator integ, double h, double w2, double c, int steps) {
  double x = 1.0, v = 0.0;
  auto f = [&](double xx, double vv) { return -w2 * xx - c * vv; };
  for (int k = 0; k < steps; ++k) {
    if (integ == Integrator::Verlet) {
      v = (1.0 - h * c) * v - h * w2 * x;
      x += h * v;
    } else {
      const double k1x = v, k1v = f(x, v);
      const double k2x = v + 0.5 * h * k1v, k2v = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
      const double k3x = v + 0.5 * h * k2v, k3v = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
      const double k4x = v + h * k3v, k4v = f(x + h * k3x, v + h * k3v);
      x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
      v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
  return std::sqrt(w2 * x * x + v * v) / std::sqrt(w2);
}
}  // namespace

TEST_CASE("dt check: a tip body with k_factor 100 refuses Verlet at 30 us, RK4 passes", "[granular][timestep]") {
  const BedModel model;  // paper constants: k = 1e3, eta_n = 1e4
  // a 60 deg cone of 20 mm base on a 20 mm body, 0.1 kg, tip-grain k = 100 x grain k (only its mass
  // and k_factor enter the limits; the outline is the one mole::tip_outline gives, written out here so
  // that this test needs nothing but granular/)
  Body tip;
  tip.name = "cone60";
  const double half = 0.01, len = half / std::tan(std::numbers::pi / 6.0);
  tip.vertices = {{0.0, -len}, {half, 0.0}, {half, 0.02}, {-half, 0.02}, {-half, 0.0}};
  tip.edge_mu.assign(tip.vertices.size(), 0.674);
  tip.mass = 0.1;
  tip.k_factor = 100.0;
  tip.motion = BodyMotion::Vertical;
  const std::vector<Body> bodies{tip};
  const TimeStepLimits lim = time_step_limits(model, {kSmall, kLarge}, bodies);
  const double m_r = 1.0 / (1.0 / kSmall.mass + 1.0 / tip.mass), w2 = 100.0 * model.grain.k / m_r, c = model.grain.eta_n;
  // Closed forms.  Verlet map A = [[1 - h^2 w2, h (1 - h c)], [-h w2, 1 - h c]]: tr = 2 - h^2 w2 - h c,
  // det = 1 - h c; an eigenvalue reaches -1 when 1 + tr + det = 0, i.e. h = (sqrt(c^2 + 4 w2) - c) / w2,
  // below the undamped 2/w0 (damped loading is the binding phase).  Bisection (200 halvings) gives it
  // to machine precision: 1e-9 relative.
  const double verlet = (std::sqrt(c * c + 4.0 * w2) - c) / w2;
  std::printf("[dt] stiffest: %s, k = %.3g N/m, m_r = %.4e kg; dt_max Verlet %.4f us (2/w0 = %.4f us), RK4 %.4f us, Eq. 9 t_c %.4f us\n",
              lim.contact.c_str(), lim.k, lim.m_r, 1e6 * lim.dt_max_verlet, 2e6 / std::sqrt(w2), 1e6 * lim.dt_max_rk4,
              1e6 * lim.t_contact_eq9);
  CHECK(lim.contact == "body 'cone60'-grain");
  CHECK(lim.k == Approx(1e5).epsilon(1e-14));
  CHECK(lim.m_r == Approx(m_r).epsilon(1e-14));
  CHECK(lim.dt_max_verlet == Approx(verlet).epsilon(1e-9));
  CHECK(lim.dt_max_verlet < 30e-6);
  CHECK(lim.dt_max_rk4 > 30e-6);
  CHECK(lim.t_contact_eq9 == Approx(std::numbers::pi / std::sqrt(w2 + c * c)).epsilon(1e-14));
  // the paper's 30 us: RK4 yes, Verlet no (message names the integrator, the limit and the contact)
  CHECK_NOTHROW(check_time_step(Integrator::RK4, 30e-6, lim));
  try {
    check_time_step(Integrator::Verlet, 30e-6, lim);
    FAIL("Verlet at 30 us was accepted");
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find("velocity-Verlet stability limit") != std::string::npos);
    std::ostringstream lim_str;  // the message prints the limit with 4 significant digits
    lim_str.precision(4);
    lim_str << lim.dt_max_verlet;
    CHECK(msg.find("stability limit " + lim_str.str() + " s") != std::string::npos);
    CHECK(msg.find("cone60") != std::string::npos);
  }
  // a huge dt: refused for RK4 too, naming the RK4 limit; non-positive dt refused
  try {
    check_time_step(Integrator::RK4, 1e-3, lim);
    FAIL("dt = 1 ms was accepted");
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    INFO(msg);
    std::ostringstream lim_str;
    lim_str.precision(4);
    lim_str << lim.dt_max_rk4;
    CHECK(msg.find("RK4 stability limit " + lim_str.str()) != std::string::npos);
    CHECK(msg.find("allowed: dt < " + lim_str.str()) != std::string::npos);
  }
  CHECK_THROWS_AS(check_time_step(Integrator::RK4, 0.0, lim), std::invalid_argument);
  // the Simulation constructor applies the check
  BedState s = make_state({{kSmall, 0.01, 0.1, 0.0, 0.0}});
  s.add_body();
  BedModel m;
  m.width = 0.05;
  CHECK_THROWS_AS(Simulation(m, bodies, s, Integrator::Verlet, 30e-6), std::invalid_argument);
  CHECK_NOTHROW(Simulation(m, bodies, s, Integrator::RK4, 30e-6));
}

TEST_CASE("dt check: just above dt_max the linear oscillator grows, just below it does not", "[granular][timestep]") {
  const BedModel model;
  const TimeStepLimits lim = time_step_limits(model, {kSmall, kLarge}, {});
  const double w2 = lim.k / lim.m_r, c = model.grain.eta_n;
  for (const auto integ : {Integrator::RK4, Integrator::Verlet}) {
    const double hmax = integ == Integrator::RK4 ? lim.dt_max_rk4 : lim.dt_max_verlet;
    const double above = hmax * 1.001, below = hmax * 0.999;
    // spectral radius of either phase of Eq. 3 (damped loading c = eta_n, elastic unloading c = 0)
    const double rho_above = std::max(amplification(integ, above, w2, c), amplification(integ, above, w2, 0.0));
    const double rho_below = std::max(amplification(integ, below, w2, c), amplification(integ, below, w2, 0.0));
    // Independent iteration, 2e4 steps: above, rho - 1 = O(1e-3) -> growth e^{O(20)} > 1e3; below,
    // the worse phase has |lambda| <= 1: the norm stays within the non-normality factor of the
    // 2x2 map (< 10 here).
    const int n = 20'000;
    const double g_above = std::max(iterate_growth(integ, above, w2, c, n), iterate_growth(integ, above, w2, 0.0, n));
    const double g_below = std::max(iterate_growth(integ, below, w2, c, n), iterate_growth(integ, below, w2, 0.0, n));
    std::printf("[dt %s] dt_max %.5f us: rho(+0.1%%) = %.6f, rho(-0.1%%) = %.6f; growth over %d steps: %.3e above, %.3e below\n",
                name(integ), 1e6 * hmax, rho_above, rho_below, n, g_above, g_below);
    INFO(name(integ));
    CHECK(rho_above > 1.0 + 1e-6);
    CHECK(rho_below <= 1.0 + 1e-12);
    CHECK(g_above > 1e3);
    CHECK(g_below < 10.0);
  }
}

TEST_CASE("Quench: a column dropped onto the wall stops at the static overlaps of the Hookean chain",
          "[granular][integrator][quench]") {
  // hammer.rest_solver = "quench" (Simulation::set_velocity_quench): every disc velocity is zeroed when
  // the power of the forces sum_i m_i a_i.v_i turns negative.  With no dashpot and no friction the only
  // dissipation is the quench, and the one state it cannot leave is the static one: contact i/(i+1)
  // carries (N-1-i) m g and the wall N m g, overlaps of those loads / k.  N = 5 small discs start just
  // touching (every overlap zero), so each disc starts sum_{j<=i} F_j / k from its static height: the
  // bottom disc 5 mg/k = 0.11 um, the top one 15 mg/k.
  const int N = 5;
  BedModel m;
  m.width = 0.02;
  m.grain = conservative_law();
  m.bottom.kind = BottomKind::Standard;
  const double r = kSmall.radius, mg = kSmall.mass * m.gravity, k = m.grain.k;
  std::vector<DiscInit> d;
  for (int i = 0; i < N; ++i) d.push_back({kSmall, 0.01, r + 2.0 * r * i, 0.0, 0.0});
  std::vector<double> y_static(N);
  double y = r - N * mg / k;
  for (int i = 0; i < N; ++i) {
    y_static[i] = y;
    y += 2.0 * r - (N - 1 - i) * mg / k;
  }
  const double scale = N * (N + 1) / 2.0 * mg / k;  // the top disc's initial distance from its static height
  // contact period of the stiffest mode ~ 2 pi sqrt(m/k) = 0.3 ms; dt = 1 us resolves it 300x; 20 ms is
  // ~70 periods of the chain's slowest mode (a chain of 5 with its top free: ~ 5x the single period)
  auto max_error = [&](bool quench, long& quenches) {
    BedState s = make_state(d);
    Simulation sim(m, {}, s, Integrator::Verlet, 1e-6);
    sim.set_velocity_quench(quench);
    sim.advance(0.02);
    quenches = sim.quenches();
    double e = 0.0;
    for (int i = 0; i < N; ++i) e = std::max(e, std::abs(s.y()[idx(s, i)] - y_static[i]));
    return e;
  };
  long nq = 0, nq_off = 0;
  const double e_on = max_error(true, nq), e_off = max_error(false, nq_off);
  std::printf("[quench] column of %d: largest distance from the static heights %.3e m quenched (%ld quenches), "
              "%.3e m free; initial %.3e m\n", N, e_on, nq, e_off, scale);
  // converged: three orders below the starting distance; without the quench the conservative chain keeps
  // its energy and rings with an amplitude of the order of that distance (it cannot pass this test)
  CHECK(nq > 0);
  CHECK(nq_off == 0);
  CHECK(e_on < 1e-3 * scale);
  CHECK(e_off > 0.1 * scale);
}
