#include "io/results_h5.hpp"

#include <numeric>

#include "io/h5.hpp"

namespace molesim::io {

void write_impact(H5::Group& g, const ImpactResult& r) {
  H5::Group tr = h5::group(g, "trajectory");
  h5::write(tr, "t", r.t);
  h5::write(tr, "depth", r.depth);
  h5::write(tr, "velocity", r.velocity);
  h5::write(tr, "force", r.force);
  h5::write(tr, "tip_depth", r.tip_depth);
  h5::attr(tr, "units", "t s; depth m below the free surface (+ down) of the reference point; velocity m/s (+ down); force N, upward grain force on the penetrator; tip_depth m");
  h5::attr(g, "name", r.name);
  h5::attr(g, "final_depth_m", r.final_depth);
  h5::attr(g, "max_depth_m", r.max_depth);
  h5::attr(g, "stop_time_s", r.stop_time);
  h5::attr(g, "tip_length_m", r.tip_length);
  h5::attr(g, "surface_y_m", r.surface_y);
  h5::attr(g, "first_touch_depth_m", r.surface_y - r.touch_y);
  h5::attr(g, "release_gap_m", r.release_gap);
  h5::attr(g, "slice_thickness_m", r.slice_thickness);
  h5::attr(g, "slice_fraction", r.slice_fraction);
  h5::attr(g, "slice_mass_kg", r.mass);
  h5::attr(g, "peak_force_N", r.peak_force);
  h5::attr(g, "impulse_Ns", r.impulse);
  h5::attr(g, "final_kinetic_energy_J", r.final_kinetic_energy);
  h5::attr(g, "mapping_units", "peak_force_N, impulse_Ns, final_kinetic_energy_J, the force series: slice values (divide by slice_fraction for 3D)");
  h5::attr(g, "bottom", r.bottom);
  if (!r.incomplete.empty()) h5::attr(g, "incomplete", r.incomplete);
  if (!r.probe_depth.empty()) {
    H5::Group pg = h5::group(g, "probes");
    h5::write(pg, "depth", r.probe_depth);
    h5::write2d(pg, "vy", r.probe_vy, r.t.size(), r.probe_depth.size());
  }
  write_snapshots(g, r.snapshots);
}

void write_snapshots(H5::Group& g, const std::vector<Snapshot>& snaps) {
  H5::Group sg = h5::group(g, "snapshots");
  for (std::size_t k = 0; k < snaps.size(); ++k) {
    const Snapshot& s = snaps[k];
    H5::Group one = h5::group(sg, std::to_string(k));
    h5::attr(one, "t", s.t);
    h5::write(one, "x", s.x);
    h5::write(one, "y", s.y);
    h5::write(one, "r", s.r);
    h5::write(one, "vx", s.vx);
    h5::write(one, "vy", s.vy);
    h5::write(one, "force", s.force);
    h5::write(one, "id", s.id);
    h5::write(one, "outline_x", s.outline_x);
    h5::write(one, "outline_y", s.outline_y);
    // The same data once more, in the shapes every XDMF reader of ParaView takes as they are
    // (io/xdmf.hpp): the Xdmf3 readers (ParaView's default for .xmf) read neither the JOIN
    // function nor X_Y_Z geometry that would build (x, y, 0) from the columns above, and make no cells
    // for a Polyvertex topology without connectivity.  Added after the columns, which stay as they were.
    // 3D beds: z and vz too, and xyz is (x, y, z)
    if (!s.z.empty()) {
      h5::write(one, "z", s.z);
      h5::write(one, "vz", s.vz);
    }
    h5::write_xyz(one, "xyz", s.x, s.y, s.z);
    h5::write_xyz(one, "vxyz", s.vx, s.vy, s.vz);
    h5::write_xyz(one, "outline_xyz", s.outline_x, s.outline_y, s.outline_z);
    std::vector<int> cells(s.x.size());
    std::iota(cells.begin(), cells.end(), 0);
    h5::write(one, "vertex_cells", cells);
  }
}

void write_hammer(H5::Group& g, const HammerResult& r) {
  h5::attr(g, "name", r.name);
  h5::attr(g, "initial_depth_m", r.initial_depth);
  h5::attr(g, "final_depth_m", r.final_depth);
  h5::attr(g, "mean_progress_per_stroke_m", r.mean_progress);
  h5::attr(g, "slice_thickness_m", r.slice_thickness);
  h5::attr(g, "slice_fraction", r.slice_fraction);
  if (!r.incomplete.empty()) h5::attr(g, "incomplete", r.incomplete);
  auto col = [&](auto get) {
    std::vector<double> v;
    for (const auto& s : r.strokes) v.push_back(get(s));
    return v;
  };
  H5::Group sg = h5::group(g, "strokes");
  h5::write(sg, "index", col([](const StrokeRecord& s) { return double(s.index); }));
  h5::write(sg, "depth_m", col([](const StrokeRecord& s) { return s.depth; }));
  h5::write(sg, "progress_m", col([](const StrokeRecord& s) { return s.progress; }));
  h5::write(sg, "recoil_m", col([](const StrokeRecord& s) { return s.recoil; }));
  h5::write(sg, "casing_peak_velocity_mps", col([](const StrokeRecord& s) { return s.v_peak; }));
  h5::write(sg, "energy_closure", col([](const StrokeRecord& s) { return s.closure; }));
  h5::write(sg, "duration_s", col([](const StrokeRecord& s) { return s.duration; }));
  h5::write(sg, "max_overlap_fraction", col([](const StrokeRecord& s) { return s.max_overlap_fraction; }));
  h5::attr(sg, "units", "forces N in the 2D slice (divide by the group's slice_fraction for the whole mole)");
  h5::write(sg, "peak_tip_force_N", col([](const StrokeRecord& s) { return s.peak_tip_force; }));
  h5::write(sg, "peak_recoil_force_N", col([](const StrokeRecord& s) { return s.peak_recoil_force; }));
  h5::write(sg, "end_mole_speed_mps", col([](const StrokeRecord& s) { return s.end_mole_speed; }));
  h5::write(sg, "end_grain_ke_ratio", col([](const StrokeRecord& s) { return s.end_grain_ke_ratio; }));
  if (pinned(r)) {  // the scoop (coupling/lateral_load.hpp)
    h5::write(sg, "lateral_offset_m", col([](const StrokeRecord& s) { return s.lateral_offset; }));
    h5::write(sg, "scoop_load_N", col([](const StrokeRecord& s) { return s.scoop_load; }));
    h5::write(sg, "work_scoop_J", col([](const StrokeRecord& s) { return s.work_scoop; }));
    h5::write(sg, "repressed", col([](const StrokeRecord& s) { return s.repressed ? 1.0 : 0.0; }));
    h5::write(sg, "repress_drift_m", col([](const StrokeRecord& s) { return s.repress_drift; }));
    h5::write(sg, "repress_shift_m", col([](const StrokeRecord& s) { return s.repress_shift; }));
    h5::write(sg, "scoop_load_start_N", col([](const StrokeRecord& s) { return s.scoop_load_start; }));
  }
  if (windowed(r)) {  // the moving window (hammer.window)
    h5::write(sg, "window_shift_m", col([](const StrokeRecord& s) { return s.window_shift; }));
    h5::write(sg, "window_settle_m", col([](const StrokeRecord& s) { return s.window_settle; }));
    h5::write(sg, "window_added_discs", col([](const StrokeRecord& s) { return double(s.window_added); }));
    h5::write(sg, "particles", col([](const StrokeRecord& s) { return double(s.particles); }));
  }
  H5::Group lg = h5::group(g, "ledger");
  h5::attr(lg, "units", "J in the 2D slice (divide by slice_fraction for the whole mole)");
  h5::write(lg, "released", col([](const StrokeRecord& s) { return s.released; }));
  h5::write(lg, "kinetic", col([](const StrokeRecord& s) { return s.d_kinetic; }));
  h5::write(lg, "brake_potential", col([](const StrokeRecord& s) { return s.d_brake; }));
  h5::write(lg, "dissipation_internal", col([](const StrokeRecord& s) { return s.damper + s.impacts; }));
  h5::write(lg, "work_bed", col([](const StrokeRecord& s) { return s.work_bed; }));
  h5::write(lg, "work_bed_bedside", col([](const StrokeRecord& s) { return s.work_bed_bedside; }));
  h5::write(lg, "work_gravity", col([](const StrokeRecord& s) { return s.work_gravity; }));
  h5::write(lg, "closure", col([](const StrokeRecord& s) { return s.closure_J; }));
  h5::write(lg, "closure_relative", col([](const StrokeRecord& s) { return s.closure; }));
  H5::Group tg = h5::group(g, "series");
  h5::attr(tg, "units", "t s; z_* m (+ down, from the start); v_* m/s; a_* m/s^2; force_* N (slice): force_bed on the casing + down, force_drive spring force + pushing the hammer forward, force_brake on the suppressor + forward");
  h5::write(tg, "t", r.t);
  h5::write(tg, "z_hammer", r.z_h);
  h5::write(tg, "z_casing", r.z_c);
  h5::write(tg, "z_suppressor", r.z_s);
  h5::write(tg, "v_hammer", r.v_h);
  h5::write(tg, "v_casing", r.v_c);
  h5::write(tg, "v_suppressor", r.v_s);
  h5::write(tg, "a_casing", r.a_c);
  h5::write(tg, "a_hammer", r.a_h);
  h5::write(tg, "a_suppressor", r.a_s);
  h5::write(tg, "force_drive", r.f_drive);
  h5::write(tg, "force_brake", r.f_brake);
  h5::write(tg, "force_bed", r.f_bed);
  h5::write(tg, "stroke", r.stroke);
  if (!r.snapshots.empty()) write_snapshots(g, r.snapshots);
}

}  // namespace molesim::io
