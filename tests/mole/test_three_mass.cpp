// Tests of the three-mass mole model (mole/three_mass.hpp).
// Every tolerance below is derived from the physics / the integration
// tolerances; the comment next to each says how.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "mole/three_mass.hpp"

using namespace molesim::mole;

namespace {

MoleParams free_space_params() {
  MoleParams p = hp3_like_preset();
  p.gravity = 0.0;
  p.tether_force = 0.0;
  p.rtol = 1e-10;
  p.atol = 1e-14;
  return p;
}

double mole_mass(const MoleParams& p) { return p.m_hammer + p.m_casing + p.m_suppressor; }

// Largest spring force the mechanism can produce for relative displacements up
// to (preload + stroke): used to bound smooth velocity changes over tiny dt.
double force_bound(const MoleParams& p) {
  return (p.k_drive + p.k_brake) * (p.drive_preload + p.stroke) + mole_mass(p) * std::abs(p.gravity);
}

// Step with dt until `pred(state)` becomes true; returns the last state for
// which it was false in `before` and the first true one in `after`.
template <class Pred>
bool step_until(MoleIntegrator& I, MoleState& s, double dt, double F, int max_steps, Pred pred,
                MoleState& before, MoleState& after) {
  for (int i = 0; i < max_steps; ++i) {
    MoleState prev = s;
    I.advance(s, dt, F);
    if (pred(s)) {
      before = prev;
      after = s;
      return true;
    }
  }
  return false;
}

}  // namespace

TEST_CASE("free mole: momentum and centre of mass conserved through a stroke", "[coupled][mole]") {
  const MoleParams p = free_space_params();
  MoleIntegrator I(p);
  MoleState s;
  s.z_c = 1.234;  // arbitrary depth: only relative geometry matters
  I.start_stroke(s);
  const double P0 = total_momentum(p, s);
  const double cm0 = centre_of_mass(p, s);
  REQUIRE(P0 == Approx(0.0).epsilon(0).margin(1e-15));

  const double dt = 2e-5, T = 0.03;
  double maxP = 0.0, maxCM = 0.0, vmax = 0.0, min_comp = 1e9;
  for (int i = 0; i < static_cast<int>(std::lround(T / dt)); ++i) {
    I.advance(s, dt, 0.0);
    maxP = std::max(maxP, std::abs(total_momentum(p, s) - P0));
    maxCM = std::max(maxCM, std::abs(centre_of_mass(p, s) - cm0));
    vmax = std::max({vmax, std::abs(s.v_h), std::abs(s.v_c), std::abs(s.v_s)});
    min_comp = std::min(min_comp, drive_compression(p, s));
  }
  std::printf("[free] impacts: hammer %d return %d, max|dP| = %.3e kg m/s, max|dCM| = %.3e m, "
              "cvode steps %ld\n", s.n_hammer_impacts, s.n_return_impacts, maxP, maxCM, I.cvode_steps());
  // A full stroke: several hammer impacts (bounces + plastic closure) and the return impact.
  CHECK(s.n_hammer_impacts >= 3);
  CHECK(s.n_return_impacts >= 1);
  CHECK(s.hammer_on_anvil);
  // Tolerances tied to rtol: momentum scale = total mass * largest speed,
  // position scale = stroke. (Linear multistep methods preserve these linear
  // invariants exactly, so the observed errors are round-off; the bound is
  // what any correct implementation with this rtol must meet.)
  CHECK(maxP <= 10.0 * p.rtol * mole_mass(p) * vmax);
  CHECK(maxCM <= 10.0 * p.rtol * p.stroke);
  // Model validity of the preset: the (bilateral) drive spring stays compressed.
  CHECK(min_comp > 0.0);
}

TEST_CASE("hammer-anvil impact: restitution ratio equals e_hammer", "[coupled][mole]") {
  for (const double e : {0.3, 0.8}) {
    MoleParams p = hp3_like_preset();
    p.e_hammer = e;
    p.rtol = 1e-10;
    p.atol = 1e-14;
    MoleIntegrator I(p);
    MoleState s;
    I.start_stroke(s);
    auto hit = [](const MoleState& q) { return q.n_hammer_impacts >= 1; };
    MoleState before, after;
    // Bracket the first impact ever more tightly: 1e-5 s down to 1e-10 s.
    double dt = 1e-5;
    REQUIRE(step_until(I, s, dt, 0.0, 2000, hit, before, after));
    while (dt > 1.5e-10) {
      dt /= 10.0;
      s = before;
      REQUIRE(step_until(I, s, dt, 0.0, 20, hit, before, after));
    }
    REQUIRE(after.n_return_impacts == 0);
    const double vr_pre = before.v_c - before.v_h;  // gap rate g1'
    const double vr_post = after.v_c - after.v_h;
    const double ratio = -vr_post / vr_pre;
    // Smooth forces change the relative velocity by at most F/mu * dt over
    // the bracket (mu: hammer-casing reduced mass), before and after the jump.
    const double mu = p.m_hammer * p.m_casing / (p.m_hammer + p.m_casing);
    const double tol = 2.0 * force_bound(p) / mu * dt / std::abs(vr_pre);
    std::printf("[restitution] e = %.2f: v_rel pre %.6f m/s post %.6f m/s ratio %.9f (tol %.1e)\n", e,
                vr_pre, vr_post, ratio, tol);
    CHECK(vr_pre < -1.0);  // a real impact, well above the plastic threshold
    CHECK(ratio == Approx(e).epsilon(0).margin(tol));
    // Momentum of the hammer-casing pair is conserved by the impact itself.
    const double Ppre = p.m_hammer * before.v_h + p.m_casing * before.v_c;
    const double Ppost = p.m_hammer * after.v_h + p.m_casing * after.v_c;
    CHECK(Ppost == Approx(Ppre).epsilon(0).margin(2.0 * force_bound(p) * dt));
    // The first logged event is that impact with the nominal restitution.
    REQUIRE(!I.impact_log().empty());
    CHECK(I.impact_log().front().contact == Contact::HammerAnvil);
    CHECK(I.impact_log().front().restitution == e);
  }
}

TEST_CASE("CVODE integrator agrees with the Boost.Odeint dopri5 cross-check", "[coupled][mole]") {
  MoleParams p = hp3_like_preset();
  p.rtol = 1e-10;
  p.atol = 1e-14;
  const double F = -4.0;  // constant soil reaction (N), with Earth gravity
  const double T = 0.02, dt = 2e-5;
  MoleIntegrator I(p);
  MoleState s0;
  s0.z_c = 0.3;
  I.start_stroke(s0);
  MoleState s = s0;
  for (int i = 0; i < static_cast<int>(std::lround(T / dt)); ++i) I.advance(s, dt, F);
  const MoleState r = integrate_odeint(p, s0, T, F);

  REQUIRE(r.t == Approx(s.t).epsilon(0).margin(1e-15));
  CHECK(s.n_hammer_impacts >= 3);
  CHECK(s.n_return_impacts >= 1);
  CHECK(r.n_hammer_impacts == s.n_hammer_impacts);
  CHECK(r.n_return_impacts == s.n_return_impacts);
  CHECK(r.hammer_on_anvil == s.hammer_on_anvil);
  // Both solvers run with rtol = 1e-10; their global errors (a few hundred
  // steps, a dozen events) stay below ~1e3 rtol of the natural scales:
  // stroke for positions, first impact speed (~3 m/s) for velocities.
  const double tol_z = 1e3 * p.rtol * p.stroke, tol_v = 1e3 * p.rtol * 3.0;
  const double dz = std::max({std::abs(r.z_h - s.z_h), std::abs(r.z_c - s.z_c), std::abs(r.z_s - s.z_s)});
  const double dv = std::max({std::abs(r.v_h - s.v_h), std::abs(r.v_c - s.v_c), std::abs(r.v_s - s.v_s)});
  std::printf("[odeint] impacts %d/%d, max|dz| = %.3e m (tol %.1e), max|dv| = %.3e m/s (tol %.1e)\n",
              s.n_hammer_impacts, s.n_return_impacts, dz, tol_z, dv, tol_v);
  CHECK(dz <= tol_z);
  CHECK(dv <= tol_v);
  CHECK(r.w_impact == Approx(s.w_impact).epsilon(0).margin(1e3 * p.rtol * stroke_energy(p)));
  CHECK(r.w_damper == Approx(s.w_damper).epsilon(0).margin(1e3 * p.rtol * stroke_energy(p)));
}

TEST_CASE("mole on a linear soil spring: zero-order-hold coupling converges at first order",
          "[coupled][mole]") {
  MoleParams p = hp3_like_preset();
  p.rtol = 1e-10;
  p.atol = 1e-14;
  const double K = 2e5;                     // N/m, soil spring
  const double F0 = -mole_mass(p) * p.gravity;  // carries the weight at z_c = 0
  const double T = 0.005;                   // through the first impact and rebound
  MoleState s0;
  MoleIntegrator I(p);
  I.start_stroke(s0);

  // Reference: spring inside the right-hand side (odeint), plus integral of |v_c|.
  const MoleState ref = integrate_odeint(p, s0, T, LinearSoil{F0, K});
  double int_abs_vc = 0.0;
  {
    MoleState q = s0;
    const int n = 500;
    for (int i = 0; i < n; ++i) {
      const double v0 = std::abs(q.v_c);
      q = integrate_odeint(p, q, T / n, LinearSoil{F0, K});
      int_abs_vc += 0.5 * (v0 + std::abs(q.v_c)) * T / n;
    }
  }
  REQUIRE(ref.n_hammer_impacts >= 1);

  std::vector<double> errs;
  const double dts[] = {4e-5, 2e-5, 1e-5, 5e-6};
  for (const double dt : dts) {
    MoleState s = s0;
    const int n = static_cast<int>(std::lround(T / dt));
    for (int i = 0; i < n; ++i) I.advance(s, dt, F0 - K * s.z_c);  // the caller's zero-order hold
    const double err_v = std::max({std::abs(s.v_h - ref.v_h), std::abs(s.v_c - ref.v_c), std::abs(s.v_s - ref.v_s)});
    // ZOH force error on the casing: K (z_c(tau) - z_c(t_i)) ~ K v_c (tau - t_i),
    // impulse error over [0,T] ~ K (dt/2) int |v_c| dtau, spread over at least
    // the casing mass: velocity error bound (factor 2 margin for the
    // propagation through the springs and impacts).
    const double bound_v = 2.0 * K * (0.5 * dt) * int_abs_vc / p.m_casing;
    std::printf("[soil] dt = %.1e s: max|dv| = %.3e m/s (bound %.3e), |dz_c| = %.3e m, impacts %d vs %d\n", dt,
                err_v, bound_v, std::abs(s.z_c - ref.z_c), s.n_hammer_impacts, ref.n_hammer_impacts);
    CHECK(s.n_hammer_impacts == ref.n_hammer_impacts);
    CHECK(err_v <= bound_v);
    errs.push_back(err_v);
  }
  // First order: halving dt halves the error.
  for (std::size_t i = 0; i + 1 < errs.size(); ++i) {
    const double ratio = errs[i] / errs[i + 1];
    std::printf("[soil] error ratio %.3f\n", ratio);
    CHECK(ratio > 1.6);
    CHECK(ratio < 2.5);
  }
}

TEST_CASE("energy ledger closes over a stroke", "[coupled][mole]") {
  auto run = [](const MoleParams& p, double F, double T, bool soil) {
    MoleIntegrator I(p);
    MoleState s;
    s.z_c = 2.0;
    I.start_stroke(s);
    const double dt = 2e-5;
    const double K = 2e5, z_eq = s.z_c;
    for (int i = 0; i < static_cast<int>(std::lround(T / dt)); ++i) {
      const double Fi = soil ? F - K * (s.z_c - z_eq) : F;
      I.advance(s, dt, Fi);
    }
    return s;
  };
  const double T = 0.03;

  SECTION("free space") {
    MoleParams p = hp3_like_preset();
    p.gravity = 0.0;
    const MoleState s = run(p, 0.0, T, false);
    const EnergyLedger L = energy_ledger(p, s);
    std::printf("[energy free] released %.6f J = dKE %.6f + dEb %.6f + damper %.6f + impact %.6f; "
                "closure %.3e J (rel %.2e)\n", L.released, L.d_kinetic, L.d_brake, L.damper, L.impact,
                L.closure, L.closure / stroke_energy(p));
    CHECK(L.damper > 0.01);
    CHECK(L.impact > 0.1);
    CHECK(L.gravity == 0.0);
    CHECK(std::abs(L.closure) < 1e-6 * stroke_energy(p));
  }
  SECTION("Mars gravity, tether and constant F_ext") {
    MoleParams p = hp3_like_preset();
    p.gravity = 3.71;
    p.tether_force = 1.5;
    const MoleState s = run(p, -2.0, T, false);
    const EnergyLedger L = energy_ledger(p, s);
    std::printf("[energy const F] W_g %.3e W_ext %.3e W_T %.3e; closure %.3e J (rel %.2e)\n", L.gravity,
                L.external, L.tether, L.closure, L.closure / stroke_energy(p));
    CHECK(std::abs(L.gravity) > 1e-4);
    CHECK(std::abs(L.external) > 1e-4);
    CHECK(std::abs(L.tether) > 1e-4);
    CHECK(std::abs(L.closure) < 1e-6 * stroke_energy(p));
  }
  SECTION("Earth gravity, F_ext from a soil spring updated every call") {
    MoleParams p = hp3_like_preset();
    const MoleState s = run(p, -mole_mass(p) * p.gravity, T, true);
    const EnergyLedger L = energy_ledger(p, s);
    std::printf("[energy soil] W_g %.3e W_ext %.3e; closure %.3e J (rel %.2e)\n", L.gravity, L.external,
                L.closure, L.closure / stroke_energy(p));
    CHECK(std::abs(L.external) > 1e-3);
    CHECK(std::abs(L.closure) < 1e-6 * stroke_energy(p));
  }
  SECTION("odeint cross-check with the soil spring in the right-hand side") {
    MoleParams p = hp3_like_preset();
    MoleState s;
    MoleIntegrator I(p);
    I.start_stroke(s);
    const MoleState r = integrate_odeint(p, s, T, LinearSoil{-mole_mass(p) * p.gravity, 2e5});
    const EnergyLedger L = energy_ledger(p, r);
    std::printf("[energy odeint] closure %.3e J (rel %.2e)\n", L.closure, L.closure / stroke_energy(p));
    CHECK(std::abs(L.closure) < 1e-6 * stroke_energy(p));
  }
}

TEST_CASE("integrator mechanics: resume vs re-init, move, BDF option, input checks", "[coupled][mole]") {
  MoleParams p = hp3_like_preset();
  p.rtol = 1e-10;
  p.atol = 1e-14;
  MoleIntegrator I(p);
  MoleState a;
  I.start_stroke(a);
  MoleState b = a;
  // One long call vs many short calls (history continued) must agree to tolerance.
  I.advance(a, 0.012, 0.0);
  MoleIntegrator J = std::move(I);  // movable, owns the SUNDIALS objects
  for (int i = 0; i < 600; ++i) J.advance(b, 2e-5, 0.0);
  CHECK(a.n_hammer_impacts == b.n_hammer_impacts);
  CHECK(b.z_s == Approx(a.z_s).epsilon(0).margin(1e3 * p.rtol * p.stroke));
  CHECK(b.v_s == Approx(a.v_s).epsilon(0).margin(1e3 * p.rtol * 3.0));

  MoleParams q = p;
  q.use_bdf = true;
  MoleIntegrator B(q);
  MoleState c;
  B.start_stroke(c);
  B.advance(c, 0.012, 0.0);
  CHECK(c.n_hammer_impacts == a.n_hammer_impacts);
  CHECK(c.z_s == Approx(a.z_s).epsilon(0).margin(1e4 * p.rtol * p.stroke));
  CHECK(c.v_s == Approx(a.v_s).epsilon(0).margin(1e4 * p.rtol * 3.0));

  CHECK_THROWS_AS(J.advance(b, -1e-5, 0.0), std::invalid_argument);
  MoleParams bad = p;
  bad.e_hammer = 1.5;
  CHECK_THROWS_AS(MoleIntegrator(bad), std::invalid_argument);
  // Casing acceleration output vs a forward difference of v_c over h; the
  // difference error is ~ jerk * h / 2 with jerk <~ (k_b + k_d)/m_c * 1 m/s.
  const double acc = J.casing_acceleration(b, 0.0);
  const double h = 1e-7;
  MoleState b2 = b;
  J.advance(b2, h, 0.0);
  REQUIRE(b2.n_hammer_impacts == b.n_hammer_impacts);
  REQUIRE(b2.n_return_impacts == b.n_return_impacts);
  const double fd = (b2.v_c - b.v_c) / h;
  std::printf("[accel] casing_acceleration %.6f m/s^2, finite difference %.6f\n", acc, fd);
  CHECK(std::abs(acc) > 1.0);
  CHECK(fd == Approx(acc).epsilon(0).margin(0.5 * (p.k_brake + p.k_drive) / p.m_casing * h));
}
