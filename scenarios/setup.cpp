#include "scenarios/setup.hpp"

#include <omp.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <type_traits>
#include <variant>

#include "coupling/penetrator.hpp"
#include "granular/body_contact.hpp"
#include "granular/forces.hpp"
#include "granular/simulation.hpp"
#include <numbers>
#include "scenarios/bed_io.hpp"
#include "scenarios/h5.hpp"
#include "bed_builder_version.hpp"  // generated: MOLESIM_BED_BUILDER_VERSION

namespace molesim::scenarios {

namespace fs = std::filesystem;

double mean_disc_mass(const Scenario& sc) {
  const double f = sc.f("bed.large_fraction");
  return (1.0 - f) * sc.f("bed.small_mass") + f * sc.f("bed.large_mass");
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
  m.bottom.kind = sc.s("bed.bottom") == "standard" ? granular::BottomKind::Standard : granular::BottomKind::Absorbing;
  m.bottom.k_absorb = sc.f("bed.absorbing_k");
  m.bottom.backstop_fraction = sc.f("bed.backstop_fraction");
  m.effects.rotation.enabled = sc.b("effects.rotation.enabled");
  m.effects.rotation.inertia_factor = sc.f("effects.rotation.inertia_factor");
  m.skin = sc.f("bed.skin");
  if (!with_effects) return m;
  // The candidate effects (granular/effects.hpp).  Not part of the cached bed (bed_cache_key): the
  // runners settle the cached bed under those that change its equilibrium (settle_under_effects).
  if (sc.b("effects.rolling_resistance.enabled")) {
    m.effects.rolling.enabled = true;
    m.effects.rolling.mu_r = sc.f("effects.rolling_resistance.mu_r");
    m.effects.rotation.enabled = true;  // rolling resistance acts on spins
  }
  if (sc.b("effects.hertz.enabled")) {
    m.effects.hertz.enabled = true;
    m.effects.hertz.exponent = sc.f("effects.hertz.exponent");
    m.effects.hertz.ref_overlap = sc.f("effects.hertz.ref_overlap");
  }
  if (sc.b("effects.cohesion.enabled")) {
    m.effects.cohesion.enabled = true;
    // Bond number Bo = F_c / (mean disc weight); mean over the species by number fraction
    m.effects.cohesion.force = sc.f("effects.cohesion.bond_number") * mean_disc_mass(sc) * m.gravity;
    m.effects.cohesion.range = sc.f("effects.cohesion.range");
  }
  if (sc.b("effects.overburden.enabled")) {
    m.effects.overburden.enabled = true;
    m.effects.overburden.load = sc.f("effects.overburden.load");
  }
  if (sc.b("effects.reflecting_bottom.enabled")) {
    m.bottom.kind = granular::BottomKind::Standard;
    m.bottom.k_factor = sc.f("effects.reflecting_bottom.k_factor");
  }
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

void set_default_threads(int n) {
  if (n > 0) omp_set_num_threads(n);
}

int threads(const Scenario& sc) {
  const long t = sc.i("run.threads");
  return t > 0 ? static_cast<int>(t) : omp_get_max_threads();
}

int concurrent_workers(const Scenario& sc, std::size_t runs) {
  if (!sc.b("run.concurrent_runs") || runs < 2) return 1;
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads(sc)), runs));
}

Scenario study_run(const Scenario& sc) {
  Scenario one = sc;
  if (sc.b("run.concurrent_runs")) one.set("run.threads=1");
  return one;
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

double grain_body_mu(const Scenario& sc, const std::string& key) {
  return sc.b("effects.hull_friction.enabled") ? sc.f("effects.hull_friction.mu") : sc.f(key);
}

bool settle_needed(const Scenario& sc) {
  return sc.b("effects.rolling_resistance.enabled") || sc.b("effects.hertz.enabled") || sc.b("effects.cohesion.enabled") ||
         sc.b("effects.overburden.enabled") ||
         (sc.b("effects.reflecting_bottom.enabled") && sc.f("effects.reflecting_bottom.k_factor") != 1.0);
}

bool settle_under_effects(const Scenario& sc, granular::BedState& bed, granular::RelaxReport* report) {
  if (!settle_needed(sc)) return false;
  bed.clear_bodies();
  granular::RelaxParams rp;
  rp.tolerance = sc.f("bed.relax_tolerance");
  rp.window = sc.f("bed.relax_window");
  rp.max_time = sc.f("bed.relax_max_time");
  rp.threads = threads(sc);
  const granular::BedModel m = bed_model(sc);
  const auto lim = granular::time_step_limits(m, granular::species_of(bed), {});
  rp.dt = std::min(0.5 * std::min(lim.dt_max_verlet, lim.t_contact_eq9), 3e-5);
  granular::RelaxReport rep;
  try {
    rep = granular::relax(m, bed, rp);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("settling the bed under the effects: ") + e.what());
  }
  if (report) *report = rep;
  return true;
}

mole::MoleParams mole_params(const Scenario& sc) {
  mole::MoleParams p = mole::hp3_like_preset();
  p.m_hammer = sc.f("mole.m_hammer");
  p.m_casing = sc.f("mole.m_casing");
  p.m_suppressor = sc.f("mole.m_suppressor");
  p.k_drive = sc.f("mole.k_drive");
  p.drive_preload = sc.f("mole.drive_preload");
  p.stroke = sc.f("mole.stroke");
  p.k_brake = sc.f("mole.k_brake");
  p.c_brake = sc.f("mole.c_brake");
  p.return_gap = sc.f("mole.return_gap");
  p.e_hammer = sc.f("mole.e_hammer");
  // hammer_restitution effect: extra internal loss at the hammer-anvil impact, e = (1 - loss) e_hammer
  if (sc.b("effects.hammer_restitution.enabled")) p.e_hammer *= 1.0 - sc.f("effects.hammer_restitution.loss");
  p.e_return = sc.f("mole.e_return");
  p.tether_force = sc.f("mole.tether_force");
  p.gravity = sc.f("bed.gravity");
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("mole: ") + e.what());
  }
  return p;
}

void preflight(const Scenario& sc) {
  const granular::Body body = penetrator_body(sc);
  const auto lim = granular::time_step_limits(bed_model(sc), deposition_params(sc).species, {body});
  try {
    granular::check_time_step(integrator(sc), sc.f("run.dt"), lim);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
}

granular::Body penetrator_body(const Scenario& sc) {
  granular::Body b = penetrator_shape(sc);
  if (sc.b("effects.tether_drag.enabled")) {
    b.drag_force = sc.f("effects.tether_drag.force");
    b.drag_vreg = sc.f("effects.tether_drag.v_reg");
  }
  return b;
}

granular::Body penetrator_shape(const Scenario& sc) {
  const double mu = grain_body_mu(sc, "penetrator.mu");
  const auto motion = sc.s("penetrator.motion") == "free" ? granular::BodyMotion::Free : granular::BodyMotion::Vertical;
  const bool by_density = sc.s("penetrator.mass_mode") == "density";
  if (sc.s("penetrator.shape") == "disc") {
    const double R = sc.f("penetrator.radius");
    const double mass = by_density ? sc.f("penetrator.areal_density") * std::numbers::pi * R * R : sc.f("penetrator.mass");
    return coupling::make_disc_body(R, mass, mu, sc.f("penetrator.k_factor"), motion);
  }
  const mole::TipSpec t = tip_spec(sc);
  try {
    mole::validate(t);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("penetrator: ") + e.what());
  }
  granular::Body b = coupling::make_tip_body(t, sc.f("penetrator.base_height"), sc.f("penetrator.mass"),
                                             mu, sc.f("penetrator.k_factor"), motion);
  if (by_density) {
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

std::string bed_cache_key(const Scenario& sc) {
  // Everything that builds the bed: the builder's own version (a hash of its sources, compiler and
  // flags, generated by CMake), every bed.* key but the two that only say where a bed comes from,
  // every material.* key, the rotation effect (the only effect the cached bed knows), and the thread
  // count of the relaxation (the pair sums are deterministic at a fixed thread count only,
  // granular/forces.cpp).  Taken from the schema, not from a hand-kept list, so a new bed key is in it.
  std::ostringstream os;
  os.precision(17);
  os << "builder=" << MOLESIM_BED_BUILDER_VERSION << ";relax_threads=" << threads(sc) << ";";
  auto in = [](const std::string& k, const char* prefix) { return k.rfind(prefix, 0) == 0; };
  for (const KeySpec& k : schema()) {
    if (!(in(k.key, "bed.") || in(k.key, "material.") || in(k.key, "effects.rotation."))) continue;
    if (k.key == "bed.cache" || k.key == "bed.file") continue;
    os << k.key << "=";
    std::visit([&](const auto& v) {
      using T = std::decay_t<decltype(v)>;
      if constexpr (std::is_same_v<T, std::vector<double>>) {
        for (double e : v) os << e << ",";
      } else {
        os << v;
      }
    }, sc.value(k.key));
    os << ";";
  }
  return os.str();
}

namespace {
std::string cache_dir() {
  if (const char* c = std::getenv("MOLESIM_CACHE")) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return std::string(x) + "/molesim";
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/molesim";
  return ".molesim-cache";
}
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) { h ^= c; h *= 1099511628211ull; }
  return h;
}

// The whole relaxed state, so that a bed read back is the bed that was built, bit for bit (positions,
// velocities, rotation angles and spins, per-disc constants, order, the wall's static reaction).
void save_bed(const std::string& path, const granular::BedState& s, const std::string& key, const granular::RelaxReport& rep) {
  fs::create_directories(fs::path(path).parent_path());
  h5::AtomicH5 f(path);
  H5::Group g = f.root();
  h5::attr(g, "key", key);
  h5::attr(g, "surface_y", s.surface_y);
  h5::attr(g, "t", s.t);
  h5::attr(g, "relax_time", rep.time);
  h5::attr(g, "relax_converged", rep.converged ? 1.0 : 0.0);
  h5::attr(g, "relax_kinetic_per_disc", rep.kinetic_per_disc);
  h5::attr(g, "relax_threshold", rep.threshold);
  h5::attr(g, "relax_steps", static_cast<double>(rep.steps));
  h5::write(g, "q", std::vector<double>(s.q.begin(), s.q.begin() + static_cast<std::ptrdiff_t>(6 * s.n)));
  h5::write(g, "r", s.r);
  h5::write(g, "m", s.m);
  h5::write(g, "inv_m", s.inv_m);
  h5::write(g, "inv_I", s.inv_I);
  h5::write(g, "wall_preload", s.wall_preload);
  std::vector<int> sp(s.species.begin(), s.species.end()), id(s.id.begin(), s.id.end());
  h5::write(g, "species", sp);
  h5::write(g, "id", id);
  f.commit();
}

bool load_bed(const std::string& path, const std::string& key, granular::BedState& s, granular::RelaxReport& rep) {
  if (!fs::exists(path)) return false;
  try {
    H5::H5File f(path, H5F_ACC_RDONLY);
    H5::Group g = f.openGroup("/");
    if (!g.attrExists("key") || h5::attr_str(g, "key") != key) return false;
    const auto q = h5::read(g, "q"), r = h5::read(g, "r"), m = h5::read(g, "m"), im = h5::read(g, "inv_m"),
               iI = h5::read(g, "inv_I"), wp = h5::read(g, "wall_preload");
    const auto sp = h5::read_int(g, "species"), id = h5::read_int(g, "id");
    const std::size_t n = r.size();
    if (n == 0 || q.size() != 6 * n || m.size() != n || im.size() != n || iI.size() != n || wp.size() != n ||
        sp.size() != n || id.size() != n)
      return false;
    s.resize(n, 0);
    std::copy(q.begin(), q.end(), s.q.begin());
    s.r = r;
    s.m = m;
    s.inv_m = im;
    s.inv_I = iI;
    s.wall_preload = wp;
    for (std::size_t i = 0; i < n; ++i) {
      s.species[i] = static_cast<std::uint8_t>(sp[i]);
      s.id[i] = static_cast<std::uint32_t>(id[i]);
    }
    s.surface_y = h5::attr_double(g, "surface_y");
    s.t = h5::attr_double(g, "t");
    rep.time = h5::attr_double(g, "relax_time");
    rep.converged = h5::attr_double(g, "relax_converged") > 0.5;
    rep.kinetic_per_disc = h5::attr_double(g, "relax_kinetic_per_disc");
    rep.threshold = h5::attr_double(g, "relax_threshold");
    rep.steps = static_cast<decltype(rep.steps)>(h5::attr_double(g, "relax_steps"));
    return true;
  } catch (const H5::Exception&) {
    return false;  // unreadable or older cache entry: rebuild
  }
}
}  // namespace

granular::BedState make_bed(const Scenario& sc, BedInfo* info, bool verbose) {
  BedInfo local;
  BedInfo& bi = info ? *info : local;
  if (const std::string& file = sc.s("bed.file"); !file.empty()) {  // a bed built elsewhere (docs/interchange.md)
    bi.bed_file = file;
    granular::BedState s = bedio::read_bed_file(file, sc.f("bed.width"), sc.f("effects.rotation.inertia_factor"));
    if (verbose) std::cerr << "molesim: bed from file " << file << " (" << s.n << " discs)\n";
    return s;
  }
  const std::string key = bed_cache_key(sc);
  std::ostringstream name;
  name << cache_dir() << "/beds/bed-" << std::hex << fnv1a(key) << ".h5";
  bi.cache_file = name.str();
  granular::BedState s;
  const auto t0 = std::chrono::steady_clock::now();
  if (sc.b("bed.cache") && load_bed(bi.cache_file, key, s, bi.relax)) {
    bi.from_cache = true;
    if (verbose) std::cerr << "molesim: bed from cache " << bi.cache_file << "\n";
    return s;
  }
  if (verbose) std::cerr << "molesim: building bed (" << sc.i("bed.particles") << " discs: deposition + relaxation)\n";
  s = granular::deposit(deposition_params(sc));
  granular::RelaxParams rp;
  rp.dt = sc.f("run.dt");
  rp.tolerance = sc.f("bed.relax_tolerance");
  rp.window = sc.f("bed.relax_window");
  rp.max_time = sc.f("bed.relax_max_time");
  rp.threads = threads(sc);
  granular::BedModel m = bed_model(sc, false);  // the cached bed knows no candidate effect but rotation
  // relaxation step: the grains' own stability limit (no penetrator yet), capped at the run's dt scale
  const auto lim = granular::time_step_limits(m, deposition_params(sc).species, {});
  rp.dt = std::min(0.5 * std::min(lim.dt_max_verlet, lim.t_contact_eq9), 3e-5);
  try {
    bi.relax = granular::relax(m, s, rp);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("bed relaxation: ") + e.what());
  }
  bi.build_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (verbose)
    std::cerr << "molesim: bed relaxed in " << bi.relax.time << " s simulated (" << bi.build_wall_s << " s wall)"
              << (bi.relax.converged ? "" : " -- WARNING: energy criterion not reached") << "\n";
  if (sc.b("bed.cache")) {
    try {
      save_bed(bi.cache_file, s, key, bi.relax);
    } catch (const std::exception& e) {
      if (verbose) std::cerr << "molesim: could not cache the bed: " << e.what() << "\n";
    }
  }
  return s;
}

std::size_t place_body(granular::BedState& s, const granular::BedModel& m, const granular::Body& b,
                       double x_frac, double gap, double speed, double* surface_y, bool from_surface) {
  const double x0 = x_frac * m.width;
  double half = 0.0;
  for (const auto& v : b.vertices) half = std::max(half, std::abs(v.x));
  if (b.vertices.empty()) half = b.circle_radius;
  double top = -1e300;
  for (std::size_t i = 0; i < s.n; ++i) {
    const double dx = granular::wrap_dx(s.x()[i] - x0, m.width);
    if (std::abs(dx) < half + s.r[i]) top = std::max(top, s.y()[i] + s.r[i]);
  }
  double rmax = 0.0;
  for (double r : s.r) rmax = std::max(rmax, r);
  if (2.0 * (half + rmax) >= m.width)
    throw InputError("bed.width = " + std::to_string(m.width) + " m: the penetrator (" + std::to_string(2.0 * half) +
                     " m wide) must be narrower than the periodic box minus a grain; allowed: bed.width > " +
                     std::to_string(2.0 * (half + rmax)) + " m");
  if (top < -1e299) top = 0.0;
  const double surf = granular::free_surface_near(s, m.width, x0, 0.025);
  if (surface_y) *surface_y = surf;
  const std::size_t k = s.add_body();
  double* bq = s.body(k);
  bq[granular::BX] = x0;
  // from the surface: the depth record starts at -gap whatever the packing's roughness under the
  // penetrator (10 um clearance keeps a grain that sticks out higher from starting in contact)
  const double lowest = from_surface ? std::max(surf + gap, top + 1e-5) : top + gap;
  bq[granular::BY] = lowest + lowest_point_offset(b);
  bq[granular::BVY] = -speed;
  return k;
}

}  // namespace molesim::scenarios
