// Boundary tests: periodic seam in x, standard vs absorbing bottom wall (Eq. 3 vs Eq. 10), and the
// bed builder (sequential deposition + relaxation).  Tolerances are derived in the comments.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "granular/deposition.hpp"
#include "granular/simulation.hpp"
#include "granular_test_util.hpp"

using namespace molesim::granular;
using namespace molesim::granular::testutil;

TEST_CASE("Periodic wrap: a disc crossing x = width reappears at 0", "[granular][boundary]") {
  BedModel m = free_space_model();  // width 0.1 m
  const double x0 = m.width - 1e-3, v = 1.0;
  BedState s = make_state({{kSmall, x0, 1.0, v, 0.0}});
  Simulation sim(m, {}, s, Integrator::RK4, 1e-6);
  sim.advance(5e-3);  // 5 mm: ~20 neighbour-list rebuilds (skin/2 = 0.25 mm), each wraps x
  const double expect = x0 + v * s.t - m.width;
  std::printf("[wrap] x = %.15f, expected %.15f (t = %.6f s, %ld rebuilds)\n", s.x()[0], expect, s.t, sim.rebuilds());
  // positions are wrapped at rebuilds only, so x may exceed the last wrap by < skin/2; here the last
  // rebuild happened after the crossing.  Free flight: exact up to the roundoff of 5000 additions
  // of ~1e-6 m to ~0.1 m (5000 * ulp(0.1) = 7e-14 m): 1e-12 m.
  CHECK(s.x()[0] >= 0.0);
  CHECK(s.x()[0] < 0.5 * m.width);
  CHECK(s.x()[0] == Approx(expect).epsilon(0).margin(1e-12));
}

namespace {
// Two discs with damping and friction on, gravity on, just above the standard wall, approaching each
// other obliquely while drifting in +x: they fall on the wall, collide, slide and rub.  xc is the
// x of their midpoint; positions are wrapped into [0, width).
struct PairRun {
  std::vector<double> rel_x, rel_y, ya, yb, vxa, vya, vxb, vyb;
};
PairRun pair_run(double xc) {
  BedModel m;
  m.width = 0.02;  // 10 cells of 2.1 mm
  m.bottom.kind = BottomKind::Standard;
  auto wrap = [&](double x) { return x - m.width * std::floor(x / m.width); };
  const double ya = kSmall.radius + 0.2e-3, yb = kLarge.radius + 0.5e-3;
  BedState s = make_state({{kSmall, wrap(xc - 1.0e-3), ya, 0.25, -0.05}, {kLarge, wrap(xc + 0.6e-3), yb, -0.05, 0.0}});
  Simulation sim(m, {}, s, Integrator::RK4, 1e-6);
  PairRun r;
  for (int k = 0; k < 6; ++k) {  // 6 ms: the oblique collision (first 2 ms), then both land and slide
    sim.advance(1e-3);
    const std::size_t a = idx(s, 0), b = idx(s, 1);
    r.rel_x.push_back(wrap_dx(s.x()[b] - s.x()[a], m.width));
    r.rel_y.push_back(s.y()[b] - s.y()[a]);
    r.ya.push_back(s.y()[a]);
    r.yb.push_back(s.y()[b]);
    r.vxa.push_back(s.vx()[a]);
    r.vya.push_back(s.vy()[a]);
    r.vxb.push_back(s.vx()[b]);
    r.vyb.push_back(s.vy()[b]);
  }
  return r;
}
}  // namespace

TEST_CASE("Periodic seam: a pair straddling x = 0 interacts exactly as the same pair in the middle", "[granular][boundary]") {
  const PairRun seam = pair_run(0.0), mid = pair_run(0.01);
  // sanity: the pair did collide across the seam: disc A's vx = 0.25 m/s is gone after 1 ms (wall
  // friction alone could take at most mu g * 1 ms = 7e-3 m/s of it).
  CHECK(seam.vxa[0] < 0.2);
  double dpos = 0.0, dvel = 0.0;
  for (std::size_t k = 0; k < seam.rel_x.size(); ++k) {
    dpos = std::max({dpos, std::abs(seam.rel_x[k] - mid.rel_x[k]), std::abs(seam.rel_y[k] - mid.rel_y[k]),
                     std::abs(seam.ya[k] - mid.ya[k]), std::abs(seam.yb[k] - mid.yb[k])});
    dvel = std::max({dvel, std::abs(seam.vxa[k] - mid.vxa[k]), std::abs(seam.vya[k] - mid.vya[k]),
                     std::abs(seam.vxb[k] - mid.vxb[k]), std::abs(seam.vyb[k] - mid.vyb[k])});
  }
  std::printf("[seam] vx of A after 1 ms %.4f m/s (start 0.25); max |seam - middle|: positions %.3e m, velocities %.3e m/s\n",
              seam.vxa[0], dpos, dvel);
  // The two runs differ only by the roundoff of x near 0.02 vs 0.01 (ulp 3.5e-18 m, ~3e-16 m after
  // 6000 steps), amplified at contact events: Eq. 3's force jumps by m_r eta_n v_n at first touch, so
  // a touch-time shift dt_e costs eta_n v_n dt_e in velocity (observed: 1e-13 m, 2e-11 m/s).  Later
  // wall bounces amplify it further (1e-8 m/s after 20 ms), hence the 6 ms window.  A missed or doubled
  // image pair would change positions by O(overlap) ~ 1e-6 m and velocities by O(0.1 m/s).
  // Tolerances: 1e-12 m and 1e-9 m/s.
  CHECK(dpos < 1e-12);
  CHECK(dvel < 1e-9);
}

namespace {
// A small disc starting 1 um above the bottom wall, moving down at v0: rebound speed / impact speed.
double drop_ratio(BottomKind kind, double v0) {
  BedModel m;
  m.width = 0.02;
  m.bottom.kind = kind;
  BedState s = make_state({{kSmall, 0.01, kSmall.radius + 1e-6, 0.0, -v0}});
  Simulation sim(m, {}, s, Integrator::RK4, 1e-7);
  double v_up = 0.0;
  for (int k = 0; k < 20'000; ++k) {  // 2 ms: contact ~0.3 ms, then 1.7 ms of flight/rest
    sim.step();
    v_up = std::max(v_up, s.vy()[0]);
  }
  return v_up / v0;
}

// A vertical column of N small discs on the bottom wall, placed at the exact static overlaps of a
// Hookean chain under gravity: contact i/(i+1) carries (N-1-i) m g, the wall N m g.
BedState column(const BedModel& m, int N) {
  const double r = kSmall.radius, mg = kSmall.mass * m.gravity, k = m.grain.k;
  std::vector<DiscInit> d;
  double y = r - N * mg / k;
  for (int i = 0; i < N; ++i) {
    d.push_back({kSmall, 0.01, y, 0.0, 0.0});
    y += 2.0 * r - (N - 1 - i) * mg / k;
  }
  return make_state(d);
}
}  // namespace

TEST_CASE("Absorbing wall: a dropped disc rebounds far less than from the standard wall", "[granular][boundary]") {
  const double v0 = 0.3;
  const double r_std = drop_ratio(BottomKind::Standard, v0), r_abs = drop_ratio(BottomKind::Absorbing, v0);
  // Standard wall = Eq. 3 against a plane (m_r = m): e = exp(-gamma t1) as in the two-disc test, with
  // w0^2 = k/m.  Gravity changes the rebound by at most g t_c / v0 ~ 1 %: tolerance 2 g t_c / v0.
  const ContactLaw c;
  const double w0 = std::sqrt(c.k / kSmall.mass), g = 0.5 * c.eta_n, w = std::sqrt(w0 * w0 - g * g);
  const double t1 = std::atan(w / g) / w, e = std::exp(-g * t1), tc = t1 + 0.5 * std::numbers::pi / w0;
  std::printf("[drop] rebound/impact: standard %.5f (analytic %.5f), absorbing %.3e\n", r_std, e, r_abs);
  CHECK(r_std == Approx(e).epsilon(0).margin(2.0 * 9.81 * tc / v0));
  // Absorbing wall, Eq. 10: the dashpot stops the disc within v0/eta_n = 30 um < the 60 um backstop,
  // and k_w delta is gated by theta(v_n) like the dashpot, so nothing pushes the disc back up: the
  // rebound is zero up to the k_w = 1 N/m spring's share, sqrt(k_w/m) * v0/eta_n / v0 = 0.02.
  CHECK(r_abs < 0.02);
  CHECK(r_abs < 0.05 * r_std);
}

TEST_CASE("Absorbing wall: a column hit at the top gets far less reflected wave energy back", "[granular][boundary]") {
  const int N = 8;
  const double v0 = 1e-3;  // small: the dynamic overlaps (~v0/w0 = 1.5e-7 m) stay below the static ones
                           // (>= m g / k = 2.2e-7 m), so the chain stays closed and nearly linear
  const double E0 = 0.5 * kSmall.mass * v0 * v0;
  double returned[2] = {0, 0}, rest_v[2] = {0, 0};
  for (const auto kind : {BottomKind::Standard, BottomKind::Absorbing}) {
    BedModel m;
    m.width = 0.02;
    m.bottom.kind = kind;
    BedState s = column(m, N);
    Simulation sim(m, {}, s, Integrator::RK4, 1e-6);
    sim.freeze_wall_preload();  // the absorbing wall's static reaction (no effect on the standard wall)
    sim.advance(2e-3);
    const int ki = kind == BottomKind::Standard ? 0 : 1;
    for (std::size_t i = 0; i < s.n; ++i) rest_v[ki] = std::max(rest_v[ki], std::abs(s.vy()[i]));
    // hit: the top disc gets -v0
    s.vy()[idx(s, N - 1)] = -v0;
    sim.invalidate();
    // The pulse runs down at c ~ 2 r sqrt(k/m) = 8 m/s (0.9 ms for the 7 mm column) and back: it
    // returns to the top half around t = 2.2-2.4 ms.  Returned energy: max KE of the top half in
    // [1.5, 3.5] ms, after the incident pulse has left it (KE of the top half < 2 % E0 at 1.2 ms).
    for (int k = 0; k < 35; ++k) {
      sim.advance(1e-4);
      if (k + 1 < 15) continue;
      double ke = 0.0;
      for (int j = N / 2; j < N; ++j) {
        const std::size_t i = idx(s, static_cast<std::uint32_t>(j));
        ke += 0.5 * s.m[i] * (s.vx()[i] * s.vx()[i] + s.vy()[i] * s.vy()[i]);
      }
      returned[ki] = std::max(returned[ki], ke / E0);
    }
  }
  // Expected: a dashpot C = m eta_n = 0.22 N s/m terminating a chain of impedance Z = sqrt(k m) =
  // 0.148 N s/m reflects the fraction R^2 = ((Z - C)/(Z + C))^2 = 0.038 of the energy; the standard
  // wall reflects ~all of it (the grain dashpots take a part on the way).  We allow 2 R^2 for the
  // theta gating (no dashpot on the rebound) and the discreteness of the chain.
  const double Z = std::sqrt(1e3 * kSmall.mass), C = kSmall.mass * 1e4, R2 = std::pow((Z - C) / (Z + C), 2);
  std::printf("[column] at rest before the hit: max |v| standard %.2e, absorbing %.2e m/s; returned KE/E0 in the top half: "
              "standard %.4f, absorbing %.4f, ratio %.4f (R^2 = %.4f)\n",
              rest_v[0], rest_v[1], returned[0], returned[1], returned[1] / returned[0], R2);
  CHECK(returned[0] > 0.1);                   // the standard wall does send the wave back
  CHECK(returned[1] / returned[0] < 2.0 * R2);
  // At rest: the placement is exact (roundoff only); the absorbing wall's extra k_w delta_w term
  // (1e-3 of the preload, gated by theta) can kick the column by at most k_w delta_w / (m eta_n) ~ 8e-6
  // m/s.  Both far below v0.
  CHECK(rest_v[0] < 1e-9);
  CHECK(rest_v[1] < 1e-5);
}

TEST_CASE("Absorbing wall without the frozen preload cannot carry a resting column", "[granular][boundary]") {
  BedModel m;
  m.width = 0.02;
  m.bottom.kind = BottomKind::Absorbing;
  BedState s = column(m, 8);
  Simulation sim(m, {}, s, Integrator::RK4, 1e-6);  // no freeze_wall_preload()
  sim.advance(2e-3);
  double vmax = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) vmax = std::max(vmax, std::abs(s.vy()[i]));
  // Eq. 10 alone (theta(0) = 0): the column sinks at ~ N g / eta_n = 8 mm/s onto the backstop.
  std::printf("[column no preload] max |v| after 2 ms: %.3e m/s\n", vmax);
  CHECK(vmax > 1e-4);
}

TEST_CASE("Bed builder: deposit + relax of 300 discs comes to rest without large overlaps", "[granular][bed]") {
  DepositionParams dp;
  dp.width = 0.03;
  dp.species = {kSmall, kLarge};
  dp.fractions = {0.5, 0.5};
  dp.particles = 300;
  dp.seed = 11;
  BedState s = deposit(dp);
  BedModel m;
  m.width = dp.width;
  m.bottom.kind = BottomKind::Absorbing;  // relax must use a standard wall whatever the model says
  const RelaxParams rp;
  const RelaxReport rep = relax(m, s, rp);
  // overlaps after relaxation
  double max_pair = 0.0, max_wall = 0.0, min_bottom = 1e300;
  for (std::size_t i = 0; i < s.n; ++i) {
    min_bottom = std::min(min_bottom, s.y()[i] - s.r[i]);
    max_wall = std::max(max_wall, (s.r[i] - s.y()[i]) / s.r[i]);
    for (std::size_t j = i + 1; j < s.n; ++j) {
      const double dx = wrap_dx(s.x()[j] - s.x()[i], m.width), dy = s.y()[j] - s.y()[i];
      const double delta = s.r[i] + s.r[j] - std::hypot(dx, dy);
      if (delta > 0.0) max_pair = std::max(max_pair, delta / std::min(s.r[i], s.r[j]));
    }
  }
  double wsum = 0.0, rmean = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    wsum += s.m[i] * m.gravity;
    rmean += s.r[i] / static_cast<double>(s.n);
  }
  // Hydrostatic estimate: the deepest contact carries the weight of one column of discs,
  // W / (width / 2 r_mean); force chains concentrate this by a few -> bound 5x, as a fraction of R1.
  const double hydro = wsum / (m.width / (2.0 * rmean)) / m.grain.k / kSmall.radius;
  std::printf("[bed] converged %d after %.3f s (%ld steps), KE/disc %.3e J (threshold %.3e); max overlap: pair %.4f r, wall %.4f r "
              "(hydrostatic %.4f r); lowest disc bottom %.3e m; surface %.4f m\n",
              rep.converged, rep.time, rep.steps, rep.kinetic_per_disc, rep.threshold, max_pair, max_wall, hydro, min_bottom, s.surface_y);
  CHECK(rep.converged);
  CHECK(rep.kinetic_per_disc < rep.threshold);
  CHECK(max_pair < 5.0 * hydro);
  CHECK(max_wall < 5.0 * hydro);
  CHECK(max_pair < 0.05);
  // no disc below the wall: its lowest point is above y = -(largest wall overlap)
  CHECK(min_bottom > -5.0 * hydro * kSmall.radius);
  double min_y = 1e300;
  for (std::size_t i = 0; i < s.n; ++i) min_y = std::min(min_y, s.y()[i]);
  CHECK(min_y > 0.5 * kSmall.radius);  // every centre well above the wall plane y = 0
  // relax leaves the bed at rest with the clock reset
  double vmax = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) vmax = std::max({vmax, std::abs(s.vx()[i]), std::abs(s.vy()[i])});
  CHECK(vmax == 0.0);
  CHECK(s.t == 0.0);
  // surface height ~ packing: 300 discs of mean area pi r^2 at packing fraction 0.8-0.9 over 3 cm
  double area = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) area += std::numbers::pi * s.r[i] * s.r[i];
  CHECK(s.surface_y > area / m.width / 0.95);
  CHECK(s.surface_y < area / m.width / 0.7);
}
