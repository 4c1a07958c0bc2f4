#pragma once
// The records a run produces, independent of any format: what an impact, a hammering run and the bed
// behind them leave.  Every format writes these (results_h5 for results.h5, codec for CBOR between MPI
// ranks, checkpoint for resumable runs, the app's summary.json); the runners (runs/) fill them.
#include <cstddef>
#include <string>
#include <vector>

#include "granular/deposition.hpp"

namespace molesim::io {

struct Snapshot {
  double t = 0.0;
  std::vector<double> x, y, r, vx, vy, force;  // per disc; force = |contact force| (N)
  std::vector<int> id;
  std::vector<double> outline_x, outline_y;    // penetrator outline, world frame (closed polygon)
  std::vector<double> z, vz, outline_z;        // 3D beds only (empty in 2D): per sphere, and the outline's plane
};

struct ImpactResult {
  std::string name;          // tip name ("cone60", "ogive", "disc")
  double angle_deg = 0.0;    // NaN when not a cone
  double tip_length = 0.0;   // m (0 for discs)
  double surface_y = 0.0;    // m, local free surface at the impact point (the depth zero)
  double touch_y = 0.0;      // m, height of the lowest point when the body first touches a grain (place_body)
  double release_gap = 0.0;  // m, height of the lowest point at release above touch_y (the fall before the touch)
  double slice_thickness = 0.0;  // m, b of the one 2D-slice mapping
  double slice_fraction = 1.0;   // f of the penetrator: 3D force, impulse or energy = slice value / f
  double mass = 0.0;             // kg, the slice body's mass
  double peak_force = 0.0;       // N (slice), largest step-averaged upward grain force on the penetrator
  double impulse = 0.0;          // N s (slice), time integral of the upward grain force over the run
  double initial_kinetic_energy = 0.0, final_kinetic_energy = 0.0;  // J (slice)
  // samples: t (s), depth of the reference point below the free surface (m, + down),
  // velocity (m/s, + down), force = upward grain force on the penetrator (N), tip_depth (m)
  std::vector<double> t, depth, velocity, force, tip_depth;
  std::vector<double> probe_depth;  // Fig. 7 probes: depth below the initial tip (m)
  std::vector<double> probe_vy;     // samples x probes, mean vertical velocity of the probe discs (m/s)
  double final_depth = 0.0, max_depth = 0.0, stop_time = 0.0;
  bool stopped = false;
  bool passed_through = false;  // the penetrator left through the bottom of the bed
  bool settled = false;         // the bed was relaxed again under equilibrium-changing effects
  double settle_time = 0.0;     // s simulated of that relaxation
  std::string incomplete;       // empty, or the blow-up that stopped the run (granular/health.hpp)
  long steps = 0;
  double wall_s = 0.0;
  std::size_t particles = 0;
  std::string bottom;
  std::vector<Snapshot> snapshots;
};

struct StrokeRecord {
  int index = 0;
  double depth = 0.0;      // m, tip depth below the initial free surface at the stroke's end
  double progress = 0.0;   // m, depth change over the stroke
  double recoil = 0.0;     // m, largest backward excursion of the casing during the stroke (>= 0)
  double v_peak = 0.0;     // m/s, largest forward casing velocity
  double duration = 0.0;   // s
  bool at_rest = false;    // ended by the rest criterion (not by stroke_max_time)
  // energy ledger (slice values, J): released = d_kinetic + d_brake + damper + impacts - W_g - W_ext
  double released = 0.0, d_kinetic = 0.0, d_brake = 0.0, damper = 0.0, impacts = 0.0;
  double work_gravity = 0.0, work_bed = 0.0;  // work_bed = work done BY the casing ON the bed (= -W_ext)
  double work_bed_bedside = 0.0;              // the same from the bed's own accumulator
  double closure = 0.0;                       // |E_rel - sum| / E_rel
  double closure_J = 0.0;                     // E_rel - sum (J, slice)
  double max_overlap_fraction = 0.0;          // largest grain overlap / radius near the casing at the end
  double work_tether_drag = 0.0;              // J (slice), work of the tether_drag effect on the casing (<= 0)
  double work_scoop = 0.0;                    // J (slice), work of the pinning scoop's friction on the casing (<= 0)
  double lateral_offset = 0.0;                // m, casing x at the stroke's end minus the hole's axis x (pinning)
  double scoop_load = 0.0;                    // N (slice), the scoop's load on the hull at the stroke's end (pinning)
  double peak_tip_force = 0.0;     // N (slice), largest step-averaged grain force resisting the casing (-z, backwards)
  double peak_recoil_force = 0.0;  // N (slice), largest backward push of the suppressor's brake spring + damper on the casing
  double rest_phase_start = -1.0;  // s into the stroke when the mechanism came to rest and the rest phase began (-1: never)
  // the rest criterion's two parts when the stroke ended: the mole's largest speed (casing, hammer and
  // suppressor relative to it, sideways; m/s, against hammer.rest_speed) and the grains' kinetic energy
  // over its threshold (hammer.rest_tolerance x mean(m) g mean(r) N; at rest: < 1)
  double end_mole_speed = 0.0, end_grain_ke_ratio = 0.0;
  double work_rest_damping = 0.0;  // J (slice), work of the rest phase's damping on the casing (<= 0)
  double wait_drift = 0.0;         // m, casing displacement during hammer.wait after the rest (+ = deeper)
  double second_blow_impulse = 0.0;  // N s (slice), impulse of the suppressor's first return impact on the casing
  double hammer_blow_impulse = 0.0;  // N s (slice), impulse of the first hammer-anvil impact on the casing
  // the moving window (hammer.window, granular/bed_extend.hpp) before this stroke: the bed added below
  // (m, 0 when it did not move), the discs added, and how far the grains under the tip settled while the
  // casing was held (m, + = down); the bed's disc count during the stroke
  double window_shift = 0.0, window_settle = 0.0;
  long window_added = 0, particles = 0;
  // the pinning arm re-pressed before this stroke (mole.lateral_load_repress), the casing's axial move
  // (m, + = deeper) and sideways move (m, + = into the wall) while the bed settled under it, and the
  // scoop's load when the stroke starts (N, slice)
  bool repressed = false;
  double repress_drift = 0.0, repress_shift = 0.0, scoop_load_start = 0.0;
};

// Where the wall time of a hammer run went, per phase of a stroke (docs/performance.md): "blow" from
// the stroke's start to the rest phase (the drive, the blows, the bed's response), "rest" the rest
// phase (hammer.rest_damping), "wait" the undamped wait (hammer.wait).  Per phase: the bed's stages
// (granular/forces.hpp StageTimes: neighbour list, pair contacts, walls + bodies, and the rest of the
// step = the Verlet passes and the health checks), the mole (CVODE) with the coupling's own work, and
// the runner's per-step bookkeeping (samples, rest checks).  Wall seconds of this process: not archived
// (a resumed run times its own part), not part of the results.
struct PhaseTiming {
  long steps = 0, rebuilds = 0;  // rebuilds: neighbour-list builds within the phase
  double total = 0.0, neighbour = 0.0, pairs = 0.0, walls_bodies = 0.0, integration = 0.0, mole = 0.0, runner = 0.0;
};
struct HammerTiming {
  PhaseTiming blow, rest, wait;
};

struct HammerResult {
  std::string name;
  double angle_deg = 0.0;  // NaN for the ogive
  double initial_depth = 0.0, final_depth = 0.0, mean_progress = 0.0;
  double slice_thickness = 0.0;  // m, b of the one 2D-slice mapping
  double slice_fraction = 0.0;   // f = 4 b / (pi D): 3D force or energy = slice value / f
  bool settled = false;      // the bed was relaxed again under equilibrium-changing effects
  double settle_time = 0.0;  // s simulated of that relaxation
  std::size_t particles = 0;
  long steps = 0;
  double wall_s = 0.0;
  std::vector<StrokeRecord> strokes;  // the completed strokes
  std::string incomplete;             // empty, or the blow-up that stopped the run (granular/health.hpp)
  // time series (sampled): t, positions (m, + down, relative to the start), velocities, casing
  // acceleration, bed force on the casing (N, slice, + down), stroke index
  // acceleration and internal forces of all three bodies: drive spring (+ pushes the hammer forward),
  // brake spring + damper (on the suppressor, + forward); accelerations exclude impact impulses and a
  // body merged with the casing (resting contact) moves with it
  std::vector<double> t, z_h, z_c, z_s, v_h, v_c, v_s, a_h, a_c, a_s, f_bed, f_drive, f_brake, stroke;
  std::vector<Snapshot> snapshots;  // the bed and casing after settling and every hammer.snapshot_every strokes
  HammerTiming timing;              // not archived (see PhaseTiming)
};

// A pinned run (mole.lateral_load > 0): some stroke's casing moved sideways or felt the scoop.  Unpinned,
// x is held exactly and both stay 0, so its results gain no pinning columns.
inline bool pinned(const HammerResult& r) {
  for (const auto& s : r.strokes)
    if (s.lateral_offset != 0.0 || s.scoop_load != 0.0) return true;
  return false;
}

// A run whose bed followed the mole (hammer.window): some stroke started after an extension.
inline bool windowed(const HammerResult& r) {
  for (const auto& s : r.strokes)
    if (s.window_shift != 0.0) return true;
  return false;
}

// Where a run's bed came from.
struct BedInfo {
  std::string cache_file;  // empty if not cached
  std::string bed_file;    // bed.file, when the bed was read from a file
  bool from_cache = false;
  granular::RelaxReport relax;
  double build_wall_s = 0.0;
};

}  // namespace molesim::io
