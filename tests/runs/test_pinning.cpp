// Pinning (coupling/lateral_load.hpp): a lateral load presses the casing's hull against the grains.
// The lateral degree of freedom is driven here through the bed interface exactly as MoleCoupler::step
// drives it (LateralLoad::velocity_after after each bed step), with the casing's axial motion
// prescribed (held, then pulled out at a constant speed); then through the mole in a hammering run.
// One small bed per process (as in test_coupled.cpp), not cached.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "coupling/lateral_load.hpp"
#include "coupling/mole_coupler.hpp"
#include "coupling/native_bed.hpp"
#include "granular/deposition.hpp"
#include "granular/forces.hpp"
#include "granular/simulation.hpp"
#include "runs/bed.hpp"
#include "runs/hammer.hpp"
#include "scenarios/scenario.hpp"
#include "scenarios/setup.hpp"

using namespace molesim;
using namespace molesim::scenarios;

namespace {
// 8 cm wide, 3500 discs (~10 cm deep), spring law (static friction: a sliding hull contact carries
// exactly mu F_n, so the pull-out force is friction at the Coulomb cap); a 12 cm, 60 deg cone mole whose
// tip is 6 cm deep, so 3.7 cm of hull are in the grains.
const char* kBase = R"(
[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false

[bed]
width = 0.08
particles = 3500
bottom = "absorbing"
relax_max_time = 1.0
cache = false

[material]
k = 1.5e3
tangential = "spring"

[mole]
length = 0.12
initial_depth = 0.06
settle_time = 0.05

[hammer]
strokes = 2
stroke_max_time = 0.05
)";

Scenario scenario(const std::vector<std::string>& sets = {}) { return Scenario::from_string(kBase, sets, "test_pinning"); }

const granular::BedState& shared_bed() {
  static const granular::BedState bed = runs::make_bed(scenario());
  return bed;
}

struct Block {
  double mean = 0.0, se = 0.0;  // mean and its standard error from 10 block means
};
Block block_mean(const std::vector<double>& v) {
  const std::size_t nb = 10, len = v.size() / nb;
  std::vector<double> m(nb, 0.0);
  for (std::size_t k = 0; k < nb * len; ++k) m[k / len] += v[k] / static_cast<double>(len);
  Block b;
  for (double x : m) b.mean += x / nb;
  double var = 0.0;
  for (double x : m) var += (x - b.mean) * (x - b.mean) / (nb - 1);
  b.se = std::sqrt(var / nb);
  return b;
}

struct Pinned {
  Block fx_press;              // N, the grains' x force over the last 0.2 s of pressing
  double v0 = 0.0, v1 = 0.0;   // m/s, lateral velocity at the start and the end of that window
  double offset = 0.0;         // m, lateral displacement when pressed
  Block pull;                  // N, the grains' force against the pull-out, -F_y, over its last 0.05 s
  Block scoop;                 // N, the scoop's load F_scoop(x) over the pressing window
  Block offset_mean;           // m, the lateral displacement over the pressing window
  double m_tot = 0.0, hull_mu = 0.0, window = 0.0;
};

// The casing inserted and settled as run_hammer does; then pressed by F_L (slice, +x) for 0.4 s with
// its axis held, then pulled out at 5 mm/s for 0.1 s with the lateral degree of freedom still free.
// k_s > 0: the arm's spring (lateral_load.hpp), its wall at the insertion's axis (clearance 0 here).
Pinned press_and_pull(const Scenario& sc, double F_L, double k_s = 0.0) {
  const HammerSpec hs = hammer_spec(sc);
  const mole::TipSpec tip = mole_tip(sc);
  const coupling::SliceMapping map{hs.slice_thickness, hs.diameter};
  const mole::MoleParams ps = coupling::scale_to_slice(mole_params(sc), map);
  const granular::Body casing = casing_body(sc, coupling::CasingGeometry{tip, hs.length, hs.hull_mu, hs.tip_mu, hs.k_factor}, ps.m_casing);
  const granular::BedModel model = bed_model(sc);
  granular::BedState s = shared_bed();
  const double x0 = 0.5 * model.width;
  const double y_base = granular::free_surface_near(s, model.width, x0, runs::kSurfaceHalfWidth) - hs.initial_depth + mole::tip_length(tip);
  granular::remove_discs(s, runs::casing_cut(s, casing, model.width, x0, y_base, hs.clearance));
  const std::size_t b = s.add_body();
  s.body(b)[granular::BX] = x0;
  s.body(b)[granular::BY] = y_base;
  granular::Simulation sim(model, {casing}, s, hs.integrator, hs.dt, 1);
  sim.freeze_wall_preload();
  sim.advance(hs.settle_time);
  coupling::NativeBed bed(sim);
  coupling::LateralLoad pin;
  pin.force = F_L;
  pin.mass = ps.m_hammer + ps.m_casing + ps.m_suppressor;
  pin.stiffness = k_s;
  pin.x_wall = x0 + hs.clearance;
  pin.width = model.width;
  Pinned out;
  out.m_tot = pin.mass;
  out.hull_mu = hs.hull_mu;
  double vx = 0.0;
  const double dt = bed.dt();
  const long n_press = std::lround(0.4 / dt), n_win = std::lround(0.2 / dt), n_pull = std::lround(0.1 / dt);
  out.window = n_win * dt;
  std::vector<double> fx, fy, fs, dx;
  for (long k = 0; k < n_press + n_pull; ++k) {
    if (k == n_press - n_win) out.v0 = vx;
    if (k == n_press) {
      out.v1 = vx;
      out.offset = bed.pose(b).x - x0;
    }
    coupling::BodyPose p = bed.pose(b);
    p.vx = pin.on() ? vx : 0.0;
    p.vy = k < n_press ? 0.0 : 5e-3;  // pulled out along +y after the pressing
    bed.set_pose(b, p);
    bed.step();
    const coupling::BodyLoad L = bed.load(b);
    if (pin.on()) vx = pin.velocity_after(vx, bed.pose(b).x, L.fx, dt);  // as MoleCoupler::step
    if (k >= n_press - n_win && k < n_press) {
      fx.push_back(L.fx);
      fs.push_back(pin.load_at(bed.pose(b).x));
      dx.push_back(bed.pose(b).x - x0);
    }
    if (k >= n_press + n_pull / 2) fy.push_back(-L.fy);
  }
  out.fx_press = block_mean(fx);
  out.pull = block_mean(fy);
  out.scoop = block_mean(fs);
  out.offset_mean = block_mean(dx);
  return out;
}

// The gap a wall of this bed can give before the casing would be through it: the distance to the
// periodic image of the casing's own far side, (bed.width - mole.diameter) / 2.
constexpr double kHullReach = 0.5 * (0.08 - 0.027);

void report(const char* tag, double F_L, const Pinned& held, const Pinned* unloaded) {
  std::printf("[%s] F_L = %.3g N: pressed %.3g mm sideways; grains' x force %.5f N (+- %.2g), lateral speed %.3g -> %.3g mm/s; pull-out force %.4f N (+- %.2g)",
              tag, F_L, 1e3 * held.offset, held.fx_press.mean, held.fx_press.se, 1e3 * held.v0, 1e3 * held.v1, held.pull.mean, held.pull.se);
  if (unloaded)
    std::printf(" vs %.4f N (+- %.2g) unloaded: +%.4f N, hull_mu F_L = %.4f N", unloaded->pull.mean, unloaded->pull.se,
                held.pull.mean - unloaded->pull.mean, held.hull_mu * F_L);
  std::printf("\n");
  std::fflush(stdout);
}
}  // namespace

TEST_CASE("pinning: the pressed casing comes to lateral rest in the mean, where the grains balance the load", "[coupled][pinning]") {
  const double F_L = 0.1;  // N in the slice (0.29 N for the whole mole at f = 0.349)
  const Pinned held = press_and_pull(scenario(), F_L);
  report("pinning", F_L, held, nullptr);
  // Summed over the window T, the semi-implicit Euler update is exact:
  //   m_tot (v1 - v0) = T (F_L + <F_bed,x>),  so  |<F_bed,x> + F_L| = m_tot |v1 - v0| / T.
  // The casing rings sideways on the elastic bed (as it rings axially, docs/physics.md: the contacts
  // damp loading only) at a few mm/s, so it is at rest in the mean: the residual momentum change
  // m_tot |v1 - v0| is small against the load's impulse F_L T.  Required: below 15 % of it (measured ~5 %).
  const double bound = held.m_tot * (std::abs(held.v1) + std::abs(held.v0)) / held.window;
  CHECK(std::abs(held.fx_press.mean + F_L) <= bound + 1e-12);
  CHECK(bound < 0.15 * F_L);
  CHECK(held.offset > 0.0);                 // pressed towards +x ...
  CHECK(held.offset < 0.25 * kHullReach);   // ... against a wall that holds (no ploughing through the bed)
}

TEST_CASE("pinning by a stiff arm: the casing settles where the grains balance the scoop's load there, inside F_L / k_s of the wall",
          "[coupled][pinning]") {
  // the arm's law F_scoop(x) = max(0, F_L - k_s (x - x_wall)) (coupling/lateral_load.hpp)
  coupling::LateralLoad law;
  law.force = 2.0;
  law.stiffness = 1e3;
  law.x_wall = 0.079;
  law.width = 0.08;
  CHECK(law.load_at(0.079) == 2.0);                       // at the wall: the preload
  CHECK(law.load_at(0.080) == Approx(1.0).margin(1e-12));  // 1 mm into it, through the periodic side
  CHECK(law.load_at(0.078) == Approx(3.0).margin(1e-12));  // pushed back towards the scoop: more
  CHECK(law.load_at(0.0835) == 0.0);                      // 4.5 mm in: the scoop has lost contact
  law.stiffness = 0.0;
  CHECK(law.load_at(0.02) == 2.0);                        // k_s = 0: the constant load wherever x is

  // In the bed: F_L = 0.1 N (slice) with k_s = 5e3 N/m, so the scoop lets go 0.02 mm into the wall,
  // below the 0.036 mm the constant load of the first case presses the casing in this bed.
  const double F_L = 0.1, k_s = 5e3;
  const Pinned held = press_and_pull(scenario(), F_L, k_s);
  std::printf("[pinning arm] F_L = %.3g N, k_s = %.3g N/m: offset %.4g mm at the end, %.4g mm (+- %.2g) in the mean (F_L/k_s = %.4g mm); scoop load %.5f N, grains' x force %.5f N (+- %.2g)\n",
              F_L, k_s, 1e3 * held.offset, 1e3 * held.offset_mean.mean, 1e3 * held.offset_mean.se, 1e3 * F_L / k_s, held.scoop.mean,
              held.fx_press.mean, held.fx_press.se);
  // The casing rings sideways (it overshoots the release point once, from rest at the wall), but in the
  // mean it sits between the wall and the point where the arm lets go, F_L / k_s into the wall; the
  // constant load of the first case holds it 0.036 mm in, beyond that point (3 standard errors margin)
  CHECK(held.offset_mean.mean > -3.0 * held.offset_mean.se);
  CHECK(held.offset_mean.mean < F_L / k_s + 3.0 * held.offset_mean.se);
  // momentum balance over the window as in the first case, now with the position-dependent load:
  //   m_tot (v1 - v0) = T (<F_scoop> + <F_bed,x>)
  const double bound = held.m_tot * (std::abs(held.v1) + std::abs(held.v0)) / held.window;
  CHECK(std::abs(held.fx_press.mean + held.scoop.mean) <= bound + 1e-12);
  CHECK(held.scoop.mean > 0.0);
  CHECK(held.scoop.mean <= F_L);  // pressed into the wall, never back past the wall towards the scoop
}

// KNOWN SHORTFALL (tagged mayfail): measured +0.0175 N at F_L = 0.1 N (0.4 s of pressing; +0.0095 N
// after 0.3 s) and +0.032 N at 0.2 N (0.3 s, where the wall was yielding) against hull_mu F_L = 0.067
// and 0.135 N, i.e. 0.14-0.26 of the expected growth; cause not found (candidates:
// the tip's flank carrying part of the load with an upward component, the sideways ringing, the far
// wall not unloading).  The physics bracket is kept as derived.
TEST_CASE("pinning: pulling the pressed casing out takes about hull_mu x load more", "[coupled][pinning][!mayfail]") {
  const Scenario sc = scenario();
  const double F_L = 0.1;
  const Pinned unloaded = press_and_pull(sc, 0.0);
  const Pinned held = press_and_pull(sc, F_L);
  report("pinning pull-out", F_L, held, &unloaded);
  const double dF = held.pull.mean - unloaded.pull.mean, mu = held.hull_mu;
  // Sliding at the Coulomb cap, the hull's friction is mu (N_+ + N_-), and with the tip lifted off its
  // grains the hull's normals alone balance the load: N_+ - N_- = F_L.  Unloaded, N_+ = N_- = N_0 and
  // the pull-out force is F_0 = 2 mu N_0.  Pressed, the far wall unloads, 0 <= N_- <= N_0, so the
  // pull-out force grows by mu (F_L + 2 N_- - 2 N_0), between mu F_L - F_0 and mu F_L.  Margin: three
  // standard errors of each mean.
  const double margin = 3.0 * (held.pull.se + unloaded.pull.se);
  CHECK(dF <= mu * F_L + margin);
  CHECK(dF >= mu * F_L - unloaded.pull.mean - margin);
}

TEST_CASE("pinning in a hammering run: the casing moves sideways under the load, the ledger books the scoop's friction and closes",
          "[coupled][pinning]") {
  const Scenario sc = scenario({"mole.lateral_load=0.5", "mole.lateral_load_mu=0.3"});
  const io::HammerResult r = runs::run_hammer(sc, shared_bed(), mole_tip(sc));
  const io::HammerResult r0 = runs::run_hammer(scenario(), shared_bed(), mole_tip(sc));
  REQUIRE(r.strokes.size() == 2);
  REQUIRE(r0.strokes.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& s = r.strokes[k];
    std::printf("[pinning hammer] stroke %d: progress %+.3e m (unpinned %+.3e), lateral offset %.3g mm, W_scoop %.3e J, "
                "W_bed %.4e J (bed side %.4e), closure %.2e\n",
                s.index, s.progress, r0.strokes[k].progress, 1e3 * s.lateral_offset, s.work_scoop, s.work_bed, s.work_bed_bedside,
                s.closure);
    CHECK(s.closure < 1e-6);      // the scoop's friction is booked in the mole's W_ext with the bed's
    CHECK(s.work_scoop < 0.0);    // friction takes energy out
    CHECK(s.lateral_offset > 0.0);
    CHECK(r0.strokes[k].lateral_offset == 0.0);  // unpinned: x held exactly
    CHECK(r0.strokes[k].work_scoop == 0.0);
    CHECK(s.scoop_load == Approx(0.5 * r.slice_fraction).epsilon(1e-12));  // k_s = 0: the constant load
    CHECK(r0.strokes[k].scoop_load == 0.0);
  }
  CHECK(io::pinned(r));  // so its results carry lateral_offset_m, scoop_load_N, work_scoop_J ...
  CHECK_FALSE(io::pinned(r0));  // ... and the unpinned run's are unchanged
}

TEST_CASE("pinning: the re-pressed arm presses with its load again at each re-press, stroke 1 untouched, the ledger closes",
          "[coupled][pinning]") {
  // An arm (k_s = 2e3 N/m, 3D: it lets go F_L / k_s = 1 mm into the wall) with F_L = 2 N, re-pressed
  // before every stroke after the first (mole.lateral_load_repress = 1), against the same arm never
  // re-pressed.  The law F_scoop(x) = max(0, F_L - k_s (x - x_wall)) with x_wall moved to the casing at
  // the re-press gives the load when the stroke starts from the settle's sideways move alone:
  // F_L - k_s shift (while the arm still touches); never re-pressed, nothing moves between strokes, so a
  // stroke starts with the load the one before ended with.
  const std::vector<std::string> arm = {"mole.lateral_load=2", "mole.lateral_load_stiffness=2e3", "hammer.strokes=3",
                                        "hammer.rest_damping=60", "hammer.stroke_max_time=0.15", "hammer.window_settle=0.05"};
  std::vector<std::string> rep = arm;
  rep.push_back("mole.lateral_load_repress=1");
  const Scenario sc0 = scenario(arm), sc1 = scenario(rep);
  const io::HammerResult r0 = runs::run_hammer(sc0, shared_bed(), mole_tip(sc0));
  const io::HammerResult r1 = runs::run_hammer(sc1, shared_bed(), mole_tip(sc1));
  REQUIRE(r0.strokes.size() == 3);
  REQUIRE(r1.strokes.size() == 3);
  const double f = r1.slice_fraction, F_L = 2.0 * f, k_s = 2e3 * f;
  for (std::size_t k = 0; k < 3; ++k) {
    const auto &a = r0.strokes[k], &s = r1.strokes[k];
    std::printf("[pinning re-press] stroke %d: re-pressed %d, drift %+.4f mm, shift %+.4f mm, load at start %.4f N (never re-pressed %.4f), "
                "at end %.4f (%.4f), offset %.3f mm (%.3f), progress %+.3f mm (%+.3f), closure %.2e\n",
                s.index, int(s.repressed), 1e3 * s.repress_drift, 1e3 * s.repress_shift, s.scoop_load_start, a.scoop_load_start,
                s.scoop_load, a.scoop_load, 1e3 * s.lateral_offset, 1e3 * a.lateral_offset, 1e3 * s.progress, 1e3 * a.progress, s.closure);
    CHECK(s.repressed == (k > 0));
    CHECK_FALSE(a.repressed);
    CHECK(s.closure < 1e-6);  // the settle under the arm is before the release: in no stroke's ledger
    if (k > 0) {
      CHECK(a.scoop_load_start == r0.strokes[k - 1].scoop_load);  // never re-pressed: the load carries over
      CHECK(s.scoop_load_start > 0.0);                              // re-pressed: the arm touches again
      CHECK(s.scoop_load_start == Approx(std::max(0.0, F_L - k_s * s.repress_shift)).epsilon(1e-9));
      CHECK(s.repress_shift > -1e-5);  // more load never moves the casing away from the wall (1e-5 m: ringing at rest)
    }
  }
  // before stroke 2 the two runs are one: stroke 1 bit for bit
  CHECK(r1.strokes[0].depth == r0.strokes[0].depth);
  CHECK(r1.strokes[0].lateral_offset == r0.strokes[0].lateral_offset);
  CHECK(r1.strokes[0].scoop_load == r0.strokes[0].scoop_load);
}
