#pragma once
// Hammering runner: the three-mass mole coupled to the bed (coupling/mole_coupler.hpp), N strokes.
#include <string>
#include <vector>

#include "granular/state.hpp"
#include "mole/tip.hpp"
#include "io/results.hpp"
#include "runs/impact.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::runs {


// The bed for the mole (same cache as the impact beds).  A blow-up stops the run at once: the strokes
// completed before it and the series up to it are kept, `incomplete` says why.
// With a checkpoint slot: continues from its state (or returns its stored result); checkpoints at
// stroke boundaries when due (there CVODE restarts anyway, so the mole's state is the MoleState).
// bed_settled: as for run_impact (the bed is already settled under the scenario's effects).
io::HammerResult run_hammer(const scenarios::Scenario& sc, granular::BedState bed, const mole::TipSpec& tip,
                        const Progress& progress = {}, io::Slot* ck = nullptr, bool bed_settled = false);

}  // namespace molesim::runs
