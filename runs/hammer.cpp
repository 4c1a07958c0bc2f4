#include "runs/hammer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>

#include "coupling/lammps_bed.hpp"
#include "coupling/mole_coupler.hpp"
#include "coupling/native_bed.hpp"
#include "granular/bed_extend.hpp"
#include "granular/body_contact.hpp"
#include "granular/deposition.hpp"
#include "granular/effect_tether_drag.hpp"
#include "io/checkpoint.hpp"
#include "parallel/spread.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

namespace molesim::runs {
using namespace molesim::scenarios;
using namespace molesim::io;

namespace {

// Largest overlap / radius of grains touching the casing or each other within `reach` of it.
double max_overlap_near(const granular::Simulation& sim, std::size_t b, double reach) {
  const granular::BedState& s = sim.state();
  const auto& body = sim.bodies()[b];
  const double* bq = s.body(b);
  const auto& nl = sim.neighbors();
  const double W = sim.model().width;
  double worst = 0.0;
  std::vector<char> near(s.n, 0);
  std::vector<granular::EdgeGeom> edges;  // once, not twice per disc
  granular::body_edges(body, edges);
  for (std::size_t i = 0; i < s.n; ++i) {
    const double dx = granular::wrap_dx(s.x()[i] - bq[granular::BX], W), dy = s.y()[i] - bq[granular::BY];
    const auto c = granular::disc_vs_body(body, edges, dx, dy, s.r[i] + reach);
    if (!c.touching) continue;
    near[i] = 1;
    const auto c0 = granular::disc_vs_body(body, edges, dx, dy, s.r[i]);
    if (c0.touching) worst = std::max(worst, c0.delta / s.r[i]);
  }
  for (std::size_t i = 0; i < s.n; ++i) {
    if (!near[i]) continue;
    for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::uint32_t j = nl.j[k];
      const double dx = s.x()[j] + nl.shift[k] * W - s.x()[i], dy = s.y()[j] - s.y()[i];
      const double d = std::sqrt(dx * dx + dy * dy);
      const double delta = s.r[i] + s.r[j] - d;
      if (delta > 0.0) worst = std::max(worst, delta / std::min(s.r[i], s.r[j]));
    }
  }
  return worst;
}

// The same from a frame of any engine (coupling/bed.hpp): the grains within `reach` of the body, their
// overlap with it and with every other grain (periodic in x), without a neighbour list.
double max_overlap_near(const coupling::BedFrame& fr, const granular::Body& body, const coupling::BodyPose& p,
                        double W, double reach) {
  const double c = std::cos(p.theta), sn = std::sin(p.theta);
  double worst = 0.0;
  const std::size_t n = fr.x.size();
  const bool three_d = !fr.z.empty();  // 3D: a body of revolution about the axis through (p.x, W/2)
  std::vector<granular::EdgeGeom> edges;
  granular::body_edges(body, edges);
  for (std::size_t i = 0; i < n; ++i) {
    double dxw = granular::wrap_dx(fr.x[i] - p.x, W);
    if (three_d) dxw = std::hypot(dxw, granular::wrap_dx(fr.z[i] - 0.5 * W, W));
    const double dyw = fr.y[i] - p.y;
    const double dx = c * dxw + sn * dyw, dy = -sn * dxw + c * dyw;  // the body's frame
    if (!granular::disc_vs_body(body, edges, dx, dy, fr.r[i] + reach).touching) continue;
    const auto c0 = granular::disc_vs_body(body, edges, dx, dy, fr.r[i]);
    if (c0.touching) worst = std::max(worst, c0.delta / fr.r[i]);
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double ex = granular::wrap_dx(fr.x[j] - fr.x[i], W), ey = fr.y[j] - fr.y[i];
      const double ez = three_d ? granular::wrap_dx(fr.z[j] - fr.z[i], W) : 0.0;
      const double delta = fr.r[i] + fr.r[j] - std::sqrt(ex * ex + ey * ey + ez * ez);
      if (delta > 0.0) worst = std::max(worst, delta / std::min(fr.r[i], fr.r[j]));
    }
  }
  return worst;
}

}  // namespace

std::vector<bool> casing_cut(const granular::BedState& bed, const granular::Body& casing, double width, double x0,
                             double y_base, double clearance, double clearance_minus_x) {
  std::vector<bool> drop(bed.n, false);
  const double c_minus = clearance_minus_x < 0.0 ? clearance : clearance_minus_x;
  for (std::size_t i = 0; i < bed.n; ++i) {
    const double dx = granular::wrap_dx(bed.x()[i] - x0, width), dy = bed.y()[i] - y_base;
    // the clearance only beside the hull: under the tip base a disc is cut with its own radius, so the
    // tip is not hung in a gap it would fall through in stroke 1
    const double reach = dy < 0.0 ? bed.r[i] : bed.r[i] + (dx < 0.0 ? c_minus : clearance);
    drop[i] = granular::disc_vs_body(casing, dx, dy, reach).touching;
  }
  return drop;
}

HammerResult run_hammer(const Scenario& sc, granular::BedState bed, const mole::TipSpec& tip, const Progress& progress,
                        Slot* ck, bool bed_settled) {
  auto wall0 = std::chrono::steady_clock::now();
  const HammerSpec hs = hammer_spec(sc);  // the run's settings, typed (scenarios/setup.hpp)
  HammerResult res;
  if (ck && ck->keeps_result() && ck->load("result", [&](Archive& a) { archive(a, res); })) return res;
  res.name = tip.name();
  res.angle_deg = tip.kind == mole::TipKind::Cone ? tip.angle_deg : std::numeric_limits<double>::quiet_NaN();
  try {
    mole::validate(tip);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("mole tip: ") + e.what());
  }
  const granular::BedModel model = bed_model(sc);
  coupling::SliceMapping map{hs.slice_thickness, hs.diameter};
  // a 3D bed (bed.dimension = 3, the LAMMPS engine) takes the whole mole: no slice, f = 1
  const bool three_d = sc.i("bed.dimension") == 3;
  const double frac = three_d ? 1.0 : map.fraction();
  res.slice_thickness = three_d ? 0.0 : map.slice_thickness;  // 0: no slice (summary.json says null)
  res.slice_fraction = frac;
  const mole::MoleParams p3 = mole_params(sc);
  const mole::MoleParams ps = three_d ? p3 : coupling::scale_to_slice(p3, map);
  coupling::CasingGeometry geo{tip, hs.length, hs.hull_mu, hs.tip_mu,
                              hs.k_factor};
  if (geo.length <= mole::tip_length(tip)) throw InputError("mole.length = " + std::to_string(geo.length) + ": must exceed the tip length");
  granular::Body casing = casing_body(sc, geo, ps.m_casing);  // with hull_friction and tether_drag

  // Insertion: carve the casing's shape (plus the clearance beside the hull) out of the relaxed bed at
  // the initial depth, then let the grains settle against the fixed casing.
  const double x0 = 0.5 * model.width;
  const bool pinned_by_arm = !three_d && hs.lateral_load > 0.0 && hs.lateral_load_stiffness > 0.0;
  const double L = mole::tip_length(tip);
  if (2.0 * (0.5 * tip.base_width + 2e-3) >= model.width)
    throw InputError("mole.diameter = " + std::to_string(tip.base_width) + " m: the casing must be narrower than bed.width = " +
                     std::to_string(model.width) + " m minus two grains");
  double surface = 0.0, y_base = 0.0;
  const auto place = [&](double surf) {
    surface = surf;
    y_base = surface - hs.initial_depth + L;
    if (surface - hs.initial_depth <= model.bottom.y + 0.01)
      throw InputError("mole.initial_depth = " + std::to_string(hs.initial_depth) + " m: the tip would be within 1 cm of the bottom of a " +
                       std::to_string(surface) + " m deep bed; allowed: initial_depth < " + std::to_string(surface - 0.01) + " m");
  };
  // The engine (bed.engine): the coupling, the snapshots and the loop below see it through the bed
  // interface (coupling/bed.hpp); the checkpoints, the bed's stage timers and the neighbour list of the
  // overlap report are the native engine's (none on the LAMMPS engine: docs/lammps.md).
  const bool native = bed_engine(sc) == BedEngine::Native;
  std::optional<granular::Simulation> sim_;
  std::optional<coupling::NativeBed> native_view;
  std::unique_ptr<coupling::Bed> other;
  std::size_t b = 0;
  double mm = 0.0, mr = 0.0;  // mean grain mass and radius
  std::size_t ngrains = 0;
  // A resumed run on the LAMMPS engine: the bed comes back from the restart file its checkpoint names
  // (written at the restart point of that stroke boundary), not from the initial bed
  std::string restart_in;
  std::vector<double> engine_in;
  if (!native && ck) ck->load("state", [&](Archive& a) {
    a("engine_restart", restart_in);
    a("engine_state", engine_in);
  });
  if (!restart_in.empty() && engine_in.size() > 3 && static_cast<int>(engine_in[3]) != parallel::spread_size())
    throw InputError("resume: the checkpoint was written by " + std::to_string(static_cast<int>(engine_in[3])) +
                     " MPI rank(s) sharing one LAMMPS bed, this is " + std::to_string(parallel::spread_size()) +
                     "; allowed: the same rank count (mpirun -np " + std::to_string(static_cast<int>(engine_in[3])) + ")");
  if (three_d && !restart_in.empty()) {
    other = coupling::make_lammps_bed_from_restart(model, {casing}, restart_in, engine_in, hs.dt, 3, {}, scenarios::lammps_law(sc));
    const coupling::BedFrame fr = other->frame(0);
    ngrains = fr.x.size();
    for (const double r : fr.r) {
      mm += sc.f("material.grain_density") * 4.0 / 3.0 * M_PI * r * r * r;
      mr += r;
    }
  } else if (three_d) {
    // the spheres of the bed's data file; the hole carved about the vertical axis through (x0, W/2):
    // a sphere goes when the disc at its horizontal distance rho from the axis touches the casing's
    // profile (plus the clearance beside the hull), as casing_cut does in the slice
    const double W = model.width, z0 = 0.5 * W, clear = hs.clearance;
    other = coupling::make_lammps_bed_3d(model, {casing}, bed3d_file(sc), hs.dt, [&](const coupling::BedFrame& fr) {
      place(free_surface_3d(fr, W, x0, z0));
      const double yb = y_base;
      return coupling::GrainDrop([&casing, x0, z0, W, yb, clear](double x, double y, double z, double r) {
        const double rho = std::hypot(granular::wrap_dx(x - x0, W), granular::wrap_dx(z - z0, W)), dy = y - yb;
        return granular::disc_vs_body(casing, rho, dy, dy < 0.0 ? r : r + clear).touching;
      });
    });
    other->set_pose(0, {x0, y_base, 0.0, 0.0, 0.0, 0.0});
    const coupling::BedFrame fr = other->frame(0);
    ngrains = fr.x.size();
    for (const double r : fr.r) {
      mm += sc.f("material.grain_density") * 4.0 / 3.0 * M_PI * r * r * r;
      mr += r;
    }
  } else {
    // Effects that change the bed's equilibrium: settle the bed under them first (runs/bed.hpp).
    {
      granular::RelaxReport rep;
      res.settled = bed_settled || settle_under_effects(sc, bed, &rep);
      res.settle_time = rep.time;
    }
    bed.clear_bodies();
    place(granular::free_surface_near(bed, model.width, x0, kSurfaceHalfWidth));
    // pinned by an arm (coupling/lateral_load.hpp): the hole is the same 2 c wider than the mole, but the
    // casing goes in against its +x wall (axis at x0 + c, the whole gap on the scoop's side), where the
    // arm presses with F_L; a mole started in the middle would be thrown across the gap at the first blow
    const double x_in = x0 + (pinned_by_arm ? hs.clearance : 0.0);
    granular::remove_discs(bed, pinned_by_arm ? casing_cut(bed, casing, model.width, x_in, y_base, 0.0, 2.0 * hs.clearance)
                                              : casing_cut(bed, casing, model.width, x0, y_base, hs.clearance));
    b = bed.add_body();
    bed.body(b)[granular::BX] = x_in;
    bed.body(b)[granular::BY] = y_base;
    if (native) {
      sim_.emplace(model, std::vector<granular::Body>{casing}, bed, hs.integrator, hs.dt, threads(sc));
      native_view.emplace(*sim_);
    } else if (!restart_in.empty()) {
      other = coupling::make_lammps_bed_from_restart(model, {casing}, restart_in, engine_in, hs.dt, 2, bed.id, scenarios::lammps_law(sc));
    } else {
      other = coupling::make_lammps_bed(model, {casing}, bed, hs.dt, scenarios::lammps_law(sc));
    }
    const granular::BedState& s0 = native ? sim_->state() : bed;
    ngrains = s0.n;
    for (std::size_t i = 0; i < s0.n; ++i) { mm += s0.m[i]; mr += s0.r[i]; }
  }
  res.particles = ngrains;
  if (ngrains < 10) throw InputError("bed.particles = " + std::to_string(hs.particles) + ": fewer than 10 grains remain around the mole");
  coupling::Bed& bed_view = native ? static_cast<coupling::Bed&>(*native_view) : *other;
  granular::BedState& s = native ? sim_->state() : bed;  // native only (checkpoints, messages)
  mm /= static_cast<double>(ngrains);
  mr /= static_cast<double>(ngrains);
  double ke_rest = hs.rest_tolerance * mm * model.gravity * mr * static_cast<double>(ngrains);
  // Checkpoint at a stroke boundary: bed, simulation memory, mole state and the results so far.
  mole::MoleState ms;
  double depth_prev = hs.initial_depth;
  long step_count = 0, st_next = 1;
  double y_ref = bed_view.pose(b).y;  // z_c = 0 (the casing is held fixed while the grains settle)
  double window_lift = 0.0;           // m, the bed's frame lifted by the moving window so far (hammer.window)
  double win_shift = 0.0, win_settle = 0.0;  // m, the window before the current stroke: bed added, settling under the tip
  long win_added = 0;                        // discs added before the current stroke
  std::string restart_file;  // the LAMMPS engine: the restart file of the last checkpoint
  // the pinning arm's contact point (coupling/lateral_load.hpp x_wall): where the hull touches the hole's
  // +x wall at the insertion, moved to the casing by each re-press (mole.lateral_load_repress)
  double scoop_x_wall = 0.5 * model.width + hs.clearance;
  auto state_io = [&](Archive& a) {
    if (native) {
      archive_running_bed(a, s, *sim_);
    } else {  // the grains are in the restart file; the rest of the engine's state here
      std::vector<double> es = a.saving() ? bed_view.engine_state() : std::vector<double>{};
      a("engine_state", es);
      a("engine_restart", restart_file);
      if (!a.saving()) bed_view.set_engine_state(es);
    }
    Archive ra = a.sub("result");
    archive(ra, res);
    Archive mo = a.sub("mole");
    archive(mo, ms);
    a("depth_prev", depth_prev);
    a("step_count", step_count);
    a("next_stroke", st_next);
    a("y_ref", y_ref);
    a("window_lift", window_lift);
    a("window_shift", win_shift);
    a("window_settle", win_settle);
    a("window_added", win_added);
    a("scoop_x_wall", scoop_x_wall);
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    a("wall_s", wall);
    if (!a.saving()) wall0 = std::chrono::steady_clock::now() - std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(wall));
  };
  const bool resumed = (native || !restart_in.empty()) && ck && ck->load("state", state_io);
  const long st_resumed = resumed ? st_next : 0;
  if (!resumed) {
    // settle with the standard wall's static reaction frozen into the absorbing wall
    if (model.bottom.kind == granular::BottomKind::Absorbing) sim_->freeze_wall_preload();  // native only (lammps_unsupported)
    const long nset = std::lround(hs.settle_time / bed_view.dt());
    double quiet = 0.0;
    for (long k = 0; k < nset; ++k) {
      try {
        bed_view.step();
      } catch (const granular::BlowUp& e) {
        res.incomplete = std::string("while settling around the casing: ") + e.what();
        res.initial_depth = res.final_depth = hs.initial_depth;
        return res;
      }
      if (k % 20 == 0) {
        quiet = bed_view.grain_kinetic_energy() < ke_rest ? quiet + 20 * bed_view.dt() : 0.0;
        if (quiet > hs.rest_window) break;
      }
    }
    y_ref = bed_view.pose(b).y;
  }
  // the rest criterion's energy scale over the bed's discs now (a windowed run resumed: more of them)
  const auto rescale_rest = [&] {
    mm = mr = 0.0;
    for (std::size_t i = 0; i < s.n; ++i) { mm += s.m[i]; mr += s.r[i]; }
    mm /= static_cast<double>(s.n);
    mr /= static_cast<double>(s.n);
    ke_rest = hs.rest_tolerance * mm * model.gravity * mr * static_cast<double>(s.n);
  };
  if (resumed && window_lift != 0.0) {  // the model's bed coordinates (the crust's surface) follow the frame
    sim_->frame_moved_up(window_lift);
    rescale_rest();
  }

  mole::MoleIntegrator mole(ps);
  coupling::MoleCoupler coupler(bed_view, b, mole, y_ref);
  res.initial_depth = hs.initial_depth;
  const double dt = bed_view.dt();
  const long sample_every = std::max(1L, std::lround(hs.sample_every / dt));
  const long nstrokes = hs.strokes;
  const double t_max = hs.stroke_max_time, t_min = hs.min_stroke_time;
  const double v_rest = hs.rest_speed, w_rest = hs.rest_window;
  // tether_drag effect (granular/effect_tether_drag.hpp, set on the casing's Body, whose motion the
  // mole prescribes): F_d = -F f tanh(v_c / v_reg) on the casing (+z down; f the slice factor, as for
  // mole.tether_force), from the casing velocity at the start of each coupled step and held over it
  // with the bed force (the coupling's zero-order hold; stable as dt F / (m_c v_reg) = 0.05 << 2).
  const bool drag_on = casing.drag_force > 0.0;
  const double m_mole = ps.m_hammer + ps.m_casing + ps.m_suppressor;  // kg (slice)
  // the run stops (incomplete, the strokes so far kept) once the tip is within 1 cm of the bottom (the
  // insertion's own limit): below that the absorbing wall, not the bed, would be resisting
  double z_bottom_guard = (y_ref - L) - (model.bottom.y + 0.01);
  const double drag_f = casing.drag_force * frac;
  const double drag_v = casing.drag_vreg;
  if (drag_on && granular::tether_drag_rate(dt, drag_f, ps.m_casing, drag_v) >= 2.0)
    throw InputError("effects.tether_drag.v_reg = " + std::to_string(drag_v) + " m/s: the drag's near-rest damping rate makes the coupled step unstable; allowed: v_reg > " +
                     std::to_string(granular::tether_drag_min_vreg(dt, drag_f, ps.m_casing)) + " m/s");
  // Pinning (coupling/lateral_load.hpp): the scoop's load F_L = f x mole.lateral_load along +x makes the
  // casing's x a degree of freedom of the coupler, m_tot x'' = F_L + F_bed,x (m_tot: the three slice
  // masses); the scoop's friction -mu_s F_L tanh(v_c / v_reg) acts along the axis, held over each coupled
  // step with the bed force like the tether drag and booked as work_scoop.
  coupling::LateralLoad pin;
  pin.force = hs.lateral_load * frac;
  pin.mass = m_mole;
  pin.mu = hs.lateral_load_mu;
  pin.v_reg = hs.lateral_load_vreg;
  pin.stiffness = hs.lateral_load_stiffness * frac;  // the arm's k_s scales with the slice as its load
  pin.x_wall = scoop_x_wall;  // x_0 (the insertion's axis) + the gap beside the hull, or the last re-press
  pin.width = model.width;
  const bool pin_fric = pin.on() && pin.mu > 0.0;
  if (pin_fric && granular::tether_drag_rate(dt, pin.mu * pin.force, ps.m_casing, pin.v_reg) >= 2.0)
    throw InputError("mole.lateral_load_vreg = " + std::to_string(pin.v_reg) + " m/s: the scoop friction's near-rest damping rate makes the coupled step unstable; allowed: lateral_load_vreg > " +
                     std::to_string(granular::tether_drag_min_vreg(dt, pin.mu * pin.force, ps.m_casing)) + " m/s");
  // the arm's spring alone on the three masses: the symplectic step needs dt sqrt(k_s / m_tot) < 2 with
  // the hull contacts' stiffness on top, so k_s alone is held to a quarter of that
  if (pin.on() && dt * std::sqrt(pin.stiffness / pin.mass) >= 0.5)
    throw InputError("mole.lateral_load_stiffness = " + std::to_string(hs.lateral_load_stiffness) +
                     " N/m: the arm's spring makes the coupled lateral step unstable at run.dt; allowed: below " +
                     std::to_string(0.25 * pin.mass / (dt * dt) / frac) + " N/m");
  if (pin.on()) coupler.set_lateral_load(pin);
  if (progress) progress(0.0, static_cast<double>(nstrokes), 0);  // the start: the reference of the rate
  // Per-step timing by phase of the stroke (io/results.hpp PhaseTiming): one clock read at the start
  // of each step, one after the coupled step, and the bed's own stage timers (granular StageTimes)
  using clk = std::chrono::steady_clock;
  const auto secs = [](clk::duration d) { return std::chrono::duration<double>(d).count(); };
  io::PhaseTiming* ph = nullptr;  // the phase the open step is charged to
  clk::time_point t_it{}, t_cs{};
  granular::StageTimes st0{};
  std::size_t nb0 = 0;
  const auto open_step = [&](io::PhaseTiming& phase) {
    ph = &phase;
    t_it = t_cs = clk::now();
    st0 = bed_view.stage_times();
    nb0 = native ? sim_->neighbors().builds : 0;
  };
  const auto close_step = [&] {
    if (!ph) return;
    const auto now = clk::now();
    const granular::StageTimes st1 = bed_view.stage_times();
    const double t_bed = st1.total - st0.total, nb = st1.neighbour - st0.neighbour, pr = st1.pairs - st0.pairs,
                 wb = st1.walls_bodies - st0.walls_bodies;
    ++ph->steps;
    ph->rebuilds += native ? static_cast<long>(sim_->neighbors().builds - nb0) : 0;
    ph->total += secs(now - t_it);
    ph->neighbour += nb;
    ph->pairs += pr;
    ph->walls_bodies += wb;
    ph->integration += t_bed - nb - pr - wb;
    ph->mole += secs(t_cs - t_it) - t_bed;  // the coupled step beyond the bed's: CVODE and the coupling
    ph->runner += secs(now - t_cs);
    ph = nullptr;
  };
  const long snap_every = hs.snapshot_every;
  if (snap_every > 0 && !resumed) res.snapshots.push_back(take_snapshot(bed_view, b));
  // The moving window (hammer.window; granular/bed_extend.hpp, docs/coupling.md): before a stroke whose
  // tip starts less than window_margin above the bottom, the bed grows below by window_shift (its bottom
  // slab mirrored about the wall, the frame lifted), the grains settle around the held casing on a
  // standard wall, the absorbing wall's static reaction is frozen again, and the run goes on in the
  // lifted frame (z_c and every depth keep their meaning).  At a stroke boundary the bed is at rest, as
  // where a checkpoint is written; the checkpoint of that boundary holds the extended bed.
  const double r_big = s.r.empty() ? 0.0 : *std::max_element(s.r.begin(), s.r.end());
  const auto extend_window = [&] {
    const double Lw = hs.window_shift;
    sim_->store_springs();
    std::size_t idc = 0;
    std::vector<double> bxi = sim_->body_springs(&idc);
    // the grains under the tip (within its half width of the axis, 3 cm below it), by id: how far the
    // bed under the mole settles while it is held
    const double xc = bed_view.pose(b).x, tip_y = coupler.y_of(ms.z_c) - L;
    std::vector<std::pair<std::uint32_t, double>> under;
    for (std::size_t i = 0; i < s.n; ++i)
      if (std::abs(granular::wrap_dx(s.x()[i] - xc, model.width)) < 0.5 * tip.base_width && s.y()[i] < tip_y && s.y()[i] > tip_y - 0.03)
        under.emplace_back(s.id[i], s.y()[i] + Lw);
    const std::size_t added = granular::extend_below(s, model.bottom.y, Lw);
    double* bq = s.body(b);
    bq[granular::BVX] = bq[granular::BVY] = bq[granular::BW] = 0.0;  // held while the grains settle
    coupler.lift(Lw);
    y_ref += Lw;
    window_lift += Lw;
    sim_->frame_moved_up(Lw);
    rescale_rest();
    {
      granular::BedModel standard = sim_->model();
      standard.bottom.kind = granular::BottomKind::Standard;
      granular::Simulation settle(standard, sim_->bodies(), s, hs.integrator, dt, threads(sc));
      settle.set_body_springs(std::move(bxi), idc);
      const long nset = std::lround(hs.window_settle / dt);
      double quiet = 0.0;
      for (long k = 0; k < nset; ++k) {
        settle.step();
        if (k % 20 == 0) {
          quiet = settle.kinetic_energy() < ke_rest ? quiet + 20 * dt : 0.0;
          if (quiet > hs.rest_window) break;
        }
      }
      if (model.bottom.kind == granular::BottomKind::Absorbing) settle.freeze_wall_preload();
      bxi = settle.body_springs(&idc);
    }  // its springs go into the state
    sim_->set_body_springs(std::move(bxi), idc);
    sim_->state_changed();
    rescale_rest();  // over the discs in their order now, as a resumed run computes it from the checkpoint
    std::vector<double> y_of_id(granular::id_count(s), 0.0);
    for (std::size_t i = 0; i < s.n; ++i) y_of_id[s.id[i]] = s.y()[i];
    double drop = 0.0;
    for (const auto& [id, y0] : under) drop += y0 - y_of_id[id];
    win_shift += Lw;
    win_settle += under.empty() ? 0.0 : drop / static_cast<double>(under.size());
    win_added += static_cast<long>(added);
    z_bottom_guard = (y_ref - L) - (model.bottom.y + 0.01);
  };
  for (long st = st_next; st <= nstrokes; ++st) {
    if (st != st_resumed) win_shift = win_settle = 0.0, win_added = 0;  // a resumed stroke keeps its checkpoint's
    if (hs.window && native) {
      try {
        for (;;) {
          const double tip_h = coupler.y_of(ms.z_c) - L - model.bottom.y;  // the tip's height above the bottom
          if (tip_h >= hs.window_margin) break;
          if (tip_h < hs.window_shift + 2.0 * r_big) {
            res.incomplete = "stroke " + std::to_string(st) + ": the tip starts " + std::to_string(tip_h) + " m above the bottom, inside the slab hammer.window_shift = " +
                             std::to_string(hs.window_shift) + " m the window would mirror; use a larger hammer.window_margin (one stroke went deeper than window_margin - window_shift)";
            break;
          }
          extend_window();
        }
      } catch (const granular::BlowUp& e) {
        res.incomplete = std::string("while the bed settled after the window's extension: ") + e.what();
      }
      if (!res.incomplete.empty()) break;
    }
    if (native) {
      if (ck && ck->due()) {
        st_next = st;
        ck->save(state_io);
      }
    } else if (st > 1 && st != st_resumed) {
      // the LAMMPS engine's restart point before every stroke after the first (docs/checkpoints.md):
      // with a checkpoint due, its restart file is written there too.  (None before stroke 1: the
      // settling and the first stroke stay one LAMMPS run, as on the native engine.)  One bed over all
      // ranks: rank 0 (the one that keeps the checkpoints) decides for all, the file name matters on
      // rank 0 only (it writes it).
      const auto due_here = [&] { return ck != nullptr && ck->due(); };
      const bool due = coupling::lammps_domains() ? parallel::spread_root_decides(due_here) : due_here();
      const std::string prev = restart_file;
      const std::string file = !due ? std::string() : ck ? ck->sibling("-stroke" + std::to_string(st) + ".restart") : std::string("molesim.restart");
      bed_view.restart_point(file);
      if (due && ck) {
        st_next = st;
        restart_file = file;
        ck->save(state_io);
        std::error_code ec;
        if (!prev.empty() && prev != file) std::filesystem::remove(prev, ec);  // the checkpoint no longer names it
      }
    }
    // The arm re-pressed (mole.lateral_load_repress = N, as InSight's team did between hammering
    // sessions): before strokes 1 + N, 1 + 2N, ... the arm's contact point moves to the casing's present
    // x, so it presses with F_L again (a mole that gave way into the wall had unloaded it), and the bed
    // and the mole settle under the load as in the rest phase: velocities damped at hammer.rest_damping,
    // the mole (its mechanism at rest: one body) free along its axis under gravity, the grains, the
    // tether drag and the scoop's friction, until the rest criterion holds or hammer.window_settle has
    // passed.  This is before the stroke's release, so its work is in no stroke's ledger; its axial move
    // is the stroke's repress_drift (and part of its progress), its steps are charged to the "wait"
    // phase of time_split.  After the checkpoint of this boundary: a resumed run redoes it from the same
    // state.
    double repress_drift = 0.0, repress_shift = 0.0;
    bool repressed = false;
    if (hs.lateral_load_repress > 0 && pin.on() && st > 1 && (st - 1) % hs.lateral_load_repress == 0 && res.incomplete.empty()) {
      coupler.repress_at_casing();
      scoop_x_wall = coupler.scoop_x_wall();
      repressed = true;
      const double zr = ms.z_c, xr = bed_view.pose(b).x;
      bed_view.set_velocity_damping(hs.rest_damping);
      coupler.set_lateral_damping(hs.rest_damping);
      const long nrep = std::lround(hs.window_settle / dt);
      double quiet_r = 0.0;
      try {
        for (long kr = 0; kr < nrep; ++kr) {
          open_step(res.timing.wait);
          const double fd = drag_on ? -granular::tether_drag_magnitude(drag_f, drag_v, ms.v_c) : 0.0;
          const double fs = pin_fric ? pin.scoop_friction(ms.v_c, coupler.scoop_load()) : 0.0;
          coupler.step(ms, fd + fs - hs.rest_damping * m_mole * ms.v_c);
          t_cs = clk::now();
          ++step_count;
          close_step();
          if (kr % 10 == 0) {
            const bool still = std::abs(ms.v_c) < v_rest && std::abs(coupler.lateral_velocity()) < v_rest &&
                               bed_view.grain_kinetic_energy() < ke_rest;
            quiet_r = still ? quiet_r + 10 * dt : 0.0;
            if (quiet_r >= w_rest) break;
          }
        }
      } catch (const granular::BlowUp& e) {
        res.incomplete = std::string("while the bed settled under the re-pressed arm before stroke ") + std::to_string(st) + ": " + e.what();
      }
      ph = nullptr;
      bed_view.set_velocity_damping(0.0);
      coupler.set_lateral_damping(0.0);
      repress_drift = ms.z_c - zr;
      repress_shift = granular::wrap_dx(bed_view.pose(b).x - xr, model.width);
      if (!res.incomplete.empty()) break;
    }
    ms.t = 0.0;
    mole.start_stroke(ms);
    coupler.sync(ms);
    const double z0 = ms.z_c;
    const double bed_w0 = coupler.bed_work();
    StrokeRecord rec;
    rec.index = static_cast<int>(st);
    rec.particles = static_cast<long>(native ? s.n : ngrains);
    rec.window_shift = win_shift;
    rec.window_settle = win_settle;
    rec.window_added = win_added;
    rec.repressed = repressed;
    rec.repress_drift = repress_drift;
    rec.repress_shift = repress_shift;
    rec.scoop_load_start = coupler.scoop_load();
    // long runs keep the time series of every series_every-th stroke (and the first) only: the memory
    // per stroke is then the stroke record plus a fixed share of one stroke's series
    const bool keep_series = st == 1 || st % hs.series_every == 0;
    double drag_work = 0.0;  // J (slice), work of the tether drag, booked by the mole in W_ext
    double damp_work = 0.0;  // J (slice), work of the rest phase's damping on the casing, booked in W_ext too
    bool resting = false;    // in the rest phase (hammer.rest_damping)
    std::size_t log_seen = 0;
    double scoop_work = 0.0;  // J (slice), work of the scoop's friction (pinning), booked likewise
    double quiet = 0.0;
    double t_st = 0.0;
    long k = 0;
    while (t_st < t_max) {
      close_step();
      open_step(resting ? res.timing.rest : res.timing.blow);
      double f_drag = 0.0;
      if (drag_on) f_drag = -granular::tether_drag_magnitude(drag_f, drag_v, ms.v_c);
      // rest phase: the mole as one body (its mechanism is at rest) decays at the grains' rate,
      // F = -gamma (m_h + m_c + m_s) v_c held over the step (stable: gamma dt << 1)
      const double f_damp = resting ? -hs.rest_damping * m_mole * ms.v_c : 0.0;
      const double z_prev = ms.z_c;
      double f = 0.0;
      const double f_scoop = pin_fric ? pin.scoop_friction(ms.v_c, coupler.scoop_load()) : 0.0;
      try {
        f = coupler.step(ms, f_drag + f_damp + f_scoop);
        t_cs = clk::now();
        if (!std::isfinite(ms.z_c) || !std::isfinite(ms.v_c))
          throw granular::BlowUp(bed_view.time(), "the mole's casing state is non-finite in stroke " + std::to_string(st),
                                 native ? granular::likely_cause(sim_->integrator(), dt, granular::time_step_limits(sim_->model(), granular::species_of(s), sim_->bodies()))
                                        : std::string("the LAMMPS engine's state blew up (dt too large for the contacts?)"));
      } catch (const granular::BlowUp& e) {
        res.incomplete = e.what();
        break;
      }
      drag_work += f_drag * (ms.z_c - z_prev);
      damp_work += f_damp * (ms.z_c - z_prev);
      if (resting && hs.rest_quench && mole.casing_acceleration(ms, f + f_drag + f_damp + f_scoop) * ms.v_c < 0.0) {
        // the mole's quench (hammer.rest_solver = "quench"): its forces' power F.v_c turned negative, so the
        // mole (one body in the rest phase) stops; the kinetic energy taken is booked as the rest phase's
        // work on the casing, so the ledger still closes
        const double ke = mole::kinetic_energy(ps, ms);
        ms.v_h = ms.v_c = ms.v_s = 0.0;
        const double taken = ke - mole::kinetic_energy(ps, ms);
        ms.w_external -= taken;
        damp_work -= taken;
      }
      // the impulses of the first hammer blow and of the first return (second) blow on the casing
      for (const auto& lg = mole.impact_log(); log_seen < lg.size(); ++log_seen) {
        const mole::ImpactEvent& e = lg[log_seen];
        const bool hammer = e.contact == mole::Contact::HammerAnvil;
        double& slot = hammer ? rec.hammer_blow_impulse : rec.second_blow_impulse;
        if (slot == 0.0) {  // reduced mass of the two bodies (a merged partner makes this a lower bound)
          const double m1 = hammer ? ps.m_hammer : ps.m_suppressor;
          slot = m1 * ps.m_casing / (m1 + ps.m_casing) * (e.v_rel_post - e.v_rel_pre);
        }
      }
      if (ms.z_c > z_bottom_guard) {
        res.incomplete = "stroke " + std::to_string(st) + ": the tip came within 1 cm of the bed's bottom (depth " +
                         std::to_string(res.initial_depth + ms.z_c) + " m); use a deeper bed (bed.particles) for this many strokes";
        break;
      }
      if (pin_fric) scoop_work += f_scoop * (ms.z_c - z_prev);
      t_st += dt;
      ++k;
      ++step_count;
      rec.recoil = std::max(rec.recoil, z0 - ms.z_c);
      rec.peak_tip_force = std::max(rec.peak_tip_force, -f);  // the grains resisting the casing (-z)
      {  // the suppressor's brake spring + damper pushing the casing backwards (-F_b on the casing)
        rec.peak_recoil_force = std::max(rec.peak_recoil_force, mole::brake_force(ps, ms));
      }
      rec.v_peak = std::max(rec.v_peak, ms.v_c);
      if (keep_series && k % sample_every == 0) {
        res.t.push_back(bed_view.time());
        res.z_h.push_back(ms.z_h);
        res.z_c.push_back(ms.z_c);
        res.z_s.push_back(ms.z_s);
        res.v_h.push_back(ms.v_h);
        res.v_c.push_back(ms.v_c);
        res.v_s.push_back(ms.v_s);
        const double ac = mole.casing_acceleration(ms, f);
        const double fd = mole::drive_force(ps, ms);
        const double fb = mole::brake_force(ps, ms);
        res.a_c.push_back(ac);
        res.a_h.push_back(ms.hammer_on_anvil ? ac : fd / ps.m_hammer + ps.gravity);
        res.a_s.push_back(ms.suppressor_on_stop ? ac : (fb - fd) / ps.m_suppressor + ps.gravity);
        res.f_drive.push_back(fd);
        res.f_brake.push_back(fb);
        res.f_bed.push_back(f);
        res.stroke.push_back(static_cast<double>(st));
      }
      if (!resting && (hs.rest_damping > 0.0 || hs.rest_quench) && t_st >= t_min && ms.hammer_on_anvil &&
          std::abs(ms.v_h - ms.v_c) < v_rest && std::abs(ms.v_s - ms.v_c) < v_rest &&
          (ps.brake_preload <= 0.0 || ms.suppressor_on_stop) && (!hs.rest_start_casing || std::abs(ms.v_c) < v_rest)) {
        resting = true;
        rec.rest_phase_start = t_st;
        bed_view.set_velocity_damping(hs.rest_damping);
        coupler.set_lateral_damping(hs.rest_damping);
        if (hs.rest_quench && !bed_view.set_velocity_quench(true))
          throw std::invalid_argument("hammer.rest_solver = 'quench': this bed engine has no quench");
      }
      if (k % 10 == 0) {
        const bool still = std::abs(ms.v_c) < v_rest && std::abs(ms.v_h - ms.v_c) < v_rest &&
                           std::abs(ms.v_s - ms.v_c) < v_rest && std::abs(coupler.lateral_velocity()) < v_rest &&
                           bed_view.grain_kinetic_energy() < ke_rest;
        quiet = still ? quiet + 10 * dt : 0.0;
        if (t_st >= t_min && quiet >= w_rest) { rec.at_rest = true; break; }
      }
    }
    close_step();
    // what the rest criterion saw when the stroke ended (at rest, or at the cap: which part held it up)
    rec.end_mole_speed = std::max({std::abs(ms.v_c), std::abs(ms.v_h - ms.v_c), std::abs(ms.v_s - ms.v_c), std::abs(coupler.lateral_velocity())});
    rec.end_grain_ke_ratio = ke_rest > 0.0 ? bed_view.grain_kinetic_energy() / ke_rest : 0.0;
    bed_view.set_velocity_damping(0.0);
    coupler.set_lateral_damping(0.0);
    bed_view.set_velocity_quench(false);
    // the wait between blows: bed and mole evolve undamped (the casing's drift is the measurement)
    if (res.incomplete.empty() && hs.wait > 0.0) {
      const double zw = ms.z_c;
      const long nwait = std::lround(hs.wait / dt);
      try {
        for (long kw = 0; kw < nwait; ++kw) {  // the tether drag and the scoop act on as in the stroke
          const double fd = drag_on ? -granular::tether_drag_magnitude(drag_f, drag_v, ms.v_c) : 0.0;
          const double fs = pin_fric ? pin.scoop_friction(ms.v_c, coupler.scoop_load()) : 0.0;
          const double zp = ms.z_c;
          open_step(res.timing.wait);
          coupler.step(ms, fd + fs);
          t_cs = clk::now();
          drag_work += fd * (ms.z_c - zp);
          scoop_work += fs * (ms.z_c - zp);
          ++step_count;
          close_step();
        }
      } catch (const granular::BlowUp& e) {
        res.incomplete = e.what();
      }
      ph = nullptr;
      rec.wait_drift = ms.z_c - zw;
    }
    if (!res.incomplete.empty()) break;  // the interrupted stroke is not a stroke
    if (progress) progress(static_cast<double>(st), static_cast<double>(nstrokes), step_count);
    const mole::EnergyLedger led = mole::energy_ledger(ps, ms);
    rec.duration = t_st;
    rec.depth = res.initial_depth + ms.z_c;
    rec.progress = rec.depth - depth_prev;
    depth_prev = rec.depth;
    rec.released = led.released;
    rec.d_kinetic = led.d_kinetic;
    rec.d_brake = led.d_brake;
    rec.damper = led.damper;
    rec.impacts = led.impact;
    rec.work_gravity = led.gravity;
    // the work of the grains alone: the mole's W_ext also holds the tether drag's, the rest phase's and
    // the scoop's (each 0 when off)
    rec.work_bed = -(led.external - drag_work - damp_work - scoop_work);
    rec.work_rest_damping = damp_work;
    rec.work_tether_drag = drag_work;
    rec.work_scoop = scoop_work;
    rec.lateral_offset = granular::wrap_dx(bed_view.pose(b).x - x0, model.width);
    rec.scoop_load = coupler.scoop_load();
    rec.work_bed_bedside = -(coupler.bed_work() - bed_w0);
    rec.closure = led.released > 0.0 ? std::abs(led.closure) / led.released : 0.0;
    rec.closure_J = led.closure;
    rec.max_overlap_fraction = native ? max_overlap_near(*sim_, b, 0.02)
                                      : max_overlap_near(bed_view.frame(b), casing, bed_view.pose(b), model.width, 0.02);
    res.strokes.push_back(rec);
    if (snap_every > 0 && st % snap_every == 0) res.snapshots.push_back(take_snapshot(bed_view, b));
  }
  res.final_depth = depth_prev;
  res.mean_progress = res.strokes.empty() ? 0.0 : (res.final_depth - res.initial_depth) / static_cast<double>(res.strokes.size());
  res.steps = step_count;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (ck) ck->save_result([&](Archive& a) { archive(a, res); });
  return res;
}


}  // namespace molesim::runs
