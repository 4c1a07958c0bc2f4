#include "scenarios/setup.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "coupling/lammps_bed.hpp"
#include "coupling/penetrator.hpp"
#include "granular/body_contact.hpp"
#include "granular/timestep.hpp"
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios {

double mean_disc_mass(const Scenario& sc) {
  const double f = sc.f("bed.large_fraction");
  return (1.0 - f) * sc.f("bed.small_mass") + f * sc.f("bed.large_mass");
}

SliceThickness slice_thickness(const Scenario& sc) {
  const double rho = sc.f("material.grain_density"), f = sc.f("bed.large_fraction");
  const double ms = sc.f("bed.small_mass"), ml = sc.f("bed.large_mass");
  SliceThickness t;
  t.small = coupling::disc_slice_thickness(ms, sc.f("bed.small_radius"), rho);
  t.large = coupling::disc_slice_thickness(ml, sc.f("bed.large_radius"), rho);
  const double ws = (1.0 - f) * ms, wl = f * ml;  // each species' share of the bed's mass
  t.b = (ws * t.small + wl * t.large) / (ws + wl);
  return t;
}

double penetrator_fraction(const Scenario& sc) {
  if (sc.s("penetrator.mass_mode") == "slice") return 1.0;
  if (sc.i("bed.dimension") == 3) return 1.0;  // a 3D bed takes the whole body
  const double b = slice_thickness(sc).b;
  if (sc.s("penetrator.shape") == "disc") return coupling::sphere_fraction(b, 2.0 * sc.f("penetrator.radius"));
  return coupling::cylinder_fraction(b, sc.f("penetrator.base_width"));
}

granular::BedModel bed_model(const Scenario& sc, bool with_effects) {
  granular::BedModel m;
  m.width = sc.f("bed.width");
  m.gravity = sc.f("bed.gravity");
  m.grain.k = sc.f("material.k");
  m.grain.eta_n = sc.f("material.eta_n");
  m.grain.eta_t = sc.f("material.eta_t");
  m.grain.mu = sc.f("material.mu");
  m.grain.phase = sc.s("material.damping") == "always" ? granular::DampingPhase::Always : granular::DampingPhase::Loading;
  m.grain.tangential = sc.s("material.tangential") == "spring" ? granular::TangentialLaw::Spring : granular::TangentialLaw::Viscous;
  m.grain.kt_factor = sc.f("material.kt_factor");
  m.grain.frame = sc.s("material.spring_frame") == "projected" ? granular::SpringFrame::Projected : granular::SpringFrame::Rotating;
  m.grain.cap = sc.s("material.friction_cap") == "absolute" ? granular::FrictionCap::Absolute : granular::FrictionCap::Compressive;
  m.bottom.kind = sc.s("bed.bottom") == "standard" ? granular::BottomKind::Standard : granular::BottomKind::Absorbing;
  m.bottom.k_absorb = sc.f("bed.absorbing_k");
  m.bottom.backstop_fraction = sc.f("bed.backstop_fraction");
  m.skin = sc.f("bed.skin");
  // The candidate effects (scenarios/effects/).  Only rotation is part of the cached bed
  // (bed_cache_key): the runners settle the cached bed under those that change its equilibrium
  // (settle_under_effects).
  apply_effects(sc, Models{.bed = &m}, !with_effects);
  return m;
}

granular::DepositionParams deposition_params(const Scenario& sc) {
  granular::DepositionParams p;
  p.width = sc.f("bed.width");
  p.species = {{sc.f("bed.small_radius"), sc.f("bed.small_mass")}, {sc.f("bed.large_radius"), sc.f("bed.large_mass")}};
  p.fractions = {1.0 - sc.f("bed.large_fraction"), sc.f("bed.large_fraction")};
  p.particles = static_cast<std::size_t>(sc.i("bed.particles"));
  p.seed = static_cast<std::uint64_t>(sc.i("bed.seed"));
  p.candidates = static_cast<int>(sc.i("bed.deposition_candidates"));
  p.inertia_factor = sc.f("effects.rotation.inertia_factor");
  return p;
}

granular::Integrator integrator(const Scenario& sc) {
  return sc.s("run.integrator") == "verlet" ? granular::Integrator::Verlet : granular::Integrator::RK4;
}


mole::TipSpec tip_spec(const Scenario& sc, const std::string& shape, double angle_deg, double base_width) {
  mole::TipSpec t;
  t.kind = shape == "ogive" ? mole::TipKind::Ogive : mole::TipKind::Cone;
  t.angle_deg = angle_deg;
  t.base_width = base_width;
  t.ogive_radius = sc.f("penetrator.ogive_radius");
  t.ogive_base_angle_deg = sc.f("penetrator.ogive_base_angle_deg");
  t.segments = static_cast<int>(sc.i("penetrator.ogive_segments"));
  return t;
}

mole::TipSpec tip_spec(const Scenario& sc) {
  return tip_spec(sc, sc.s("penetrator.shape"), sc.f("penetrator.angle_deg"), sc.f("penetrator.base_width"));
}

bool settle_needed(const Scenario& sc) {
  for (const auto& u : effect_units())
    if (!u.in_cached_bed && u.changes_bed_equilibrium && sc.b(u.keys.front().key) && u.changes_bed_equilibrium(sc)) return true;
  return false;
}


mole::MoleParams mole_params(const Scenario& sc) {
  mole::MoleParams p = mole::hp3_preset();
  p.m_hammer = sc.f("mole.m_hammer");
  p.m_casing = sc.f("mole.m_casing");
  p.m_suppressor = sc.f("mole.m_suppressor");
  p.k_drive = sc.f("mole.k_drive");
  p.drive_preload = sc.f("mole.drive_preload");
  p.stroke = sc.f("mole.stroke");
  p.k_brake = sc.f("mole.k_brake");
  p.c_brake = sc.f("mole.c_brake");
  p.return_gap = sc.f("mole.return_gap");
  p.brake_preload = sc.f("mole.brake_preload");
  p.drive_push_only = sc.s("mole.drive_spring") == "push";
  p.e_hammer = sc.f("mole.e_hammer");
  p.e_return = sc.f("mole.e_return");
  p.tether_force = sc.f("mole.tether_force");
  p.gravity = sc.f("bed.gravity");
  apply_effects(sc, Models{.mole = &p});
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("mole: ") + e.what());
  }
  return p;
}

namespace {
std::string shown(double v);
}

void preflight(const Scenario& sc) {
  if (sc.b("hammer.window")) {  // the moving window (granular/bed_extend.hpp)
    const double margin = sc.f("hammer.window_margin"), shift = sc.f("hammer.window_shift");
    if (margin < shift + 0.01)
      throw InputError("hammer.window_margin = " + shown(margin) + " m: the mirrored slab (hammer.window_shift = " + shown(shift) +
                       " m) must lie below the tip with 1 cm to spare; allowed: window_margin >= " + shown(shift + 0.01) + " m");
    if (shift < 8.0 * sc.f("bed.large_radius"))
      throw InputError("hammer.window_shift = " + shown(shift) + " m: a slab thinner than 8 large-grain radii (bed.large_radius = " +
                       shown(sc.f("bed.large_radius")) + " m) is no packing; allowed: window_shift >= " + shown(8.0 * sc.f("bed.large_radius")) + " m");
  }
  if (sc.i("mole.lateral_load_repress") > 0) {
    const std::string rp = "mole.lateral_load_repress = " + std::to_string(sc.i("mole.lateral_load_repress"));
    if (!(sc.f("mole.lateral_load") > 0.0 && sc.f("mole.lateral_load_stiffness") > 0.0))
      throw InputError(rp + ": re-pressing needs an arm, mole.lateral_load > 0 and mole.lateral_load_stiffness > 0 (got " + shown(sc.f("mole.lateral_load")) +
                       " N, " + shown(sc.f("mole.lateral_load_stiffness")) + " N/m); allowed: 0 without them");
    if (!(sc.f("hammer.rest_damping") > 0.0))
      throw InputError(rp + ": the bed and the mole settle under the re-pressed arm with hammer.rest_damping, which is 0; allowed: rest_damping > 0, or lateral_load_repress = 0");
  }
  if (sc.s("hammer.rest_solver") == "quench" && sc.f("mole.lateral_load") > 0.0 && !(sc.f("hammer.rest_damping") > 0.0))
    throw InputError("hammer.rest_damping = 0 with hammer.rest_solver = 'quench' and mole.lateral_load = " + shown(sc.f("mole.lateral_load")) +
                     " N: the quench stops the axial motion only, the casing's sideways motion needs the damping; allowed: rest_damping > 0");
  if (sc.s("hammer.rest_solver") == "quench" && sc.s("run.integrator") != "verlet")
    throw InputError("hammer.rest_solver = 'quench' needs run.integrator = 'verlet' (got '" + sc.s("run.integrator") +
                     "'): the quench reads the forces at the step's end, which only Verlet keeps; allowed: 'damping'");
  if (sc.s("material.tangential") == "spring" && sc.s("run.integrator") != "verlet")
    throw InputError("material.tangential = 'spring' needs run.integrator = 'verlet' (got '" + sc.s("run.integrator") +
                     "'): its springs advance once per step");
  const granular::Body body = penetrator_body(sc);
  const auto lim = granular::time_step_limits(bed_model(sc), deposition_params(sc).species, {body});
  try {
    granular::check_time_step(integrator(sc), sc.f("run.dt"), lim);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
}

BedEngine bed_engine(const Scenario& sc) { return sc.s("bed.engine") == "lammps" ? BedEngine::Lammps : BedEngine::Native; }

namespace {
std::string shown(double v) {  // a value as typed, for a message
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

coupling::LammpsGrainLaw lammps_law(const Scenario& sc) {
  coupling::LammpsGrainLaw law;
  law.pair_granular = sc.s("lammps.pair") == "granular";
  law.rolling_mu = sc.f("lammps.rolling_mu");
  law.rolling_k_factor = sc.f("lammps.rolling_k_factor");
  law.rolling_damping = sc.f("lammps.rolling_damping");
  return law;
}

void engine_preflight(const Scenario& sc, const std::string& command, int ranks) {
  const long dim = sc.i("bed.dimension");
  const bool lammps = bed_engine(sc) == BedEngine::Lammps;
  if (dim == 3 && !lammps)
    throw InputError("bed.dimension = 3: the native engine is 2D (3D spheres run on bed.engine = 'lammps'); allowed: 2");
  if (const std::string& dist = sc.s("bed.size_distribution"); dist != "bidisperse") {
    if (dim != 3)
      throw InputError("bed.size_distribution = '" + dist + "': polydisperse beds are built in 3D only (bed.dimension = 3, bed.engine = 'lammps'); allowed: 'bidisperse'");
    if (!(sc.f("bed.small_radius") < sc.f("bed.large_radius")))
      throw InputError("bed.size_distribution = '" + dist + "': bed.small_radius = " + std::to_string(sc.f("bed.small_radius")) +
                       " m is the bottom of the range and must be below bed.large_radius = " + std::to_string(sc.f("bed.large_radius")) +
                       " m; allowed: small_radius < large_radius");
  }
  if (!lammps) {
    if (sc.s("lammps.pair") != "gran" || sc.f("lammps.rolling_mu") > 0.0)
      throw InputError(sc.s("lammps.pair") != "gran" ? "lammps.pair = '" + sc.s("lammps.pair") + "': LAMMPS's own contact models need bed.engine = 'lammps'; allowed on the native engine: 'gran'"
                                                     : "lammps.rolling_mu = " + shown(sc.f("lammps.rolling_mu")) + ": LAMMPS's rolling resistance needs bed.engine = 'lammps'; allowed on the native engine: 0");
    return;
  }
  if (!coupling::lammps_available())
    throw InputError("bed.engine = 'lammps': this molesim was built without LAMMPS (CMake did not find liblammps-dev); allowed: 'native'");
  if (!command.empty() && command != "impact" && command != "hammer" && command != "tips")
    throw InputError("bed.engine = 'lammps': `molesim " + command + "` runs on the native engine only so far (the LAMMPS engine runs `molesim impact`, `tips` and `hammer`); allowed: 'native'");
  if (command == "hammer" && sc.s("hammer.rest_solver") == "quench")
    throw InputError("hammer.rest_solver = 'quench': the quench edits the native engine's velocities; allowed on bed.engine = 'lammps': 'damping'");
  if (command == "hammer" && sc.b("hammer.window"))
    throw InputError("hammer.window = true: the moving window edits the native engine's discs; allowed on bed.engine = 'lammps': false (a bed deep enough from the start)");
  if (command == "hammer" && sc.s("lammps.pair") == "granular")
    throw InputError("lammps.pair = 'granular': `molesim hammer` resumes through LAMMPS restart files, not yet checked with pair granular's contact history; allowed: 'gran' (pair granular runs `molesim impact` and `tips`)");
  if (command == "tips" && sc.b("tips.wall_contrast"))
    throw InputError("bed.engine = 'lammps': tips.wall_contrast = true needs the Fig. 7 probes, which read the native engine's discs; allowed: false");
  if (dim == 3 && sc.s("penetrator.mass_mode") == "density")
    throw InputError("bed.dimension = 3: penetrator.mass_mode = 'density' sets a slice's mass; allowed: 'fixed' (the 3D mass penetrator.mass)");
  if (dim == 3 && !command.empty() && command != "impact" && command != "hammer" && command != "tips")
    throw InputError("bed.dimension = 3: `molesim " + command + "` runs in 2D only so far (3D runs `molesim impact`, `tips` and `hammer`); allowed: 2");
  if (dim == 3 && command == "hammer" && sc.f("mole.lateral_load") > 0.0)
    throw InputError("bed.dimension = 3: mole.lateral_load = " + std::to_string(sc.f("mole.lateral_load")) +
                     " N moves the casing sideways, which the 3D body of revolution does not (its lateral loads cancel); allowed: 0");
  // the impact's (and the tips') penetrator is a free body of the bed; the hammer's casing is prescribed
  // by the mole; `molesim check` (command "") does not know which it will be
  std::vector<granular::Body> bodies;
  if (command == "impact" || command == "tips") bodies.push_back(penetrator_body(sc));
  const std::string why = coupling::lammps_unsupported(bed_model(sc), bodies, integrator(sc), static_cast<int>(dim), lammps_law(sc));
  if (!why.empty()) throw InputError(why);
  const std::string narrow = coupling::lammps_domain_check(
      sc.f("bed.width"), 2.0 * sc.f("bed.large_radius") + sc.f("bed.skin"), static_cast<int>(dim), ranks);
  if (!narrow.empty()) throw InputError(narrow);
}

granular::Body penetrator_body(const Scenario& sc) {
  granular::Body b = penetrator_shape(sc);
  apply_effects(sc, Models{.body = &b});
  return b;
}

granular::Body casing_body(const Scenario& sc, const coupling::CasingGeometry& geo, double slice_mass) {
  granular::Body b = coupling::make_casing_body(geo, slice_mass);
  apply_effects(sc, Models{.body = &b});
  return b;
}

granular::Body penetrator_shape(const Scenario& sc) {
  const double mu = sc.f("penetrator.mu");
  const auto motion = sc.s("penetrator.motion") == "free" ? granular::BodyMotion::Free : granular::BodyMotion::Vertical;
  const std::string& mode = sc.s("penetrator.mass_mode");
  // fixed: penetrator.mass is the 3D mass, the slice gets f of it; slice: it is the slice's mass as is;
  // density: areal density x 2D area is the slice's mass (the areal density is rho_p b)
  const double slice_mass = mode == "slice" ? sc.f("penetrator.mass") : sc.f("penetrator.mass") * penetrator_fraction(sc);
  if (sc.s("penetrator.shape") == "disc") {
    const double R = sc.f("penetrator.radius");
    const double mass = mode == "density" ? sc.f("penetrator.areal_density") * std::numbers::pi * R * R : slice_mass;
    return coupling::make_disc_body(R, mass, mu, sc.f("penetrator.k_factor"), motion);
  }
  const mole::TipSpec t = tip_spec(sc);
  try {
    mole::validate(t);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("penetrator: ") + e.what());
  }
  granular::Body b = coupling::make_tip_body(t, sc.f("penetrator.base_height"), slice_mass,
                                             mu, sc.f("penetrator.k_factor"), motion);
  if (mode == "density") {
    const double m0 = b.mass;
    b.mass = sc.f("penetrator.areal_density") * granular::polygon_area(b.vertices);
    b.inertia *= b.mass / m0;
  }
  return b;
}

double lowest_point_offset(const granular::Body& b) {
  if (b.vertices.empty()) return b.circle_radius;
  double ymin = 0.0;
  for (const auto& v : b.vertices) ymin = std::min(ymin, v.y);
  return -ymin;
}




ImpactSpec impact_spec(const Scenario& sc) {
  ImpactSpec s;
  s.dt = sc.f("run.dt");
  s.duration = sc.f("run.duration");
  s.sample_every = sc.f("run.sample_every");
  s.stop_speed = sc.f("run.stop_speed");
  s.stop_window = sc.f("run.stop_window");
  s.snapshots = sc.i("run.snapshots");
  s.integrator = integrator(sc);
  s.x_frac = sc.f("penetrator.x");
  s.gap = sc.f("penetrator.gap");
  s.speed = sc.f("penetrator.speed");
  s.gap_from_surface = sc.s("penetrator.gap_from") == "surface";
  s.slice_thickness = slice_thickness(sc).b;
  s.slice_fraction = penetrator_fraction(sc);
  s.disc = sc.s("penetrator.shape") == "disc";
  s.probes = sc.i("tips.probes");
  s.probe_spacing = sc.f("tips.probe_spacing");
  s.bottom = sc.s("bed.bottom");
  return s;
}

HammerSpec hammer_spec(const Scenario& sc) {
  HammerSpec s;
  s.slice_thickness = slice_thickness(sc).b;  // the bed's b (one slice for the bed and the mole)
  s.diameter = sc.f("mole.diameter");
  s.length = sc.f("mole.length");
  s.hull_mu = sc.f("mole.hull_mu");
  s.tip_mu = sc.f("mole.tip_mu");
  s.k_factor = sc.f("penetrator.k_factor");
  s.initial_depth = sc.f("mole.initial_depth");
  s.clearance = sc.f("mole.clearance");
  s.settle_time = sc.f("mole.settle_time");
  s.particles = sc.i("bed.particles");
  s.dt = sc.f("run.dt");
  s.integrator = integrator(sc);
  s.strokes = sc.i("hammer.strokes");
  s.snapshot_every = sc.i("hammer.snapshot_every");
  s.sample_every = sc.f("hammer.sample_every");
  s.stroke_max_time = sc.f("hammer.stroke_max_time");
  s.min_stroke_time = sc.f("hammer.min_stroke_time");
  s.rest_damping = sc.f("hammer.rest_damping");
  s.rest_quench = sc.s("hammer.rest_solver") == "quench";
  s.rest_start_casing = sc.s("hammer.rest_start") == "casing";
  s.wait = sc.f("hammer.wait");
  s.series_every = sc.i("hammer.series_every");
  s.window = sc.b("hammer.window");
  s.window_margin = sc.f("hammer.window_margin");
  s.window_shift = sc.f("hammer.window_shift");
  s.window_settle = sc.f("hammer.window_settle");
  s.rest_speed = sc.f("hammer.rest_speed");
  s.rest_window = sc.f("hammer.rest_window");
  s.rest_tolerance = sc.f("hammer.rest_tolerance");
  s.lateral_load = sc.f("mole.lateral_load");
  s.lateral_load_height = sc.f("mole.lateral_load_height");
  s.lateral_load_mu = sc.f("mole.lateral_load_mu");
  s.lateral_load_vreg = sc.f("mole.lateral_load_vreg");
  s.lateral_load_stiffness = sc.f("mole.lateral_load_stiffness");
  s.lateral_load_repress = sc.i("mole.lateral_load_repress");
  return s;
}

mole::TipSpec mole_tip(const Scenario& sc) {
  return tip_spec(sc, sc.s("mole.tip"), sc.f("mole.tip_angle_deg"), sc.f("mole.diameter"));
}

}  // namespace molesim::scenarios
