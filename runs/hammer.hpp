#pragma once
// Hammering runner: the three-mass mole coupled to the bed (coupling/mole_coupler.hpp), N strokes.
#include <string>
#include <vector>

#include "granular/model.hpp"
#include "granular/state.hpp"
#include "mole/tip.hpp"
#include "io/results.hpp"
#include "runs/impact.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::runs {

// Insertion (docs/coupling.md): which discs to remove to make room for the casing with its tip base at
// (x0, y_base), casing upright (its frame: y < 0 is the tip).  A disc whose centre lies in the tip
// region (y < y_base) goes if it overlaps the casing (the remaining ones touch the tip); a disc beside
// the hull (y >= y_base) goes if it comes within `clearance` of it: the hole is wider than the mole
// along the hull only, and the tip rests on the soil from the start.  clearance_minus_x < 0: the same
// clearance on both sides; else the gap beside the hull on the -x side (discs whose centre is at
// x < x0), `clearance` then being the +x side's (a pinned mole inserted against the +x wall).
std::vector<bool> casing_cut(const granular::BedState& bed, const granular::Body& casing, double width, double x0,
                             double y_base, double clearance, double clearance_minus_x = -1.0);

// The bed for the mole (same cache as the impact beds).  A blow-up stops the run at once: the strokes
// completed before it and the series up to it are kept, `incomplete` says why.
// With a checkpoint slot: continues from its state (or returns its stored result); checkpoints at
// stroke boundaries when due (there CVODE restarts anyway, so the mole's state is the MoleState).
// bed_settled: as for run_impact (the bed is already settled under the scenario's effects).
io::HammerResult run_hammer(const scenarios::Scenario& sc, granular::BedState bed, const mole::TipSpec& tip,
                        const Progress& progress = {}, io::Slot* ck = nullptr, bool bed_settled = false);

}  // namespace molesim::runs
