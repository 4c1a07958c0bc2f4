#pragma once
// From a validated Scenario to the physics objects (no physics here, only translation), and the
// HDF5 bed cache.
#include <string>

#include "granular/deposition.hpp"
#include "granular/model.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"
#include "mole/tip.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

granular::BedModel bed_model(const Scenario& sc);
granular::DepositionParams deposition_params(const Scenario& sc);
granular::Integrator integrator(const Scenario& sc);
int threads(const Scenario& sc);
mole::TipSpec tip_spec(const Scenario& sc);  // of [penetrator]
// A tip of the given shape/angle/width with the [penetrator] ogive parameters.
mole::TipSpec tip_spec(const Scenario& sc, const std::string& shape, double angle_deg, double base_width);
// The penetrator of the [penetrator] section.
granular::Body penetrator_body(const Scenario& sc);
// Height (body frame) of the penetrator's lowest point below its origin (> 0), and the reference
// point offset: depth is measured at the base (tips) or at the lowest point (discs).
double lowest_point_offset(const granular::Body& b);

struct BedInfo {
  std::string cache_file;  // empty if not cached
  bool from_cache = false;
  granular::RelaxReport relax;
  double build_wall_s = 0.0;
};

// Build (deposit + relax) or load the scenario's bed.  The cache key covers every bed, material and
// rotation parameter and the seed; directory: $MOLESIM_CACHE, else $XDG_CACHE_HOME/molesim, else
// ~/.cache/molesim.
granular::BedState make_bed(const Scenario& sc, BedInfo* info = nullptr, bool verbose = false);
std::string bed_cache_key(const Scenario& sc);

// Place a body with its lowest point `gap` above the highest disc under it, centred at x_frac*width,
// moving down at `speed`; returns the body index.  Also returns the local free surface (for depths).
std::size_t place_body(granular::BedState& s, const granular::BedModel& m, const granular::Body& b,
                       double x_frac, double gap, double speed, double* surface_y);

}  // namespace molesim::scenarios
