#pragma once
// Single-impact runner (paper Sec. 3 and 4): a penetrator dropped into a relaxed bed, followed until
// it comes to rest.  Used by `molesim impact` and, once per tip, by `molesim tips`.
#include <functional>
#include <string>
#include <vector>

#include "granular/model.hpp"
#include "granular/simulation.hpp"
#include "granular/state.hpp"
#include "scenarios/h5.hpp"
#include "scenarios/progress.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

struct Snapshot {
  double t = 0.0;
  std::vector<double> x, y, r, vx, vy, force;  // per disc; force = |contact force| (N)
  std::vector<int> id;
  std::vector<double> outline_x, outline_y;    // penetrator outline, world frame (closed polygon)
};

struct ImpactResult {
  std::string name;          // tip name ("cone60", "ogive", "disc")
  double angle_deg = 0.0;    // NaN when not a cone
  double tip_length = 0.0;   // m (0 for discs)
  double surface_y = 0.0;    // m, local free surface at the impact point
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


class Slot;  // scenarios/checkpoint.hpp

// Run one impact of `body` into a copy of `bed` with the scenario's run/bed/material settings.
// A blow-up stops it at once: the samples and snapshots before it are kept, `incomplete` says why.
// With a checkpoint slot: continues from its state (or returns its stored result) and checkpoints
// when due.  A new member of ImpactResult must also go into io(ImpactResult) (checkpoint.cpp).
// bed_settled: the caller has already settled `bed` under the scenario's effects (settle_under_effects),
// e.g. once for many runs that share it; the runner then does not settle it again.
ImpactResult run_impact(const Scenario& sc, granular::BedState bed, const granular::Body& body,
                        bool with_probes, const Progress& progress = {}, Slot* ck = nullptr, bool bed_settled = false);

// HDF5: /<prefix>trajectory/{t,depth,velocity,force,tip_depth}, /<prefix>snapshots/<k>/..., attrs.
void write_impact(H5::Group& g, const ImpactResult& r);

// The bed and the outline of body `body` now (also used by the hammering runner).
Snapshot take_snapshot(const granular::Simulation& sim, std::size_t body);
// g/snapshots/<k>/{x,y,r,vx,vy,force,id,outline_x,outline_y}, attribute t (docs/hdf5.md).
void write_snapshots(H5::Group& g, const std::vector<Snapshot>& snaps);

}  // namespace molesim::scenarios
