// Contact-law tests (granular/contact_law.hpp, granular/forces.cpp): Eq. 3 against its analytic
// solution (two-disc head-on collision), the Coulomb cap and the viscous branch of Eq. 4.
// Every tolerance is derived in the comment next to it.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "granular/contact_law.hpp"
#include "granular/simulation.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

namespace {

struct Collision {
  double e = 0.0;         // restitution of the normal relative velocity
  double duration = 0.0;  // s, contact time (exit interpolated linearly in the overlap)
};

// Head-on collision of a small and a large paper disc in free space (gravity 0, wall 1 m below),
// centre-of-mass frame, relative approach speed v0.  They start with a 1e-12 m overlap so that the
// contact begins exactly at t = 0, on a step boundary: Eq. 3's dashpot makes the force jump from 0 to
// m_r eta_n v0 at first touch, and a jump inside a step would cost RK4 an O(dt) error.  The 1e-12 m
// start shifts the analytic solution by delta0/v0 = 2e-12 s, far below every tolerance below.
Collision collide(DampingPhase phase, Integrator integ, double dt, double v0 = 0.5) {
  BedModel m = free_space_model();
  m.grain.phase = phase;
  const double delta0 = 1e-12;
  const double M = kSmall.mass + kLarge.mass;
  const double xa = 0.05, xb = xa + kSmall.radius + kLarge.radius - delta0;
  BedState s = make_state({{kSmall, xa, 1.0, v0 * kLarge.mass / M, 0.0}, {kLarge, xb, 1.0, -v0 * kSmall.mass / M, 0.0}});
  Simulation sim(m, {}, s, integ, dt);
  auto overlap = [&] {
    const std::size_t a = idx(s, 0), b = idx(s, 1);
    const double dx = wrap_dx(s.x()[b] - s.x()[a], m.width), dy = s.y()[b] - s.y()[a];
    return s.r[a] + s.r[b] - std::hypot(dx, dy);
  };
  Collision c;
  double t_prev = s.t, d_prev = overlap();
  for (long k = 0; k < 10'000'000; ++k) {
    sim.step();
    const double d = overlap();
    if (d <= 0.0) {
      c.duration = t_prev + (s.t - t_prev) * d_prev / (d_prev - d);
      break;
    }
    t_prev = s.t;
    d_prev = d;
  }
  for (int k = 0; k < 3; ++k) sim.step();  // free flight: velocities are final
  const std::size_t a = idx(s, 0), b = idx(s, 1);
  c.e = (s.vx()[b] - s.vx()[a]) / v0;
  return c;
}

struct Analytic {
  double e, duration;
};

// Eq. 3 for the relative coordinate: m_r delta'' = -k delta - m_r eta_n delta' [theta(delta')],
// i.e. delta'' + eta_n delta' + w0^2 delta = 0 with w0^2 = k/m_r, gamma = eta_n/2, w = sqrt(w0^2-gamma^2).
Analytic analytic(DampingPhase phase, const ContactLaw& c, double m_r) {
  const double w0 = std::sqrt(c.k / m_r), g = 0.5 * c.eta_n, w = std::sqrt(w0 * w0 - g * g);
  if (phase == DampingPhase::Always) return {std::exp(-g * std::numbers::pi / w), std::numbers::pi / w};
  // damped loading until delta' = 0 at t1 = atan(w/g)/w (max overlap v0 e^{-g t1}/w0), then a purely
  // elastic quarter period pi/(2 w0) back to delta = 0 with exit speed w0 * max overlap.
  const double t1 = std::atan(w / g) / w;
  return {std::exp(-g * t1), t1 + 0.5 * std::numbers::pi / w0};
}

}  // namespace

TEST_CASE("Eq. 3 two-disc head-on collision matches the analytic damped oscillator", "[granular][contact]") {
  const ContactLaw law;  // paper: k = 1e3, eta_n = 1e4
  const double m_r = reduced_mass(1.0 / kSmall.mass, 1.0 / kLarge.mass);
  const double w0 = std::sqrt(law.k / m_r);
  // dt = 2e-7 s: w0 dt = 1.6e-3, ~1500 steps per contact.  The tolerance is the convergence estimate:
  // for any order p >= 1 the error at dt/2 is |X(dt) - X(dt/2)| / (2^p - 1) <= |X(dt) - X(dt/2)|; we
  // allow twice that, plus 1e-9 (roundoff of ~1e4 steps), and independently demand 1e-4 absolute.
  const double dt = 2e-7;
  for (const auto phase : {DampingPhase::Loading, DampingPhase::Always}) {
    const char* pname = phase == DampingPhase::Loading ? "Loading (theta)" : "Always (no theta)";
    const Analytic an = analytic(phase, law, m_r);
    const Collision c1 = collide(phase, Integrator::RK4, dt);
    const Collision c2 = collide(phase, Integrator::RK4, 0.5 * dt);
    std::printf("[collision %s] e: sim %.9f (dt) %.9f (dt/2) analytic %.9f | t_c: sim %.6e %.6e analytic %.6e s\n", pname,
                c1.e, c2.e, an.e, c1.duration, c2.duration, an.duration);
    INFO(pname);
    const double tol_e = 2.0 * std::abs(c1.e - c2.e) + 1e-9;
    CHECK(std::abs(c2.e - an.e) <= tol_e);
    CHECK(c2.e == Approx(an.e).epsilon(0).margin(1e-4));
    // duration: the exit time is interpolated linearly in delta; near exit delta'' = O(k delta/m_r)
    // -> 0 (Loading) or m_r eta v/m_r (Always), so the interpolation error is <= eta dt^2 / 8 ~ 5e-11 s;
    // plus the step-convergence bound as for e; independently within 1e-3 of the contact time.
    const double tol_t = 2.0 * std::abs(c1.duration - c2.duration) + law.eta_n * dt * dt / 8.0 + 1e-12;
    CHECK(std::abs(c2.duration - an.duration) <= tol_t);
    CHECK(c2.duration == Approx(an.duration).epsilon(1e-3));
  }
  // The two laws must differ by much more than the tolerances above (the test can tell them apart):
  // e(Loading) = 0.491, e(Always) = 0.085 for a small-large pair with the paper's constants.
  // (Observed: the dt -> dt/2 error halves, i.e. first order: the force is non-smooth at the
  // v_n = 0 switch and, for Always, jumps by m_r eta_n v_n at the exit, inside a step.)
  CHECK(analytic(DampingPhase::Loading, law, m_r).e - analytic(DampingPhase::Always, law, m_r).e > 0.3);
  CHECK(w0 > 0.5 * law.eta_n);  // underdamped, the analytic forms apply
}

TEST_CASE("Eq. 3 contact law: theta switches the dashpot off while unloading", "[granular][contact]") {
  ContactLaw c;
  const double k = c.k, mr = 1e-5, d = 1e-5;
  // loading (v_n > 0): spring + dashpot for both phases
  CHECK(normal_force(c, k, mr, d, 0.2) == Approx(k * d + mr * c.eta_n * 0.2).epsilon(1e-14));
  // unloading: Loading drops the dashpot, Always keeps it (and can pull: no clamp in Eq. 3)
  CHECK(normal_force(c, k, mr, d, -0.2) == Approx(k * d).epsilon(1e-14));
  c.phase = DampingPhase::Always;
  CHECK(normal_force(c, k, mr, d, -0.2) == Approx(k * d - mr * c.eta_n * 0.2).epsilon(1e-14));
  // Eq. 4: the smaller of the cap and the viscous force, against the slip
  const double fn = 1e-3, mu = 0.5, et = 8e3;
  CHECK(tangential_force(mu, et, mr, fn, 1.0) == Approx(-mu * fn).epsilon(1e-14));        // cap: 5e-4 < 0.08
  CHECK(tangential_force(mu, et, mr, fn, -1.0) == Approx(mu * fn).epsilon(1e-14));
  CHECK(tangential_force(mu, et, mr, fn, 1e-3) == Approx(-mr * et * 1e-3).epsilon(1e-14)); // viscous: 8e-5 < 5e-4
  CHECK(tangential_force(mu, et, mr, -fn, 1.0) == 0.0);  // no friction without compression
}

namespace {
// A disc of the paper's small kind resting on the standard bottom wall at its static overlap
// delta = m g / k (so F_n = m g from t = 0, no vertical transient), sliding at vx0.
struct Slider {
  BedModel m;
  BedState s;
};
Slider slider(double vx0) {
  Slider sl;
  sl.m.width = 0.02;
  sl.m.bottom.kind = BottomKind::Standard;
  const double delta = kSmall.mass * sl.m.gravity / sl.m.grain.k;
  sl.s = make_state({{kSmall, 0.01, kSmall.radius - delta, vx0, 0.0}});
  return sl;
}
}  // namespace

TEST_CASE("Eq. 4 Coulomb cap: a fast disc slides on the wall with deceleration mu g", "[granular][contact]") {
  Slider sl = slider(0.1);
  const ContactLaw& c = sl.m.grain;
  const double g = sl.m.gravity;
  // The cap applies while mu m g < m eta_t |v|, i.e. |v| > v* = mu g / eta_t = 0.83 mm/s.
  const double v_star = c.mu * g / c.eta_t;
  REQUIRE(0.01 > 10.0 * v_star);
  Simulation sim(sl.m, {}, sl.s, Integrator::RK4, 2e-6);
  // least-squares slope of vx(t) while 0.01 < vx < 0.09 (Coulomb branch throughout)
  double st = 0, sv = 0, stt = 0, stv = 0, n = 0, vy_max = 0;
  while (sl.s.vx()[0] > 0.01) {
    sim.step();
    const double v = sl.s.vx()[0];
    vy_max = std::max(vy_max, std::abs(sl.s.vy()[0]));
    if (v < 0.09 && v > 0.01) {
      st += sl.s.t; sv += v; stt += sl.s.t * sl.s.t; stv += sl.s.t * v; n += 1;
    }
  }
  const double slope = (n * stv - st * sv) / (n * stt - st * st);
  std::printf("[coulomb] deceleration %.9f m/s^2, mu g = %.9f m/s^2 (%g samples), max |vy| %.3g m/s\n", -slope, c.mu * g, n, vy_max);
  // RK4 integrates a constant deceleration exactly; what is left is roundoff in the wall overlap
  // delta = r - y ~ 2e-7 m computed from y ~ 6e-4 m (relative 1e-12) and in the regression: 1e-6 relative.
  CHECK(-slope == Approx(c.mu * g).epsilon(1e-6));
  // the disc stays at its static overlap: no vertical motion is excited (bounded by roundoff)
  CHECK(vy_max < 1e-9);
  // then it stops and does not reverse (the viscous branch takes over below v*)
  // (from v* it decays as exp(-eta_t t): after 5 ms, v* e^{-40} ~ 1e-20 m/s)
  sim.advance(5e-3);
  CHECK(sl.s.vx()[0] >= 0.0);
  CHECK(sl.s.vx()[0] < 1e-12);
}

TEST_CASE("Eq. 4 viscous branch: a slow disc's slip decays at rate eta_t", "[granular][contact]") {
  Slider sl = slider(0.0);
  const ContactLaw& c = sl.m.grain;
  const double v_star = c.mu * sl.m.gravity / c.eta_t;
  const double v0 = 0.1 * v_star;  // m eta_t v < mu m g: viscous branch, m_r = m for the wall
  sl.s.vx()[0] = v0;
  const double dt = 1e-7;  // eta_t dt = 8e-4: RK4 relative error per step (eta_t dt)^5/120 ~ 3e-18
  Simulation sim(sl.m, {}, sl.s, Integrator::RK4, dt);
  const double tau = 1.0 / c.eta_t;  // 125 us
  sim.advance(tau);
  const double ratio = sl.s.vx()[0] / v0;
  std::printf("[viscous] v(1/eta_t)/v0 = %.9f, exp(-1) = %.9f (a Coulomb decay would have stopped it at t = %.3g s)\n", ratio,
              std::exp(-1.0), v0 / (c.mu * sl.m.gravity));
  // time stepping is exact in count (1250 steps = tau); the RK4 error is ~1e-15, roundoff similar:
  // 1e-9 relative.  A Coulomb decay would give 0 (it stops after 12.5 us), a missing force 1.
  CHECK(ratio == Approx(std::exp(-1.0)).epsilon(1e-9));
}

// material.friction_cap (ContactLaw::cap): the Coulomb cap of Eq. 4 on a contact whose total normal
// force is tensile (damping = always, the dashpot pulling while the contact opens fast).  Compressive
// (default): no friction, mu max(F_n, 0) = 0.  Absolute: mu |F_n|, LAMMPS gran/hooke's cap (measured
// against Debian's lmp on a two-disc and a disc-on-wall collision: docs/lammps.md).  Each contact kind:
// two grains, a grain on the standard wall, a grain under a disc body; a fast slip so that the cap binds.
TEST_CASE("Eq. 4 tensile cap: no friction on a pulling contact (compressive), mu |F_n| with friction_cap = absolute",
          "[granular][contact]") {
  BedModel m;
  m.width = 0.05;
  m.gravity = 0.0;
  m.bottom.kind = BottomKind::Standard;
  m.grain.phase = DampingPhase::Always;
  const double d = 1e-6;  // overlap: k d = 1.5e-3 N, far below the dashpot's pull m_r eta_n |v_n|
  // 0: grain pair (0, 1) opening along x at 0.5 m/s, slipping along y at 2 m/s
  // 2: grain on the wall, moving up at 0.5 m/s, slipping along x at 2 m/s
  // 3: grain below the disc body (r_b = 5 mm, at rest), moving down at 0.5 m/s, slipping along x at 2 m/s
  const double r = kSmall.radius, rb = 5e-3;
  BedState s = make_state({{kSmall, 0.01, 0.02, -0.25, 1.0},
                           {kSmall, 0.01 + 2 * r - d, 0.02, 0.25, -1.0},
                           {kSmall, 0.03, r - d, 2.0, 0.5},
                           {kSmall, 0.04, 0.03, 2.0, -0.5}});
  std::vector<Body> bodies(1);
  bodies[0].circle_radius = rb;
  bodies[0].mass = 1.0;
  bodies[0].k_factor = 1.0;
  const std::size_t b = s.add_body();
  s.body(b)[BX] = 0.04;
  s.body(b)[BY] = 0.03 + r + rb - d;
  for (const FrictionCap cap : {FrictionCap::Compressive, FrictionCap::Absolute}) {
    m.grain.cap = cap;
    const ContactLaw& c = m.grain;
    NeighborList nl;
    build_grid(nl.grid, s, m.width, 2.0 * r + m.skin);
    build_pairs(nl, s, m.width, m.skin, m.bottom.y, 1);
    ForceWork w;
    w.threads = 1;
    build_body_candidates(m, bodies[0], b, s, nl, w, r);
    compute_forces(m, bodies, s, s.q.data(), nl, w);
    const double ab = cap == FrictionCap::Absolute ? 1.0 : 0.0;
    const std::size_t i0 = idx(s, 0), i1 = idx(s, 1), i2 = idx(s, 2), i3 = idx(s, 3);
    // pair: m_r = m/2, v_n = -0.5 (opening), F_n = k d - m_r eta_n 0.5 < 0 (pulls i0 towards i1: +x)
    const double fp = c.k * d - 0.5 * kSmall.mass * c.eta_n * 0.5;
    REQUIRE(fp < 0.0);
    INFO("cap " << (ab ? "absolute" : "compressive"));
    CHECK(w.fx[i0] == Approx(-fp).epsilon(1e-12));
    // slip of i0 relative to i1 along t = (-ny, nx) = (0, 1): +2 m/s, so the friction on i0 is -mu |F_n| along y
    CHECK(w.fy[i0] == Approx(-ab * c.mu * std::abs(fp)).epsilon(1e-12).margin(1e-300));
    CHECK(w.fy[i1] == Approx(ab * c.mu * std::abs(fp)).epsilon(1e-12).margin(1e-300));
    // wall: m_r = m, v_n = -0.5 (leaving), F_n = k d - m eta_n 0.5 < 0; friction against vx = +2
    const double fw = c.k * d - kSmall.mass * c.eta_n * 0.5;
    REQUIRE(fw < 0.0);
    CHECK(w.fy[i2] == Approx(fw).epsilon(1e-12));
    CHECK(w.fx[i2] == Approx(-ab * c.mu * std::abs(fw)).epsilon(1e-12).margin(1e-300));
    // body: m_r = m M/(m + M), the disc leaving the body at 0.5 m/s; friction against vx = +2
    const double mr = 1.0 / (1.0 / kSmall.mass + 1.0);
    const double fb = c.k * d - mr * c.eta_n * 0.5;
    REQUIRE(fb < 0.0);
    CHECK(w.fy[i3] == Approx(-fb).epsilon(1e-12));  // the body pulls the disc up (+y) ... as -F_n along n = -y
    CHECK(w.fx[i3] == Approx(-ab * c.mu * std::abs(fb)).epsilon(1e-12).margin(1e-300));
    CHECK(w.body[0].contacts == 1);
  }
  // the helper itself: a tensile F_n is capped at 0 (default factor) or at mu |F_n| (factor -1)
  CHECK(tangential_force(0.5, 8e3, 1e-5, -1e-3, 1.0) == 0.0);
  CHECK(tangential_force(0.5, 8e3, 1e-5, -1e-3, 1.0, -1.0) == Approx(-0.5e-3).epsilon(1e-14));
  CHECK(tangential_force(0.5, 8e3, 1e-5, 1e-3, -1.0, -1.0) == Approx(0.5e-3).epsilon(1e-14));
}
