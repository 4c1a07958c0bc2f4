#pragma once
// The bed a run starts from: read from bed.file, loaded from the cache, or built (deposition +
// relaxation) and cached; settled under the effects that change its equilibrium; a body placed in it.
#include <cstddef>
#include <string>

#include "granular/deposition.hpp"
#include "granular/model.hpp"
#include "granular/state.hpp"
#include "io/results.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::runs {

// Read the scenario's bed.file (when set), else build (deposit + relax) or load the scenario's bed.  The cache key covers every bed, material and
// rotation parameter and the seed; directory: $MOLESIM_CACHE, else $XDG_CACHE_HOME/molesim, else
// ~/.cache/molesim.
granular::BedState make_bed(const scenarios::Scenario& sc, io::BedInfo* info = nullptr, bool verbose = false);
std::string bed_cache_key(const scenarios::Scenario& sc);

// Relax the (cached, effect-free) bed again under the effects that change its static equilibrium
// (settle_needed, scenarios/setup.hpp), with the bed.relax_* criterion (granular::relax, standard
// wall, bounded by bed.relax_max_time), before any body is placed.  Returns false (bed untouched)
// when no such effect is on.
bool settle_under_effects(const scenarios::Scenario& sc, granular::BedState& bed, granular::RelaxReport* report = nullptr);

// Place a body with its lowest point `gap` above the highest disc under it (from_surface = false, the
// paper's placement) or `gap` above the local mean free surface (from_surface = true, a lab's release
// height; lifted to 10 um above the highest disc under it if that one reaches higher), centred at
// x_frac*width, moving down at `speed`; returns the body index.  Also returns the local free surface
// (depths are measured from it).
std::size_t place_body(granular::BedState& s, const granular::BedModel& m, const granular::Body& b,
                       double x_frac, double gap, double speed, double* surface_y, bool from_surface = false);

}  // namespace molesim::runs
