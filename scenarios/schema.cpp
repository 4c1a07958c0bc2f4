// The one list of scenario keys; the effects' keys come from their units (scenarios/effects/).
// Defaults are the reference paper's where it gives them; where it gives none (penetrator mass,
// impact speed) the default is ours and the doc says so.
#include <sstream>

#include "mole/three_mass.hpp"
#include "scenarios/effects/unit.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

namespace {
KeySpec F(std::string k, double d, double lo, double hi, std::string unit, std::string doc) {
  return {std::move(k), KType::Float, d, lo, hi, {}, std::move(unit), std::move(doc)};
}
KeySpec I(std::string k, long d, double lo, double hi, std::string unit, std::string doc) {
  return {std::move(k), KType::Int, d, lo, hi, {}, std::move(unit), std::move(doc)};
}
KeySpec B(std::string k, bool d, std::string doc) { return {std::move(k), KType::Bool, d, 0, 1, {}, "", std::move(doc)}; }
KeySpec S(std::string k, std::string d, std::vector<std::string> ch, std::string doc) {
  return {std::move(k), KType::String, std::move(d), 0, 0, std::move(ch), "", std::move(doc)};
}
KeySpec L(std::string k, std::vector<double> d, double lo, double hi, std::string unit, std::string doc) {
  return {std::move(k), KType::FloatList, std::move(d), lo, hi, {}, std::move(unit), std::move(doc)};
}

std::vector<KeySpec> make_schema() {
  const mole::MoleParams hp3 = mole::hp3_preset();  // the mole keys' defaults
  std::vector<KeySpec> keys = {
      // ---- run control
      F("run.dt", 3e-5, 1e-8, 1e-3, "s", "integration step; checked against Eq. 9 and the integrator's stability limit for the stiffest contact"),
      S("run.integrator", "rk4", {"rk4", "verlet"}, "rk4: the paper's fixed-step 4th-order Runge-Kutta (Boost.Odeint); verlet: velocity Verlet"),
      F("run.duration", 0.4, 1e-4, 100.0, "s", "longest simulated time of one impact (the run stops earlier once the penetrator is at rest)"),
      F("run.stop_speed", 0.01, 0.0, 10.0, "m/s", "penetrator at rest: |v| below this ..."),
      F("run.stop_window", 0.05, 0.0, 10.0, "s", "... continuously for this long (stop_time_s is the start of that window); final_depth_m is the mean depth over the last window of the run"),
      F("run.sample_every", 2e-4, 1e-6, 1.0, "s", "interval of the stored trajectory samples"),
      I("run.snapshots", 6, 0, 1000, "", "bed snapshots stored in the HDF5 file (for plots and ParaView)"),
      I("run.threads", 0, 0, 256, "", "OpenMP threads (0 = all cores)"),
      B("run.concurrent_runs", true, "studies of independent runs (tips, hammer.compare_tips) run them side by side, one thread each, run.threads at a time (results then do not depend on the core count); false: one after another, each on run.threads threads"),
      F("run.checkpoint_every", 120.0, 0.0, 1e6, "s", "wall-clock time between checkpoints (0 = off) in DIR/checkpoint/, from which `molesim resume DIR` continues a killed run with bit-identical results (docs/checkpoints.md); impacts checkpoint at any step, the hammer at stroke boundaries; on bed.engine = \"lammps\" the hammer only, from LAMMPS restart files"),
      B("run.plot", true, "write PNG plots next to the results (needs /usr/bin/python3 with matplotlib and h5py)"),
      // ---- bed
      F("bed.width", 0.25, 0.005, 10.0, "m", "box width, periodic left/right (paper: 25 cm in Sec. 3.2, 20 cm in Sec. 4; we keep both as given and default to 25 cm)"),
      I("bed.particles", 15000, 10, 2000000, "", "number of discs"),
      I("bed.seed", 1, 0, 4294967295.0, "", "seed of the sequential deposition"),
      F("bed.small_radius", 0.6e-3, 1e-6, 1.0, "m", "radius R1 of the small discs (paper 0.6 mm)"),
      F("bed.small_mass", 0.022e-3, 1e-12, 10.0, "kg", "3D-equivalent mass M1 of the small discs (paper 0.022 g)"),
      F("bed.large_radius", 0.9e-3, 1e-6, 1.0, "m", "radius R2 of the large discs (paper 0.9 mm)"),
      F("bed.large_mass", 0.05e-3, 1e-12, 10.0, "kg", "3D-equivalent mass M2 of the large discs (paper 0.05 g)"),
      F("bed.large_fraction", 0.5, 0.0, 1.0, "", "number fraction of large discs"),
      S("bed.size_distribution", "bidisperse", {"bidisperse", "uniform", "lognormal"}, "grain radii: the paper's two species (bed.small_radius, bed.large_radius, bed.large_fraction), or, in 3D (bed.dimension = 3), a polydisperse bed: radii uniform in [bed.small_radius, bed.large_radius], or log-normal with median sqrt(small_radius large_radius) and bed.size_log_sigma, truncated to that range (docs/lammps.md, \"3D\")"),
      F("bed.size_log_sigma", 0.25, 0.01, 2.0, "", "bed.size_distribution = \"lognormal\": standard deviation of ln r"),
      S("bed.bottom", "absorbing", {"absorbing", "standard"}, "bottom boundary: the wave-absorbing wall of Eq. 10, or a standard Eq. 3/4 wall"),
      F("bed.absorbing_k", 1.0, 0.0, 1e6, "N/m", "k of Eq. 10 (paper: k = 1)"),
      F("bed.backstop_fraction", 0.1, 0.0, 1.0, "", "absorbing wall: overlap (fraction of the radius) beyond which the elastic backstop acts"),
      F("bed.gravity", 9.81, 0.0, 100.0, "m/s^2", "gravitational acceleration (Mars: 3.71)"),
      I("bed.deposition_candidates", 8, 1, 1000, "", "trial columns per disc in the sequential deposition"),
      F("bed.relax_tolerance", 1e-4, 1e-12, 1.0, "", "relaxation ends when the kinetic energy per disc stays below this times mean(m) g mean(r)"),
      F("bed.relax_window", 0.05, 0.0, 10.0, "s", "... over this whole window"),
      F("bed.relax_eta_t", 8e3, 0.0, 1e8, "1/s", "eta_t of Eq. 4 while the bed is prepared (the paper's sand, 8e3): every bed is relaxed under the paper's viscous law with it, then the run's own law and material.eta_t take over (docs/physics.md)"),
      F("bed.relax_max_time", 3.0, 0.01, 100.0, "s", "relaxation gives up after this much simulated time (a warning)"),
      F("bed.skin", 0.5e-3, 1e-6, 0.1, "m", "Verlet skin of the neighbour list (0.4-0.6 mm is the throughput optimum of the impact benchmark, docs/performance.md)"),
      S("bed.engine", "native", {"native", "lammps"}, "the engine that runs the grains: molesim's own DEM (granular/), or LAMMPS as a library (liblammps, coupling/lammps_bed.cpp; `molesim impact`, `tips` and `hammer`, with the laws LAMMPS has: docs/lammps.md, \"The LAMMPS engine\")"),
      I("bed.dimension", 2, 2, 3, "", "2: discs in a slice (the paper's bed); 3: spheres in a periodic square box bed.width x bed.width, on bed.engine = \"lammps\" only, `molesim impact`, `tips` and `hammer` (masses from material.grain_density; the bed is built and settled by LAMMPS; docs/lammps.md, \"3D\")"),
      S("bed.file", "", {}, "initial bed from a file instead of deposition: a LAMMPS data file (atom_style sphere, 2D) or a .csv (docs/interchange.md); \"\" = build by deposition. Its box width must equal bed.width; bed.particles, the species and the seed are then ignored"),
      B("bed.cache", true, "reuse a relaxed bed from the cache (keyed by every bed.*, material.* and rotation key and the bed builder's version)"),
      // ---- LAMMPS's own contact models on bed.engine = "lammps" (coupling/lammps_bed.hpp LammpsGrainLaw; docs/lammps.md)
      S("lammps.pair", "gran", {"gran", "granular"}, "the grains' pair style on bed.engine = \"lammps\": gran (gran/hooke or gran/hooke/history carrying Eq. 3/4 or the spring law) or granular (LAMMPS's own pair granular implementation of the same law: hooke + mass_velocity damping, linear_nohistory or linear_history tangential; 2D)"),
      F("lammps.rolling_mu", 0.0, 0.0, 1.0, "", "lammps.pair = granular: rolling sds, LAMMPS's elastic-plastic rolling resistance, torque capped at R_eff mu_roll |F_n| (0 = off; needs effects.rotation.enabled)"),
      F("lammps.rolling_k_factor", 1.0, 1e-3, 100.0, "", "rolling sds: rolling stiffness k_roll / material.k"),
      F("lammps.rolling_damping", 1.0, 0.0, 10.0, "", "rolling sds: damping ratio of the rolling mode of two mean grains (gamma_roll = 2 zeta sqrt(k_roll I_rel) / R_eff)"),
      // ---- grain contact law
      F("material.k", 1e3, 1e-3, 1e9, "N/m", "normal stiffness k of Eq. 3 (paper 1e3; the steel-ball drop on an ensemble of beds cannot tell it from 1.5e3, docs/calibration.md)"),
      F("material.eta_n", 1e4, 0.0, 1e8, "1/s", "normal damping eta_n of Eq. 3 (paper 1e4)"),
      F("material.eta_t", 1.06e3, 0.0, 1e8, "1/s", "tangential viscous constant eta_t of Eq. 4 (paper 8e3; default: our fit to the steel-ball drop under the one-slice mapping, 1.06e3 +- 0.04e3 over 5 beds, docs/calibration.md)"),
      F("material.mu", 0.674, 0.0, 10.0, "", "Coulomb friction coefficient of Eq. 4 (paper 0.674)"),
      S("material.tangential", "viscous", {"viscous", "spring"},
        "tangential law: the paper's Eq. 4 min(mu F_n, m_r eta_t abs(v_t)) (no static friction), or a Cundall-Strack spring k_t xi + m_r eta_t v_t capped at mu F_n (LAMMPS gran/hooke/history: static friction; needs run.integrator = verlet)"),
      F("material.kt_factor", 2.0 / 7.0, 1e-3, 1.0, "", "spring law: tangential stiffness k_t = kt_factor * k (bodies: times their k_factor); LAMMPS's default 2/7"),
      S("material.spring_frame", "rotating", {"rotating", "projected"},
        "spring law: the spring turns with its contact keeping its length (objective; LAMMPS pair granular), or is projected onto the new tangent each step, shrinking by cos(dtheta) (LAMMPS gran/hooke/history, for side-by-side runs: docs/lammps.md)"),
      F("material.grain_density", 2650.0, 1.0, 1e5, "kg/m^3", "density rho_s of the grains' solid (default: quartz, 2650): sets the ONE slice thickness b = m/(rho_s pi r^2) of the bed (mass-weighted over the two species; 7.39 mm for the paper's discs), the mole and every projectile (docs/physics.md, \"One slice\"); not part of the bed"),
      S("material.damping", "loading", {"loading", "always"}, "theta(v_n) of Eq. 3: damping only while the contact loads (paper), or always"),
      S("material.friction_cap", "compressive", {"compressive", "absolute"}, "Coulomb cap of Eq. 4 when the total normal force is tensile (only with damping = always): mu max(F_n, 0), no friction on a pulling contact (ours), or mu abs(F_n) (LAMMPS gran/hooke, for side-by-side runs: docs/lammps.md)"),
      // ---- penetrator
      S("penetrator.shape", "cone", {"cone", "ogive", "disc"}, "cone: polygon tip of full angle angle_deg; ogive: circular-arc tip; disc: disc projectile or ball"),
      F("penetrator.angle_deg", 60.0, 1.0, 179.0, "deg", "full cone angle alpha"),
      F("penetrator.base_width", 0.02, 1e-4, 1.0, "m", "width of the tip base (paper 20 mm)"),
      F("penetrator.base_height", 0.02, 0.0, 10.0, "m", "height of the straight body above the tip base (paper 20 mm)"),
      F("penetrator.ogive_radius", 0.2, 1e-3, 100.0, "m", "radius of the ogive's circular arc (paper 200 mm)"),
      F("penetrator.ogive_base_angle_deg", 25.0, 1.0, 179.0, "deg", "full angle of the ogive at its base (paper 25 deg)"),
      I("penetrator.ogive_segments", 24, 2, 1000, "", "chords per ogive flank"),
      F("penetrator.radius", 0.0122, 1e-4, 1.0, "m", "disc/ball radius (shape = disc)"),
      F("penetrator.mass", 0.1, 1e-6, 1e3, "kg", "3D mass of the penetrator or ball (paper gives none for tips; ours: 100 g); the slice body gets the fraction f of it (a ball: the slab of thickness b through its centre; a tip: 4b/(pi D), D = base_width)"),
      S("penetrator.mass_mode", "fixed", {"fixed", "density", "slice"}, "fixed: every penetrator has the 3D mass penetrator.mass (its slice f of it); density: slice mass = penetrator.areal_density x its 2D area (a solid tip: sharper cones are longer, hence heavier); slice: penetrator.mass is the slice body's own mass, unmapped (a 2D experiment such as Ciamarra's discs; 3D values then equal the slice values)"),
      F("penetrator.areal_density", 35.0, 1e-3, 1e6, "kg/m^2", "2D areal density of the slice body for mass_mode = density (35: ~1.8x the bed's 19.5 kg/m^2 per disc area; a 60 deg tip weighs 20 g in the slice)"),
      F("penetrator.speed", 3.6, 0.0, 1e3, "m/s", "downward impact speed (paper gives none for tips; 3.6 m/s as the ball drop)"),
      F("penetrator.gap", 1e-3, 0.0, 1.0, "m", "initial gap: how far the penetrator falls before it first touches a grain (gap_from = grain), or its lowest point's height above the local mean free surface (gap_from = surface)"),
      S("penetrator.gap_from", "grain", {"grain", "surface"}, "what penetrator.gap is measured from: the penetrator's exact first touch with the bed moving straight down (the paper's placement; gap = 0: touching, no overlap), or the local mean free surface, the depth zero (a lab's release height: every packing starts at depth -gap; raised to the first touch if a grain reaches higher)"),
      F("penetrator.x", 0.5, 0.0, 1.0, "", "horizontal position as a fraction of the bed width"),
      F("penetrator.k_factor", 100.0, 1e-3, 1e6, "", "penetrator-grain stiffness / grain k (paper: two orders of magnitude higher)"),
      F("penetrator.mu", 0.674, 0.0, 10.0, "", "penetrator-grain friction coefficient"),
      S("penetrator.motion", "vertical", {"vertical", "free"}, "vertical: moves along the vertical only (default); free: planar rigid motion"),
      // ---- tip study
      L("tips.angles_deg", {120, 90, 60, 45, 30}, 1.0, 179.0, "deg", "cone angles of the tip study"),
      B("tips.ogive", true, "include the ogive tip (and the 25 deg cone it is compared with)"),
      B("tips.wall_contrast", false, "also run the default penetrator on a standard and an absorbing bottom and store the velocity below the tip (Fig. 7)"),
      I("tips.probes", 5, 1, 50, "", "Fig. 7 probes: equally spaced points below the tip"),
      F("tips.probe_spacing", 0.015, 1e-4, 1.0, "m", "Fig. 7 probe spacing"),
      // ---- mole (three-mass model: hammer, casing, suppressor).  Defaults: the HP3 preset of
      //      mole/three_mass.cpp (docs/mole.md gives every value's label: READ, DERIVED or UNVERIFIED);
      //      3D values for the whole mole.  scenarios/kret_lab.toml carries the KRET-like preset.
      F("mole.m_hammer", hp3.m_hammer, 1e-4, 100.0, "kg", "hammer mass (HP3 preset: tungsten, UNVERIFIED)"),
      F("mole.m_casing", hp3.m_casing, 1e-4, 100.0, "kg", "casing (hull + tip + anvil) mass (UNVERIFIED)"),
      F("mole.m_suppressor", hp3.m_suppressor, 1e-4, 100.0, "kg", "suppressor (motor, gear box, cam) mass (UNVERIFIED; the three sum to 0.86 kg, READ: just under 1 kg)"),
      F("mole.k_drive", hp3.k_drive, 1.0, 1e9, "N/m", "drive spring stiffness (DERIVED: 900 N peak over the stroke)"),
      S("mole.drive_spring", hp3.drive_push_only ? "push" : "bilateral", {"push", "bilateral"},
        "push: the drive spring pushes hammer and suppressor apart and never pulls (the suppressor is thrown back free of it); bilateral: a linear spring both ways, assumed to stay compressed"),
      F("mole.drive_preload", hp3.drive_preload, 0.0, 1.0, "m", "drive spring compression with the hammer on the anvil and the suppressor at rest"),
      F("mole.stroke", hp3.stroke, 1e-5, 1.0, "m", "extra drive spring compression when wound (hammer drawn back); stroke energy 0.5 k_drive ((preload+stroke)^2 - preload^2)"),
      F("mole.k_brake", hp3.k_brake, 1.0, 1e9, "N/m", "brake (suspension) spring stiffness (DERIVED from the 5-7 N recoil)"),
      F("mole.brake_preload", hp3.brake_preload, 0.0, 1e5, "N", "brake spring force with the suppressor resting on its forward stop (0: unloaded spring, stop mole.return_gap ahead of its equilibrium)"),
      F("mole.c_brake", hp3.c_brake, 0.0, 1e6, "N s/m", "brake damper (UNVERIFIED)"),
      F("mole.return_gap", hp3.return_gap, 0.0, 1.0, "m", "brake_preload = 0 only: forward travel of the suppressor from its equilibrium to its return impact on the casing"),
      F("mole.e_hammer", hp3.e_hammer, 0.0, 1.0, "", "restitution of the hammer-anvil impact (UNVERIFIED)"),
      F("mole.e_return", hp3.e_return, 0.0, 1.0, "", "restitution of the suppressor's return impact (UNVERIFIED)"),
      F("mole.tether_force", 0.0, 0.0, 1e4, "N", "constant tether pull on the casing (3D, backwards)"),
      F("mole.diameter", 0.027, 1e-3, 1.0, "m", "casing diameter = tip base width (HP3 ~27 mm, UNVERIFIED)"),
      F("mole.length", 0.4, 0.01, 10.0, "m", "casing length, tip included (HP3 ~40 cm, READ)"),
      S("mole.tip", "cone", {"cone", "ogive"}, "tip shape of the casing"),
      F("mole.tip_angle_deg", 60.0, 1.0, 179.0, "deg", "full cone angle of the casing tip"),
      F("mole.hull_mu", 0.674, 0.0, 10.0, "", "grain-hull (skin) friction coefficient"),
      F("mole.tip_mu", 0.674, 0.0, 10.0, "", "grain-tip friction coefficient"),
      F("mole.initial_depth", 0.12, 0.0, 10.0, "m", "tip depth below the free surface at the start"),
      F("mole.clearance", 0.0, 0.0, 1.0, "m", "extra gap carved beside the hull when the casing is inserted (a hole wider than the mole; 0: grains touch the hull); discs under the tip base are carved with their radius only, so the tip rests on the soil"),
      F("mole.settle_time", 0.05, 0.0, 10.0, "s", "grains settle around the fixed casing for at most this long before the first stroke"),
      // ---- pinning: the scoop's lateral load on the hull (coupling/lateral_load.hpp), beside the [mole] keys
      F("mole.lateral_load", 0.0, 0.0, 1e4, "N",
        "pinning: lateral load pressing the hull along +x (3D; the slice gets f of it, as mole.tether_force), as InSight's scoop did; the casing's lateral position becomes a degree of freedom, m_tot x'' = load + grain force, its rotation stays fixed (0 = off: x held, results unchanged)"),
      F("mole.lateral_load_height", 0.0, 0.0, 10.0, "m",
        "height above the tip apex along the casing where the lateral load acts; informational: the casing's rotation is held fixed, so it sets no moment"),
      F("mole.lateral_load_mu", 0.0, 0.0, 10.0, "",
        "friction coefficient at the scoop's own contact: an axial force -mu x load x tanh(v_c / lateral_load_vreg) on the casing (0 = none)"),
      F("mole.lateral_load_stiffness", 0.0, 0.0, 1e7, "N/m",
        "pinning: the arm's stiffness k_s (3D; the slice gets f of it): the scoop presses with max(0, lateral_load - k_s (x - x_wall)), x_wall where the hull touches the hole's +x wall (mole.clearance beside it), so the mole is held between scoop and wall (0 = a constant load that follows the casing)"),
      I("mole.lateral_load_repress", 0, 0, 1000000, "strokes",
        "pinning by an arm: every this many strokes the arm is re-pressed before the stroke (its contact point moved to the casing's present x, so it presses with lateral_load again) and the bed and the mole settle under it with hammer.rest_damping until at rest (at most hammer.window_settle); InSight re-pressed between hammering sessions of 20-150 strokes (0 = never: the arm stays where it was set at the insertion)"),
      F("mole.lateral_load_vreg", 1e-3, 1e-6, 1.0, "m/s",
        "smoothing speed of the scoop's friction (as effects.tether_drag.v_reg; stable while dt mu load f / (m_casing v_reg) < 2)"),
      // ---- hammering runs
      I("hammer.strokes", 20, 1, 1000000, "", "number of strokes"),
      F("hammer.stroke_max_time", 0.12, 1e-3, 100.0, "s", "a stroke ends at rest (below) or after this long"),
      F("hammer.rest_speed", 5e-3, 0.0, 10.0, "m/s", "at rest: casing speed and the hammer's and suppressor's speeds relative to it below this ..."),
      F("hammer.rest_tolerance", 1e-3, 0.0, 1e6, "", "... and the bed's kinetic energy per disc below this times mean(m) g mean(r) ..."),
      F("hammer.rest_window", 5e-3, 0.0, 10.0, "s", "... continuously for this long"),
      F("hammer.min_stroke_time", 0.01, 0.0, 10.0, "s", "no stroke ends before this"),
      F("hammer.rest_damping", 0.0, 0.0, 1e4, "1/s", "rest phase: once the mechanism is at rest (hammer on the anvil, suppressor still relative to the casing), the grains' and the mole's velocities decay at this rate until the rest criterion holds (the quasi-static wait between blows, docs/coupling.md); 0 = off"),
      S("hammer.rest_start", "mechanism", {"mechanism", "casing"}, "when the rest phase begins: mechanism = once the hammer is on the anvil and the suppressor still relative to the casing (as before); casing = once, in addition, the casing itself is slower than hammer.rest_speed (its recoil and return after the blows left undamped; docs/coupling.md, \"Where a stroke's progress happens\")"),
      S("hammer.rest_solver", "damping", {"damping", "quench"}, "rest phase: damping = the velocities decay at hammer.rest_damping; quench = the motion is undamped (but for hammer.rest_damping, may be 0) and every velocity is zeroed whenever its forces' power turns negative: the grains' sum of F.v + T.omega over the bed, the mole's F.v_c (the MD quench, FIRE with alpha = 0: Bitzek et al. 2006).  It reaches a static state in ~3.5x fewer steps, but the stroke depths differ from the damping's (no rest solver tried is neutral: docs/coupling.md, \"Where a stroke's progress happens\").  Native engine, run.integrator = verlet"),
      F("hammer.wait", 0.0, 0.0, 10.0, "s", "after each stroke's rest, the bed and the mole evolve undamped for this long before the next blow (HP3: 3.7 s between blows); the casing's drift is stored per stroke"),
      F("hammer.sample_every", 1e-4, 1e-7, 1.0, "s", "interval of the stored time series"),
      I("hammer.series_every", 1, 1, 1000000, "", "store the time series of the first stroke and of every this many strokes (long runs: memory per stroke stays the stroke record)"),
      B("hammer.window", false, "long runs: the bed follows the mole.  Before a stroke that would start with the tip less than hammer.window_margin above the bed's bottom, the bed is extended below by hammer.window_shift (its bottom slab mirrored about the bottom wall, everything lifted; the grains resettle around the held casing and the absorbing wall's static reaction is frozen again: granular/bed_extend.hpp, docs/coupling.md).  Native engine, 2D"),
      F("hammer.window_margin", 0.06, 0.02, 10.0, "m", "hammer.window: extend the bed when the tip is less than this above its bottom (at least hammer.window_shift + 1 cm: the mirrored slab must lie below the tip)"),
      F("hammer.window_shift", 0.04, 1e-3, 10.0, "m", "hammer.window: thickness of bed added below at each extension (at least 8 large-grain radii, at most half the bed's depth)"),
      F("hammer.window_settle", 0.2, 0.0, 10.0, "s", "hammer.window: after an extension the grains settle around the held casing on a standard wall for at most this long (until the rest criterion of mole.settle_time holds)"),
      I("hammer.snapshot_every", 1, 0, 1000000, "", "bed snapshot (for plots and ParaView) after settling and at the end of every this many strokes (0 = none)"),
      B("hammer.compare_tips", false, "run the tip set of [tips] (cones and ogive), each from the same initial bed"),
  };
  // ---- effects: each unit's keys (scenarios/effects/<name>.cpp), in registry order
  for (const auto& u : effect_units()) keys.insert(keys.end(), u.keys.begin(), u.keys.end());
  return keys;
}
}  // namespace

const std::vector<KeySpec>& schema() {
  static const std::vector<KeySpec> s = make_schema();
  return s;
}

std::string schema_markdown() {
  std::ostringstream os;
  os << "| key | type | default | allowed | unit | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : schema()) {
    os << "| `" << k.key << "` | ";
    switch (k.type) {
      case KType::Float: os << "float | " << std::get<double>(k.def) << " | [" << k.min << ", " << k.max << "]"; break;
      case KType::Int: os << "int | " << std::get<long>(k.def) << " | [" << k.min << ", " << k.max << "]"; break;
      case KType::Bool: os << "bool | " << (std::get<bool>(k.def) ? "true" : "false") << " | true, false"; break;
      case KType::String: {
        os << "string | \"" << std::get<std::string>(k.def) << "\" | " << (k.choices.empty() ? "any (a path)" : "");
        for (std::size_t c = 0; c < k.choices.size(); ++c) os << (c ? ", " : "") << k.choices[c];
        break;
      }
      case KType::FloatList: {
        os << "list | [";
        const auto& v = std::get<std::vector<double>>(k.def);
        for (std::size_t c = 0; c < v.size(); ++c) os << (c ? ", " : "") << v[c];
        os << "] | elements in [" << k.min << ", " << k.max << "]";
        break;
      }
    }
    os << " | " << k.unit << " | " << k.doc << " |\n";
  }
  return os.str();
}

}  // namespace molesim::scenarios
