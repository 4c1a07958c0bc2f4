// The HP3 preset (mole/three_mass.cpp, docs/mole.md) against the READ design numbers of the HP3 mole:
// ~900 N forward drive against a 5-7 N residual recoil that hull friction must balance, and a second,
// weaker blow when the suppressor returns (Spohn's logbook; DLR's cut-away caption).  Free space: no
// gravity, no soil, so every force on the casing is the mechanism's own.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "mole/three_mass.hpp"

using namespace molesim::mole;

namespace {

struct Stroke {
  double peak_drive = 0.0;    // N, largest drive spring force
  double peak_recoil = 0.0;   // N, largest backward force of the brake spring + damper on the casing
  double first_blow = 0.0;    // N s, impulse of the first hammer-anvil impact on the casing
  double second_blow = 0.0;   // N s, impulse of the first return impact on the casing
  double v_hammer = 0.0;      // m/s, closing speed of the first hammer impact
  double momentum = 0.0;      // kg m/s, total at the end
  double closure = 0.0;       // J, energy ledger closure
  double rest_time = -1.0;    // s, mechanism at rest (hammer on anvil, suppressor on its stop)
  double zc_min = 0.0, zc_max = 0.0;  // m, the casing's excursion from its start (+ = forward, into the soil)
  double supp_travel = 0.0;   // m, the suppressor's largest travel back from its stop relative to the casing
  double com_drift = 0.0;     // m, largest |change| of the centre of mass (internal forces: 0)
};

Stroke free_stroke(MoleParams p, double T = 0.6) {
  p.gravity = 0.0;
  MoleIntegrator mi(p);
  MoleState s;
  mi.start_stroke(s);
  Stroke r;
  r.peak_drive = drive_force(p, s);  // at release: k_d (p + d)
  const double M = p.m_hammer + p.m_casing + p.m_suppressor;
  const auto com = [&] { return (p.m_hammer * s.z_h + p.m_casing * s.z_c + p.m_suppressor * s.z_s) / M; };
  const double com0 = com(), zc0 = s.z_c, rs0 = s.z_s - s.z_c;  // the suppressor starts on its stop
  const double dt = 2e-5;
  for (double t = 0.0; t < T; t += dt) {
    mi.advance(s, dt, 0.0);
    r.peak_drive = std::max(r.peak_drive, drive_force(p, s));
    r.peak_recoil = std::max(r.peak_recoil, brake_force(p, s));
    r.zc_min = std::min(r.zc_min, s.z_c - zc0);
    r.zc_max = std::max(r.zc_max, s.z_c - zc0);
    r.supp_travel = std::max(r.supp_travel, rs0 - (s.z_s - s.z_c));
    r.com_drift = std::max(r.com_drift, std::abs(com() - com0));
    // at rest inside: the suppressor pressed onto its stop, the hammer (free of any force in free space
    // once the push-only spring is at its free length) still relative to the casing
    const bool still = s.suppressor_on_stop && std::abs(s.v_h - s.v_c) < 5e-3;
    if (!still) r.rest_time = -1.0;
    else if (r.rest_time < 0) r.rest_time = s.t;
  }
  for (const ImpactEvent& e : mi.impact_log()) {
    const bool h = e.contact == Contact::HammerAnvil;
    double& slot = h ? r.first_blow : r.second_blow;
    if (slot != 0.0) continue;
    const double m1 = h ? p.m_hammer : p.m_suppressor;
    slot = m1 * p.m_casing / (m1 + p.m_casing) * (e.v_rel_post - e.v_rel_pre);
    if (h) r.v_hammer = -e.v_rel_pre;
  }
  r.momentum = total_momentum(p, s);
  r.closure = energy_closure_error(p, s);
  return r;
}

}  // namespace

TEST_CASE("HP3 preset in free space: ~900 N drive, 5-7 N residual recoil, a second weaker blow", "[mole][hp3]") {
  const MoleParams p = hp3_preset();
  const Stroke r = free_stroke(p);
  std::printf("HP3 free space: drive %.1f N, recoil %.2f N (preload %.1f N), blows %.4f / %.4f N s, v_h %.3f m/s, rest %.3f s\n",
              r.peak_drive, r.peak_recoil, p.brake_preload, r.first_blow, r.second_blow, r.v_hammer, r.rest_time);
  // The drive spring's peak force is k_d (p + d) at release, 900 N by construction: within round-off.
  CHECK(r.peak_drive == Approx(900.0).epsilon(1e-9));
  // The stroke energy split by momentum between hammer and suppressor (the casing, held only by the
  // 5 N preload over the sub-ms flight, takes < 1 % of it): v_h = sqrt(2 E m_s / (m_h (m_h + m_s))).
  const double E = stroke_energy(p);
  const double vh = std::sqrt(2.0 * E * p.m_suppressor / (p.m_hammer * (p.m_hammer + p.m_suppressor)));
  CHECK(r.v_hammer == Approx(vh).epsilon(0.01));
  // READ: 5-7 N of residual recoil.  The preload alone is the lower bound; the soft spring may add a little.
  CHECK(r.peak_recoil >= p.brake_preload);
  CHECK(r.peak_recoil <= 7.0);
  // READ: ~900 N forward vs 5-7 N backward: the ratio is 130-180; ours must be of that order (> 100).
  CHECK(r.peak_drive / r.peak_recoil > 100.0);
  // READ: the returning suppressor gives a second, weaker blow.
  REQUIRE(r.second_blow > 0.0);
  CHECK(r.second_blow < r.first_blow);
  // Internal forces only: momentum stays zero to CVODE's tolerance scale (rtol 1e-9 of ~0.3 N s).
  CHECK(std::abs(r.momentum) < 1e-6);
  CHECK(std::abs(r.closure) < 1e-6 * E);
  // The mechanism comes to rest within the stroke (the stroke cycle ends at rest), well before 0.6 s.
  CHECK(r.rest_time > 0.0);
  // How far the casing itself moves in free space (the mechanism's share of a stroke's recoil in soil):
  // the centre of mass stays put (zero momentum from release, internal forces only), so the casing
  // moves by -(m_h dr_h + m_s dr_s) / M for the hammer's and suppressor's moves dr relative to it: while
  // the suppressor travels back against the soft brake, the casing and hammer swing forward, and they
  // come back together at the second blow.
  std::printf("HP3 free space: casing excursion %+.2f / %+.2f mm, suppressor travel %.2f mm, centre-of-mass drift %.1e m\n",
              1e3 * r.zc_min, 1e3 * r.zc_max, 1e3 * r.supp_travel, r.com_drift);
  CHECK(r.com_drift < 1e-9);  // CVODE's atol 1e-12 m per state, over the stroke
  const double M = p.m_hammer + p.m_casing + p.m_suppressor;
  // Leaving the drive, the suppressor carries p = m_s v_s = m_h v_h (p^2 = 2 E m_h m_s / (m_h + m_s)) and
  // hammer + casing carry -p; their relative motion holds p^2 / (2 mu), mu = m_s (m_h + m_c) / M, which
  // the hammer-anvil impacts cannot change (internal to hammer + casing) and the push-only drive spring
  // can only raise (it pushes the two apart).  The brake takes it at no more than its peak force, so the
  // suppressor travels at least p^2 / (2 mu F_max) (41.8 mm for this preset) ...
  const double p2 = 2.0 * E * p.m_hammer * p.m_suppressor / (p.m_hammer + p.m_suppressor);
  const double mu = p.m_suppressor * (p.m_hammer + p.m_casing) / M;
  CHECK(r.supp_travel >= p2 / (2.0 * mu * r.peak_recoil));
  // ... and the casing swings forward less than the suppressor travels back (m_s / M < 1 of it)
  CHECK(r.zc_max > 0.0);
  CHECK(r.zc_max < r.supp_travel);
}

TEST_CASE("HP3 preset: the brake preload holds the suppressor on its stop, the push-only drive never pulls", "[mole][hp3]") {
  MoleParams p = hp3_preset();
  p.gravity = 9.81;
  const MoleGeometry g = geometry(p);
  // on the stop, the spring pressed by F0: k_b (w0 - b) = F0
  CHECK(p.k_brake * (g.brake_rest - g.stop) == Approx(p.brake_preload).epsilon(1e-12));
  CHECK(g.brake_eq == g.stop);
  MoleState s;
  apply_wound_state(p, s);
  CHECK(brake_force(p, s) == Approx(p.brake_preload).epsilon(1e-12));
  // push only: drawn apart beyond the free length the drive force is 0, not a pull
  s.z_s -= 0.01;
  CHECK(drive_compression(p, s) < 0.0);
  CHECK(drive_force(p, s) == 0.0);
  CHECK(drive_energy(p, s) == 0.0);
  MoleParams b = p;
  b.drive_push_only = false;
  CHECK(drive_force(b, s) < 0.0);
  // upside down (g < 0) with a weight above the preload the suppressor hangs off its stop
  MoleParams u = p;
  u.gravity = -2.0 * p.brake_preload / (p.m_hammer + p.m_suppressor);
  const MoleGeometry gu = geometry(u);
  CHECK(gu.brake_eq < gu.stop);
  CHECK(u.k_brake * (gu.brake_rest - gu.brake_eq) == Approx(-(u.m_hammer + u.m_suppressor) * u.gravity).epsilon(1e-12));
}

TEST_CASE("KRET preset: the READ 0.5 kg, the HP3 preset's mechanism scaled by mass", "[mole][kret]") {
  const MoleParams k = kret_preset();
  CHECK(k.m_hammer + k.m_casing + k.m_suppressor == Approx(0.5).epsilon(1e-12));
  const Stroke r = free_stroke(k);
  std::printf("KRET free space: drive %.1f N, recoil %.2f N, blows %.4f / %.4f N s\n", r.peak_drive, r.peak_recoil,
              r.first_blow, r.second_blow);
  // every force scales with the mass ratio, every speed and time is the HP3 preset's
  const Stroke h = free_stroke(hp3_preset());
  const double ratio = 0.5 / 0.86;
  CHECK(r.peak_drive == Approx(ratio * h.peak_drive).epsilon(1e-6));
  CHECK(r.peak_recoil == Approx(ratio * h.peak_recoil).epsilon(1e-3));
  CHECK(r.v_hammer == Approx(h.v_hammer).epsilon(1e-6));
  CHECK(r.second_blow < r.first_blow);
}
