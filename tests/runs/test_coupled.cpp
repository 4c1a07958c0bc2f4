// Coupled bed + mole runs (runs/hammer.hpp, coupling/mole_coupler.hpp) on a SMALL bed.
// The mole alone is tested in test_three_mass.cpp; here only what needs the grains.
//
// ctest runs every TEST_CASE in its own process, so "one bed per file" means one bed per process:
// it is built once (deposition + relaxation, ~3 s for 4000 discs) and every run takes a copy.  The
// HDF5 cache is not used (bed.cache = false), so a run never depends on a stale cache entry.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "coupling/mole_coupler.hpp"
#include "runs/hammer.hpp"
#include "scenarios/scenario.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

using namespace molesim::scenarios;
using namespace molesim::io;
using namespace molesim::runs;

namespace {

// Small bed: 10 cm wide, 6000 discs (~13 cm deep), absorbing bottom; a 12 cm, 60 deg cone mole whose
// tip starts 5 cm deep (so ~8 cm of grains below the tip: the HP3 preset's first stroke alone goes ~2.4 cm).  Every other key is the schema default
// (the HP3 preset); material.k is pinned so the tests do not follow a recalibration.
const char* kBase = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 2
plot = false

[bed]
width = 0.1
particles = 6000
bottom = "absorbing"
relax_max_time = 1.0
cache = false

[material]
k = 1.5e3

[mole]
length = 0.12
initial_depth = 0.05
settle_time = 0.03

[hammer]
strokes = 3
stroke_max_time = 0.06
)";

Scenario scenario(const std::vector<std::string>& sets = {}) {
  return Scenario::from_string(kBase, sets, "test_coupled");
}

const molesim::granular::BedState& shared_bed() {
  static const molesim::granular::BedState bed = [] {
    const auto t0 = std::chrono::steady_clock::now();
    BedInfo info;
    auto b = make_bed(scenario(), &info);
    std::printf("[bed] %zu discs, relaxed in %.3f s simulated (converged %d), %.1f s wall\n", b.n, info.relax.time,
                int(info.relax.converged), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return b;
  }();
  return bed;
}

HammerResult hammer(const Scenario& sc, const char* label) {
  HammerResult r = run_hammer(sc, shared_bed(), mole_tip(sc));
  if (!r.incomplete.empty()) std::printf("[%s] incomplete: %s\n", label, r.incomplete.c_str());
  std::printf("[%s] %zu discs, slice fraction %.4f, %ld steps, %.1f s wall, final depth %.5f m, "
              "mean progress %.3e m/stroke\n",
              label, r.particles, r.slice_fraction, r.steps, r.wall_s, r.final_depth, r.mean_progress);
  for (const auto& s : r.strokes)
    std::printf("  stroke %d: depth %.5f progress %+.3e recoil %.3e v_peak %.3f dur %.4f rest %d | E_rel %.4e "
                "W_bed %.4e W_bed(bed side) %.4e closure %.2e | max overlap/r %.4f\n",
                s.index, s.depth, s.progress, s.recoil, s.v_peak, s.duration, int(s.at_rest), s.released,
                s.work_bed, s.work_bed_bedside, s.closure, s.max_overlap_fraction);
  std::fflush(stdout);
  return r;
}

// Largest overlap / min(r_i, r_j) over grain pairs of the relaxed bed (no mole) whose midpoint lies
// between depths d0 and d1 below the free surface.
double bed_max_overlap(const molesim::granular::BedState& s, double W, double d0, double d1) {
  double worst = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double di = s.surface_y - s.y()[i];
    if (di < d0 - 2e-3 || di > d1 + 2e-3) continue;
    for (std::size_t j = i + 1; j < s.n; ++j) {
      double dx = s.x()[j] - s.x()[i];
      dx -= W * std::round(dx / W);
      const double dy = s.y()[j] - s.y()[i];
      const double rr = s.r[i] + s.r[j];
      if (std::abs(dy) > rr || std::abs(dx) > rr) continue;
      const double dm = s.surface_y - 0.5 * (s.y()[i] + s.y()[j]);
      if (dm < d0 || dm > d1) continue;
      const double delta = rr - std::sqrt(dx * dx + dy * dy);
      if (delta > 0.0) worst = std::max(worst, delta / std::min(s.r[i], s.r[j]));
    }
  }
  return worst;
}
}  // namespace

TEST_CASE("coupled: energy ledger closes and bed-side work matches mole-side work", "[coupled][hammer]") {
  // Sample every step so the zero-order-hold error can be bounded from the series.
  const Scenario sc = scenario({"hammer.sample_every=2e-5"});
  const HammerResult r = hammer(sc, "ledger");
  REQUIRE(r.strokes.size() == 3);
  const double dt = sc.f("run.dt");
  for (const auto& s : r.strokes) {
    INFO("stroke " << s.index);
    // The mole ledger is integrated by CVODE with the hold force as a known input: closure is set by
    // the integration tolerances (rtol 1e-8 class), measured ~3e-8.  1e-6 leaves a margin of 30.
    CHECK(s.closure < 1e-6);
    REQUIRE(s.released > 0.0);
    // Bed work must be a substantial part of the released energy (else the comparison is empty).
    CHECK(s.work_bed > 0.01 * s.released);

    // Mole side: W_m = sum_k F_k (z_{k+1} - z_k)   (force held over the step, casing moves with
    // the mole's dynamics).  Bed side: W_b = sum_k F_k v_k dt   (casing prescribed at the start-of-step
    // velocity v_k).  Hence W_m - W_b = sum_k F_k int_step (v - v_k) dt, and for a velocity that is
    // monotone within a step |int (v - v_k)| <= |v_{k+1} - v_k| dt, so
    //     |W_m - W_b| <= B = dt sum_k |F_k| |v_{k+1} - v_k|.
    // (Hammer impacts land inside steps: this is where most of B comes from.)
    double B = 0.0, v_prev = 0.0;
    bool first = true;
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      if (static_cast<int>(r.stroke[k]) != s.index) continue;
      if (!first) B += dt * std::abs(r.f_bed[k]) * std::abs(r.v_c[k] - v_prev);
      first = false;
      v_prev = r.v_c[k];
    }
    const double diff = std::abs(s.work_bed - s.work_bed_bedside);
    const double rel = diff / std::abs(s.work_bed);
    std::printf("  stroke %d: |W_mole - W_bed| = %.3e J (%.2f %%), ZOH bound B = %.3e J\n", s.index, diff,
                100.0 * rel, B);
    // 10 %: the hold error is first order, ~ (a dt / 2) / v relative to the work; with dt = 2e-5 s
    // against the ~1 ms impact pulse it is measured at 0.6-1.0 % (10 % = 10x margin, still fails if
    // the two accumulators drift apart).  The bound B is the sharper check: measured diff ~ 0.4-0.6 B.
    // (B misses the first step of each stroke: no start velocity in the series; it is a lower bound
    // of the true B, which only makes the check stricter.)
    CHECK(rel < 0.10);
    CHECK(diff <= B);
  }
}

TEST_CASE("coupled: depth after three strokes converges as the coupling step is halved", "[coupled][hammer]") {
  const HammerResult a = hammer(scenario({"run.dt=2e-5"}), "dt=2e-5");
  const HammerResult b = hammer(scenario({"run.dt=1e-5"}), "dt=1e-5");
  REQUIRE(a.strokes.size() == b.strokes.size());
  double d = 0.0;
  for (std::size_t k = 0; k < a.strokes.size(); ++k) d = std::max(d, std::abs(a.strokes[k].depth - b.strokes[k].depth));
  const double prog = 0.5 * (a.mean_progress + b.mean_progress);
  std::printf("  max over strokes |depth(2e-5) - depth(1e-5)| = %.3e m = %.3f x mean progress (%.3e m/stroke); "
              "final depths %.6f / %.6f m\n", d, d / prog, prog, a.final_depth, b.final_depth);
  REQUIRE(prog > 0.0);
  // The zero-order hold is first order: halving dt should change the depth by about the dt error
  // itself.  The casing moves ~1 mm per stroke and the DEM path is chaotic, so the comparison is to the
  // per-stroke progress: a quarter of a stroke's progress (measured: 0.02x, at every stroke's end).
  CHECK(d < 0.25 * prog);
}

// The issue's claim "the free mole makes far less progress than the held one" does NOT hold on this
// Earth-gravity bed, and we do not tune it into passing.  Measured with the old mapping (the mole in its
// own 1.5 mm slice, f = 0.071; 3 strokes): held 1.78 mm/stroke, free (hull_mu 0, 3 mm clearance)
// 3.59 mm/stroke: the slice weight of the mole holds it against the recoil, so hull friction only adds
// drag to the forward motion.  With a tether pull of 8 N (3D, ~ the whole mole's weight, so the net
// weight is ~0) both backed out, the held one more slowly (-2.8 vs -4.0 mm/stroke): the InSight
// mechanism.  Under the one-slice mapping (issue 14: the mole in the bed's b = 7.39 mm slice, f = 0.349,
// 4.9x heavier against the same hull grip -- a slab's hull contacts scale as 2b/(pi D), its mass as
// 4b/(pi D)) both still back out with the tether, but the held and the free mole no longer separate
// over 3 strokes on this 4,000-disc bed (measured: held -1.90, free -1.72 mm/stroke).  Asserted: both
// back out; the held-vs-free contrast is an open question for the static-friction law (issue 14, item 1).
TEST_CASE("coupled: without weight to hold it, the held and the frictionless unconfined mole both back out", "[coupled][hammer]") {
  const HammerResult held = hammer(scenario({"mole.tether_force=8"}), "held+tether");
  const HammerResult free_ = hammer(scenario({"mole.tether_force=8", "mole.hull_mu=0", "mole.clearance=3e-3"}), "free+tether");
  std::printf("  mean progress with tether: held %.3e, free %.3e m/stroke\n", held.mean_progress, free_.mean_progress);
  // both back out by more than the dt-convergence noise (0.02 x progress, test above) per stroke
  CHECK(held.mean_progress < -0.3e-3);
  CHECK(free_.mean_progress < -0.3e-3);
}

TEST_CASE("coupled: static overlaps under the mole stay small", "[coupled][hammer]") {
  const Scenario sc = scenario({"hammer.strokes=1", "hammer.stroke_max_time=0.12"});
  const HammerResult r = hammer(sc, "overlap");
  REQUIRE(r.strokes.size() == 1);
  const double ov = r.strokes[0].max_overlap_fraction;
  // Reference 1: the undisturbed relaxed bed's own largest overlap over the depth range the measure
  // covers (surface to 2 cm below the tip): the lithostatic load alone, k = 1.5e3 N/m.
  const double ref = bed_max_overlap(shared_bed(), sc.f("bed.width"), 0.0, r.final_depth + 0.02);
  // Reference 2: the mole's slice weight W = f (m_h + m_c + m_s) g shared by the tip contacts,
  // n = 2 flanks x flank length / mean grain diameter, loading grain-grain contacts of stiffness k:
  // mean overlap W / (k n) over the small radius (overlap fraction uses min(r_i, r_j)).
  const double W = r.slice_fraction * (sc.f("mole.m_hammer") + sc.f("mole.m_casing") + sc.f("mole.m_suppressor")) *
                   sc.f("bed.gravity");
  const double flank = 0.5 * sc.f("mole.diameter") / std::sin(0.5 * sc.f("mole.tip_angle_deg") * M_PI / 180.0);
  const double n = std::round(2.0 * flank / (sc.f("bed.small_radius") + sc.f("bed.large_radius")));
  const double est = W / (sc.f("material.k") * n) / sc.f("bed.small_radius");
  // Contact forces in a static 2D packing have an exponential tail: the expected largest of n is
  // H_n = sum 1/i times the mean.
  double Hn = 0.0;
  for (int i = 1; i <= static_cast<int>(n); ++i) Hn += 1.0 / i;
  const double bound = ref + Hn * est;
  std::printf("  max overlap/r near the casing %.4f (stroke ended at rest: %d); bed alone (0-%.3f m) %.4f; "
              "mole estimate W/(k n r) = %.4f (W %.3f N, n %.0f, H_n %.2f); bound %.4f\n",
              ov, int(r.strokes[0].at_rest), r.final_depth + 0.02, ref, est, W, n, Hn, bound);
  // The issue asks for "a few % of a radius"; with k = 1.5e3 the bed ALONE already reaches ~5 % at
  // these depths, so the check is: the mole adds no more than its weight can explain.
  CHECK(ov < bound);
  CHECK(ov > 0.0);  // the measure sees contacts at all
}

TEST_CASE("coupled: stepped penetration of the held mole", "[coupled][hammer]") {
  // on the static-friction law of the mole scenarios: under the viscous Eq. 4 the HP3 preset's mole
  // sinks ~25 mm per stroke through this soft bed and reaches its bottom in stroke 4; whole strokes,
  // each ending at rest (the HP3 suppressor returns ~0.1 s after the blow)
  const HammerResult r = hammer(scenario({"hammer.strokes=3", "material.tangential=spring", "hammer.stroke_max_time=0.8",
                                          "hammer.rest_damping=60"}), "stepped");
  REQUIRE(r.strokes.size() == 3);
  for (const auto& s : r.strokes) {
    INFO("stroke " << s.index);
    // depth non-decreasing within the recoil of the stroke (the casing may end a stroke backed off
    // by at most its largest backward excursion) ...
    CHECK(s.progress >= -s.recoil);
    // ... and, stepped penetration, every stroke gains depth (measured with the HP3 preset: 13.2, 6.1,
    // 3.3 mm, recoil 7-10 mm, every stroke at rest)
    CHECK(s.progress > 0.0);
  }
  CHECK(r.mean_progress > 0.0);
}


TEST_CASE("coupled: the quench rest solver ends every stroke at rest and its ledger closes", "[coupled][hammer]") {
  // hammer.rest_solver = "quench" with no damping at all: after the blow the grains and the mole move
  // undamped and are stopped whenever their forces' power turns negative (docs/coupling.md, "Rest
  // solvers").  A stroke then ends at rest only on a static state that holds for hammer.rest_window
  // (5 ms of undamped motion after the last quench), so at_rest is the check that the quench found one.
  // The kinetic energy the mole's quench takes is booked as the rest phase's work on the casing: without
  // that booking the closure would be that energy over the released one.  The test asks that energy to
  // exceed 1e-4 of the released one, so a missing booking would fail the ledger's 1e-6 (the CVODE
  // tolerance of the ledger test above) by two orders.
  const HammerResult r = hammer(scenario({"hammer.strokes=3", "material.tangential=spring", "hammer.stroke_max_time=0.8",
                                          "hammer.rest_damping=0", "hammer.rest_solver=quench"}), "quench");
  REQUIRE(r.strokes.size() == 3);
  for (const auto& s : r.strokes) {
    INFO("stroke " << s.index);
    CHECK(s.at_rest);
    // at rest, the criterion's last check held at the stroke's last step: the recorded parts are under
    // their thresholds (hammer.rest_speed 5e-3 m/s; the grains' energy below its threshold), and the
    // grains still carry some energy (the ratio is computed, not a default)
    CHECK(s.end_mole_speed < 5e-3);
    CHECK(s.end_grain_ke_ratio < 1.0);
    CHECK(s.end_grain_ke_ratio > 0.0);
    CHECK(s.closure < 1e-6);
    std::printf("  stroke %d: the quench took %.3e J of the mole's kinetic energy (%.2e of the released)\n", s.index,
                -s.work_rest_damping, -s.work_rest_damping / s.released);
    CHECK(-s.work_rest_damping > 1e-4 * s.released);
    CHECK(s.progress > 0.0);
  }
}

TEST_CASE("coupled: rest_start casing begins the rest phase at the casing's first stop, never before the mechanism's rest", "[coupled][hammer]") {
  // Both runs are the same trajectory, bit for bit, until the mechanism comes to rest (same bed, same
  // steps); "casing" only adds the condition |v_c| < rest_speed, so its rest phase cannot begin earlier
  // (and it does begin: the casing stops within the stroke)
  const std::vector<std::string> base = {"hammer.strokes=1", "material.tangential=spring", "hammer.stroke_max_time=0.8",
                                         "hammer.rest_damping=60"};
  std::vector<std::string> cas = base;
  cas.push_back("hammer.rest_start=casing");
  const HammerResult m = hammer(scenario(base), "rest at the mechanism");
  const HammerResult c = hammer(scenario(cas), "rest at the casing");
  REQUIRE(m.strokes.size() == 1);
  REQUIRE(c.strokes.size() == 1);
  const double tm = m.strokes[0].rest_phase_start, tc = c.strokes[0].rest_phase_start;
  std::printf("  rest phase from %.4f s (mechanism) and %.4f s (casing)\n", tm, tc);
  CHECK(tm > 0.0);
  CHECK(tc >= tm);
  CHECK(c.strokes[0].at_rest);
}

TEST_CASE("coupled: Mars ratchet: the free HP3 mole in Mars gravity with a hull gap gains less per stroke than in Earth gravity held by the grains", "[coupled][hammer][mars]") {
  // HP3 preset (the schema defaults): ~6 N residual recoil (3D) against a weight of 8.4 N on Earth but
  // 3.2 N on Mars.  On Earth the weight alone holds the casing through the recoil; on Mars, with the
  // hull clear of grains (mole.clearance, the hole wider than the mole), nothing but the tip does, so
  // the recoil pulls the casing back further and each stroke gains less.  The Mars bed is relaxed
  // under Mars gravity (its own bed), the strokes end at rest (rest phase, docs/coupling.md).
  // its own deeper beds (7000 discs, ~15 cm), on the static-friction law of the mole scenarios (under
  // the viscous Eq. 4 a resting mole sinks through this soft bed between blows)
  const std::vector<std::string> cycle = {"hammer.strokes=3", "hammer.stroke_max_time=0.8", "hammer.rest_damping=60",
                                          "material.tangential=spring",
                                          "bed.particles=7000"};
  const Scenario se = scenario(cycle);
  BedInfo info_e;
  const molesim::granular::BedState earth_bed = make_bed(se, &info_e);
  const HammerResult earth = run_hammer(se, earth_bed, mole_tip(se));
  std::printf("[earth] final depth %.5f m, mean progress %.3e m/stroke %s\n", earth.final_depth, earth.mean_progress, earth.incomplete.c_str());
  std::vector<std::string> mars = cycle;
  mars.insert(mars.end(), {"bed.gravity=3.71", "mole.clearance=3e-3"});
  const Scenario sm = scenario(mars);
  BedInfo info;
  const molesim::granular::BedState mars_bed = make_bed(sm, &info);
  HammerResult m = run_hammer(sm, mars_bed, mole_tip(sm));
  std::printf("[mars] final depth %.5f m, mean progress %.3e m/stroke %s\n", m.final_depth, m.mean_progress, m.incomplete.c_str());
  double rec_e = 0.0, rec_m = 0.0;
  for (const auto& s : earth.strokes) rec_e = std::max(rec_e, s.recoil);
  for (const auto& s : m.strokes) {
    std::printf("  mars stroke %d: progress %+.3e recoil %.3e rest %d dur %.3f\n", s.index, s.progress, s.recoil, int(s.at_rest), s.duration);
    rec_m = std::max(rec_m, s.recoil);
  }
  REQUIRE(earth.strokes.size() == 3);
  REQUIRE(m.strokes.size() == 3);
  // Earth's strokes 2-3 end at rest (the first one also settles the casing into its carved hole).
  // Mars's are not required to: the bed's rest threshold is an energy, m g r per disc, so under Mars
  // gravity it is 0.38x Earth's while the bed rings as long, and a Mars stroke may end at the cap
  // (mars_free.toml: 131 of 200 strokes at rest; here strokes 2-3 rested or not depending on the
  // summation order of the pair sums, i.e. on round-off: issue 18's chunks flipped stroke 3)
  for (std::size_t k = 1; k < 3; ++k) CHECK(earth.strokes[k].at_rest);
  // Strokes 2-3 (the first one also carries the settling into the carved hole): less net progress on
  // Mars, by more than the dt-convergence noise of a stroke (2 %, the convergence test above).
  const double pe = earth.strokes[1].progress + earth.strokes[2].progress;
  const double pm = m.strokes[1].progress + m.strokes[2].progress;
  std::printf("  strokes 2-3: earth %.3e m, mars %.3e m; largest recoil earth %.3e, mars %.3e m\n", pe, pm, rec_e, rec_m);
  CHECK(pm < 0.98 * pe);
}
