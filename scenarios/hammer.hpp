#pragma once
// Hammering runner: the three-mass mole coupled to the bed (coupling/mole_coupler.hpp), N strokes.
#include <string>
#include <vector>

#include "granular/state.hpp"
#include "mole/tip.hpp"
#include "scenarios/h5.hpp"
#include "scenarios/impact.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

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
};

struct HammerResult {
  std::string name;
  double angle_deg = 0.0;  // NaN for the ogive
  double initial_depth = 0.0, final_depth = 0.0, mean_progress = 0.0;
  double slice_fraction = 0.0;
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
};

// The bed for the mole (same cache as the impact beds).  A blow-up stops the run at once: the strokes
// completed before it and the series up to it are kept, `incomplete` says why.
// With a checkpoint slot: continues from its state (or returns its stored result); checkpoints at
// stroke boundaries when due (there CVODE restarts anyway, so the mole's state is the MoleState).
// bed_settled: as for run_impact (the bed is already settled under the scenario's effects).
HammerResult run_hammer(const Scenario& sc, granular::BedState bed, const mole::TipSpec& tip,
                        const Progress& progress = {}, Slot* ck = nullptr, bool bed_settled = false);
mole::TipSpec mole_tip(const Scenario& sc);
void write_hammer(H5::Group& g, const HammerResult& r);

}  // namespace molesim::scenarios
