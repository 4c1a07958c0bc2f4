#pragma once
// Single-impact runner (paper Sec. 3 and 4): a penetrator dropped into a relaxed bed, followed until
// it comes to rest.  Used by `molesim impact` and, once per tip, by `molesim tips`.
#include <functional>
#include <string>
#include <vector>

#include "coupling/bed.hpp"
#include "granular/model.hpp"
#include "granular/simulation.hpp"
#include "granular/state.hpp"
#include "io/results.hpp"
#include "runs/progress.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::io {
class Slot;  // io/checkpoint.hpp
}  // namespace molesim::io

namespace molesim::runs {




// Run one impact of `body` into a copy of `bed` with the scenario's run/bed/material settings.
// A blow-up stops it at once: the samples and snapshots before it are kept, `incomplete` says why.
// With a checkpoint slot: continues from its state (or returns its stored result) and checkpoints
// when due.  A new member of io::ImpactResult goes into its field list (io/fields.hpp).
// bed_settled: the caller has already settled `bed` under the scenario's effects (settle_under_effects),
// e.g. once for many runs that share it; the runner then does not settle it again.
io::ImpactResult run_impact(const scenarios::Scenario& sc, granular::BedState bed, const granular::Body& body,
                        bool with_probes, const Progress& progress = {}, io::Slot* ck = nullptr, bool bed_settled = false);


// The bed and the outline of body `body` now (also used by the hammering runner).
io::Snapshot take_snapshot(const coupling::Bed& bed, std::size_t body);

}  // namespace molesim::runs
