#pragma once
// ONE field list per run record and state struct: fields(a, x) names every member of x once, for any
// archive `a` with operator()(name, member&), list(name, vector, each) and table(...) (a list of structs of
// scalars, which an archive may store by column) -- the HDF5 checkpoints
// (io/checkpoint.hpp, Archive), the CBOR codec between MPI ranks (io/codec.cpp) and the bed cache
// (io/bed_cache.cpp) all read and write through these.  A new member is listed here, once.
// (results.h5 and summary.json are presentations with their own documented names and units,
// docs/hdf5.md; they are written from the records in io/results_h5.cpp and analysis/summary.cpp.)
#include <initializer_list>
#include <utility>
#include <vector>

#include "granular/state.hpp"
#include "io/results.hpp"
#include "mole/three_mass.hpp"

// The one remaining guard against a member added to a struct but not to its list below.
static_assert(sizeof(molesim::io::ImpactResult) == 448 && sizeof(molesim::io::Snapshot) == 296,
              "ImpactResult/Snapshot changed: list the new member in io/fields.hpp, then update this size");
static_assert(sizeof(molesim::io::HammerResult) == 536 + sizeof(molesim::io::HammerTiming) && sizeof(molesim::io::StrokeRecord) == 312,
              "HammerResult/StrokeRecord changed: list the new member in io/fields.hpp, then update this size");
static_assert(sizeof(molesim::granular::BedState) == 344 && sizeof(molesim::io::BedInfo) == 120 &&
                  sizeof(molesim::granular::RelaxReport) == 40,
              "BedState/BedInfo/RelaxReport changed: list the new member in io/fields.hpp, then update this size");

namespace molesim::io {

template <class A>
void fields(A& a, granular::BedState& s) {
  a("n", s.n);
  a("n_bodies", s.n_bodies);
  a("t", s.t);
  a("q", s.q);
  a("r", s.r);
  a("m", s.m);
  a("inv_m", s.inv_m);
  a("inv_I", s.inv_I);
  a("wall_preload", s.wall_preload);
  a("id", s.id);
  a("species", s.species);
  a("body_force_ext", s.body_force_ext);
  a("surface_y", s.surface_y);
  a("spring_a", s.spring_a);
  a("spring_b", s.spring_b);
  a("spring_xi", s.spring_xi);
  a("spring_wall", s.spring_wall);
}

template <class A>
void fields(A& a, mole::MoleState& s) {
  a("t", s.t);
  a("z_h", s.z_h);
  a("v_h", s.v_h);
  a("z_c", s.z_c);
  a("v_c", s.v_c);
  a("z_s", s.z_s);
  a("v_s", s.v_s);
  a("hammer_on_anvil", s.hammer_on_anvil);
  a("suppressor_on_stop", s.suppressor_on_stop);
  a("e_drive_ref", s.e_drive_ref);
  a("e_kin_ref", s.e_kin_ref);
  a("e_brake_ref", s.e_brake_ref);
  a("w_damper", s.w_damper);
  a("w_impact", s.w_impact);
  a("w_gravity", s.w_gravity);
  a("w_external", s.w_external);
  a("w_tether", s.w_tether);
  a("n_hammer_impacts", s.n_hammer_impacts);
  a("n_return_impacts", s.n_return_impacts);
}

template <class A>
void fields(A& a, Snapshot& s) {
  a("t", s.t);
  a("x", s.x);
  a("y", s.y);
  a("r", s.r);
  a("vx", s.vx);
  a("vy", s.vy);
  a("force", s.force);
  a("id", s.id);
  a("outline_x", s.outline_x);
  a("outline_y", s.outline_y);
  a("z", s.z);
  a("vz", s.vz);
  a("outline_z", s.outline_z);
}

template <class A>
void fields(A& a, ImpactResult& r) {
  a("name", r.name);
  a("angle_deg", r.angle_deg);
  a("tip_length", r.tip_length);
  a("surface_y", r.surface_y);
  a("touch_y", r.touch_y);
  a("release_gap", r.release_gap);
  a("slice_thickness", r.slice_thickness);
  a("slice_fraction", r.slice_fraction);
  a("mass", r.mass);
  a("peak_force", r.peak_force);
  a("impulse", r.impulse);
  a("initial_kinetic_energy", r.initial_kinetic_energy);
  a("final_kinetic_energy", r.final_kinetic_energy);
  a("t", r.t);
  a("depth", r.depth);
  a("velocity", r.velocity);
  a("force", r.force);
  a("tip_depth", r.tip_depth);
  a("probe_depth", r.probe_depth);
  a("probe_vy", r.probe_vy);
  a("final_depth", r.final_depth);
  a("max_depth", r.max_depth);
  a("stop_time", r.stop_time);
  a("stopped", r.stopped);
  a("passed_through", r.passed_through);
  a("settled", r.settled);
  a("settle_time", r.settle_time);
  a("incomplete", r.incomplete);
  a("steps", r.steps);
  a("wall_s", r.wall_s);
  a("particles", r.particles);
  a("bottom", r.bottom);
  a.list("snapshots", r.snapshots, [](auto& e, Snapshot& s) { fields(e, s); });
}

template <class A>
void fields(A& a, HammerResult& r) {
  a("name", r.name);
  a("angle_deg", r.angle_deg);
  a("initial_depth", r.initial_depth);
  a("final_depth", r.final_depth);
  a("mean_progress", r.mean_progress);
  a("slice_thickness", r.slice_thickness);
  a("slice_fraction", r.slice_fraction);
  a("particles", r.particles);
  a("steps", r.steps);
  a("wall_s", r.wall_s);
  a("incomplete", r.incomplete);
  a("settled", r.settled);
  a("settle_time", r.settle_time);
  // r.timing: wall times of this process, deliberately not archived (io/results.hpp PhaseTiming)
  a.list("snapshots", r.snapshots, [](auto& e, Snapshot& s) { fields(e, s); });
  a.table("strokes", r.strokes, [](auto& e, StrokeRecord& s) {
    e("index", s.index);
    e("depth", s.depth);
    e("progress", s.progress);
    e("recoil", s.recoil);
    e("v_peak", s.v_peak);
    e("duration", s.duration);
    e("at_rest", s.at_rest);
    e("released", s.released);
    e("d_kinetic", s.d_kinetic);
    e("d_brake", s.d_brake);
    e("damper", s.damper);
    e("impacts", s.impacts);
    e("work_gravity", s.work_gravity);
    e("work_bed", s.work_bed);
    e("work_bed_bedside", s.work_bed_bedside);
    e("closure", s.closure);
    e("closure_J", s.closure_J);
    e("max_overlap_fraction", s.max_overlap_fraction);
    e("work_tether_drag", s.work_tether_drag);
    e("work_scoop", s.work_scoop);
    e("lateral_offset", s.lateral_offset);
    e("scoop_load", s.scoop_load);
    e("peak_tip_force", s.peak_tip_force);
    e("peak_recoil_force", s.peak_recoil_force);
    e("rest_phase_start", s.rest_phase_start);
    e("end_mole_speed", s.end_mole_speed);
    e("end_grain_ke_ratio", s.end_grain_ke_ratio);
    e("work_rest_damping", s.work_rest_damping);
    e("wait_drift", s.wait_drift);
    e("second_blow_impulse", s.second_blow_impulse);
    e("hammer_blow_impulse", s.hammer_blow_impulse);
    e("window_shift", s.window_shift);
    e("window_settle", s.window_settle);
    e("window_added", s.window_added);
    e("particles", s.particles);
    e("repressed", s.repressed);
    e("repress_drift", s.repress_drift);
    e("repress_shift", s.repress_shift);
    e("scoop_load_start", s.scoop_load_start);
  });
  for (const auto& [name, v] : std::initializer_list<std::pair<const char*, std::vector<double>*>>{
           {"t", &r.t}, {"z_h", &r.z_h}, {"z_c", &r.z_c}, {"z_s", &r.z_s}, {"v_h", &r.v_h}, {"v_c", &r.v_c},
           {"v_s", &r.v_s}, {"a_h", &r.a_h}, {"a_c", &r.a_c}, {"a_s", &r.a_s}, {"f_bed", &r.f_bed},
           {"f_drive", &r.f_drive}, {"f_brake", &r.f_brake}, {"stroke", &r.stroke}})
    a(name, *v);
}

template <class A>
void fields(A& a, granular::RelaxReport& r) {
  a("converged", r.converged);
  a("time", r.time);
  a("kinetic_per_disc", r.kinetic_per_disc);
  a("threshold", r.threshold);
  a("steps", r.steps);
}

template <class A>
void fields(A& a, BedInfo& b) {
  a("cache_file", b.cache_file);
  a("bed_file", b.bed_file);
  a("from_cache", b.from_cache);
  a("relax_time", b.relax.time);
  a("relax_converged", b.relax.converged);
  a("relax_kinetic_per_disc", b.relax.kinetic_per_disc);
  a("relax_threshold", b.relax.threshold);
  a("relax_steps", b.relax.steps);
  a("build_wall_s", b.build_wall_s);
}

}  // namespace molesim::io
