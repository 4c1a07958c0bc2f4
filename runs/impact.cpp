#include "runs/impact.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include <memory>
#include <optional>

#include "coupling/lammps_bed.hpp"
#include "coupling/native_bed.hpp"
#include "granular/simulation.hpp"
#include "mole/tip.hpp"
#include "io/checkpoint.hpp"
#include "runs/bed.hpp"
#include "runs/threads.hpp"
#include "scenarios/setup.hpp"

namespace molesim::runs {
using namespace molesim::scenarios;
using namespace molesim::io;

Snapshot take_snapshot(const coupling::Bed& bed, std::size_t body) {
  coupling::BedFrame f = bed.frame(body);
  Snapshot sn;
  sn.t = f.t;
  sn.x = std::move(f.x);
  sn.y = std::move(f.y);
  sn.r = std::move(f.r);
  sn.vx = std::move(f.vx);
  sn.vy = std::move(f.vy);
  sn.force = std::move(f.force);
  sn.id = std::move(f.id);
  sn.outline_x = std::move(f.outline_x);
  sn.outline_y = std::move(f.outline_y);
  sn.z = std::move(f.z);
  sn.vz = std::move(f.vz);
  sn.outline_z = std::move(f.outline_z);
  return sn;
}

ImpactResult run_impact(const Scenario& sc, granular::BedState bed, const granular::Body& body,
                        bool with_probes, const Progress& progress, Slot* ck, bool bed_settled) {
  auto wall0 = std::chrono::steady_clock::now();
  const ImpactSpec is = impact_spec(sc);  // the run's settings, typed (scenarios/setup.hpp)
  ImpactResult res;
  if (ck && ck->keeps_result() && ck->load("result", [&](Archive& a) { archive(a, res); })) return res;
  res.name = body.name;
  res.particles = bed.n;
  res.angle_deg = std::numeric_limits<double>::quiet_NaN();
  const granular::BedModel model = bed_model(sc);
  res.bottom = is.bottom;
  const bool is_tip = !body.vertices.empty();
  if (is_tip) {
    double ymin = 0.0;
    for (const auto& v : body.vertices) ymin = std::min(ymin, v.y);
    res.tip_length = -ymin;
    if (!is.disc && body.name.rfind("cone", 0) == 0) res.angle_deg = std::stod(body.name.substr(4));
  }
  const double ref_off = is_tip ? 0.0 : body.circle_radius;  // depth reference: base (tip) or lowest point (disc)
  const double low_off = lowest_point_offset(body);
  // a 3D bed takes the whole penetrator: no slice (thickness 0, f = 1; summary.json says null)
  res.slice_thickness = sc.i("bed.dimension") == 3 ? 0.0 : is.slice_thickness;
  res.slice_fraction = sc.i("bed.dimension") == 3 ? 1.0 : is.slice_fraction;
  res.mass = body.mass;
  auto kinetic = [&](const coupling::BodyPose& p) {
    return 0.5 * body.mass * (p.vx * p.vx + p.vy * p.vy) + 0.5 * body.inertia * p.omega * p.omega;
  };
  // The engine (bed.engine, bed.dimension): the loop below sees it through the bed interface
  // (coupling/bed.hpp) only; the Fig. 7 probes and the checkpoints read the native engine's state and
  // exist on it only (scenarios::engine_preflight refuses the LAMMPS engine for the commands that need
  // them).
  const bool native = bed_engine(sc) == BedEngine::Native;
  const bool three_d = sc.i("bed.dimension") == 3;
  std::optional<granular::Simulation> sim_;
  std::optional<coupling::NativeBed> native_view;
  std::unique_ptr<coupling::Bed> other;
  std::size_t b = 0;
  if (three_d) {
    // spheres from the bed's LAMMPS data file (runs/bed.cpp, make_bed); the body placed by its first
    // touch with them (place_body_3d)
    other = coupling::make_lammps_bed_3d(model, {body}, bed3d_file(sc), is.dt, {}, scenarios::lammps_law(sc));
    const coupling::BedFrame fr = other->frame(0);
    res.particles = fr.x.size();
    const coupling::BodyPose p0 = place_body_3d(fr, model, body, is.x_frac, is.gap, is.speed, &res.surface_y,
                                                is.gap_from_surface, &res.touch_y);
    other->set_pose(0, p0);
    res.release_gap = p0.y - low_off - res.touch_y;
    res.initial_kinetic_energy = kinetic(p0);
  } else {
    bed.clear_bodies();
    {  // effects that change the bed's equilibrium (runs/bed.hpp, settle_under_effects); no-op otherwise
      granular::RelaxReport rep;
      res.settled = bed_settled || settle_under_effects(sc, bed, &rep);
      res.settle_time = rep.time;
    }
    b = place_body(bed, model, body, is.x_frac, is.gap, is.speed, &res.surface_y, is.gap_from_surface, &res.touch_y);
    res.release_gap = bed.body(b)[granular::BY] - low_off - res.touch_y;
    {
      const double* q0 = bed.body(b);
      res.initial_kinetic_energy = kinetic({0.0, 0.0, 0.0, q0[granular::BVX], q0[granular::BVY], q0[granular::BW]});
    }
    if (native) {
      sim_.emplace(model, std::vector<granular::Body>{body}, bed, is.integrator, is.dt, threads(sc));
      native_view.emplace(*sim_);
      if (model.bottom.kind == granular::BottomKind::Absorbing) sim_->freeze_wall_preload();
    } else {
      other = coupling::make_lammps_bed(model, {body}, bed, is.dt, scenarios::lammps_law(sc));
    }
  }
  coupling::Bed& view = native ? static_cast<coupling::Bed&>(*native_view) : *other;
  granular::BedState& s = native ? sim_->state() : bed;  // native only (probes, checkpoints)

  // Fig. 7 probes: the discs within 3 mm of points equally spaced below the initial tip, tracked by id
  std::vector<std::vector<std::uint32_t>> probe_ids;
  if (with_probes) {
    const double x0 = s.body(b)[granular::BX], ytip = s.body(b)[granular::BY] - low_off;
    const long np = is.probes;
    for (long k = 1; k <= np; ++k) {
      const double py = ytip - static_cast<double>(k) * is.probe_spacing;
      res.probe_depth.push_back(static_cast<double>(k) * is.probe_spacing);
      std::vector<std::uint32_t> ids;
      for (std::size_t i = 0; i < s.n; ++i) {
        const double dx = granular::wrap_dx(s.x()[i] - x0, model.width), dy = s.y()[i] - py;
        if (dx * dx + dy * dy < 9e-6) ids.push_back(s.id[i]);
      }
      probe_ids.push_back(ids);
    }
  }
  std::vector<std::size_t> where;  // id -> index, refreshed when discs are re-ordered
  auto probe_values = [&]() {
    where.assign(s.n, 0);
    for (std::size_t i = 0; i < s.n; ++i) where[s.id[i]] = i;
    for (const auto& ids : probe_ids) {
      double v = 0.0;
      for (auto id : ids) v += s.vy()[where[id]];
      res.probe_vy.push_back(ids.empty() ? 0.0 : v / static_cast<double>(ids.size()));
    }
  };

  const double dt = is.dt, t_end = is.duration;
  const long sample_every = std::max(1L, std::lround(is.sample_every / dt));
  const long nsnap = is.snapshots;
  const double snap_dt = nsnap > 0 ? t_end / static_cast<double>(nsnap) : 1e300;
  double next_snap = 0.0;
  const double v_stop = is.stop_speed, w_stop = is.stop_window;
  double rest_since = -1.0;
  long k = 0;
  auto record = [&]() {
    const coupling::BodyPose bq = view.pose(b);
    res.t.push_back(view.time());
    res.depth.push_back(res.surface_y - (bq.y - ref_off));
    res.tip_depth.push_back(res.surface_y - (bq.y - low_off));
    res.velocity.push_back(-bq.vy);
    res.force.push_back((native ? sim_->steps() : k) > 0 ? view.load(b).fy : 0.0);
    if (with_probes) probe_values();
  };
  record();
  // Checkpoint: everything the loop below continues from (io/checkpoint.hpp).  The set-up
  // above is repeated on resume (it is cheap and deterministic); its results are then overwritten.
  auto state_io = [&](Archive& a) {
    archive_running_bed(a, s, *sim_);
    Archive ra = a.sub("result");
    archive(ra, res);
    a("probe_ids", probe_ids);
    a("k", k);
    a("next_snap", next_snap);
    a("rest_since", rest_since);
    double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    a("wall_s", wall);
    if (!a.saving()) wall0 = std::chrono::steady_clock::now() - std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(wall));
  };
  if (ck && native) ck->load("state", state_io);
  while (view.time() < t_end - 0.5 * dt) {
    if (view.time() >= next_snap - 0.5 * dt) {
      res.snapshots.push_back(take_snapshot(view, b));
      next_snap += snap_dt;
    }
    try {
      view.step();
      if (!std::isfinite(view.pose(b).y)) {  // between the periodic checks
        if (native) sim_->check_health();
        else throw granular::BlowUp(view.time(), "the penetrator's position is not finite", "the LAMMPS engine's state blew up (dt too large for the contacts?)");
      }
    } catch (const granular::BlowUp& e) {
      res.incomplete = e.what();
      break;
    }
    ++k;
    const coupling::BodyPose bq = view.pose(b);
    res.peak_force = std::max(res.peak_force, view.load(b).fy);
    if (k % sample_every == 0) record();
    if (bq.y - low_off < model.bottom.y) {  // fell through the whole bed: nothing stops it
      res.passed_through = true;
      break;
    }
    const double speed = std::hypot(bq.vx, bq.vy), t = view.time();
    if (speed < v_stop && t > 0.005) {
      if (rest_since < 0.0) rest_since = t;
      if (t - rest_since >= w_stop) { res.stopped = true; break; }
    } else {
      rest_since = -1.0;
    }
    if (progress && k % 200 == 0) progress(t, t_end, k);
    if (ck && native && k % 64 == 0 && ck->due()) ck->save(state_io);
  }
  if (res.incomplete.empty()) {  // a blown-up state is not worth a sample (it may hold NaN)
    if (k % sample_every != 0) record();
    res.snapshots.push_back(take_snapshot(view, b));
  }
  const double t_last = view.time();
  res.stop_time = res.stopped ? rest_since : t_last;
  // Final depth: mean depth over the last stop_window of the run.  When the penetrator has come to
  // rest that window is the rest period; when it is still rocking on the elastic bed (soft grains,
  // loading-only damping) the mean over the window is the depth it oscillates about.
  {
    double sum = 0.0;
    int cnt = 0;
    for (std::size_t k2 = res.t.size(); k2-- > 0;) {
      if (res.t[k2] < t_last - w_stop && cnt > 0) break;
      sum += res.depth[k2];
      ++cnt;
    }
    res.final_depth = sum / cnt;
  }
  res.max_depth = *std::max_element(res.depth.begin(), res.depth.end());
  res.impulse = view.load(b).impulse_y;  // the body's accumulator starts at 0 when it is placed
  res.final_kinetic_energy = kinetic(view.pose(b));
  res.steps = native ? sim_->steps() : k;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (ck) ck->save_result([&](Archive& a) { archive(a, res); });
  return res;
}


}  // namespace molesim::runs
