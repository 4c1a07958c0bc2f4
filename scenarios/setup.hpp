#pragma once
// From a validated Scenario to the physics objects (no physics here, only translation), and the
// HDF5 bed cache.
#include <string>

#include "granular/deposition.hpp"
#include "granular/model.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"
#include "mole/three_mass.hpp"
#include "mole/tip.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

// with_effects = false: the model of the cached bed (no candidate effect but rotation).
granular::BedModel bed_model(const Scenario& sc, bool with_effects = true);
double mean_disc_mass(const Scenario& sc);  // kg, number-weighted over the two species
granular::DepositionParams deposition_params(const Scenario& sc);
granular::Integrator integrator(const Scenario& sc);
int threads(const Scenario& sc);
// Studies of independent runs (run.concurrent_runs): how many run side by side in this process
// (1 when off or when there is a single run), and the scenario of one such run (run.threads = 1 when
// on: each run on one thread, whatever the number of cores, so its result does not depend on it).
// Why side by side: two runs on one thread each keep both cores busy with no synchronisation; one
// run on two threads waits at every step's barriers (docs/performance.md).
int concurrent_workers(const Scenario& sc, std::size_t runs);
Scenario study_run(const Scenario& sc);
// The thread count run.threads = 0 stands for (a resumed run keeps its original count).
void set_default_threads(int n);
mole::TipSpec tip_spec(const Scenario& sc);  // of [penetrator]
// A tip of the given shape/angle/width with the [penetrator] ogive parameters.
mole::TipSpec tip_spec(const Scenario& sc, const std::string& shape, double angle_deg, double base_width);
// The penetrator of the [penetrator] section (with the tether_drag and hull_friction effects).
granular::Body penetrator_body(const Scenario& sc);
granular::Body penetrator_shape(const Scenario& sc);  // the same without tether drag
// Grain-body friction: effects.hull_friction.mu when that effect is on, else the key's value.
double grain_body_mu(const Scenario& sc, const std::string& key);
// The three-mass mole of [mole] (3D values), with the hammer_restitution effect.
mole::MoleParams mole_params(const Scenario& sc);
// Effects that change the bed's static equilibrium (rolling_resistance, hertz, cohesion, overburden,
// reflecting_bottom with k_factor != 1): relax the (cached, effect-free) bed again under them, with
// the bed.relax_* criterion (granular::relax, standard wall, bounded by bed.relax_max_time), before
// any body is placed.  Returns false (bed untouched) when no such effect is on.
bool settle_needed(const Scenario& sc);
bool settle_under_effects(const Scenario& sc, granular::BedState& bed, granular::RelaxReport* report = nullptr);
// Height (body frame) of the penetrator's lowest point below its origin (> 0), and the reference
// point offset: depth is measured at the base (tips) or at the lowest point (discs).
double lowest_point_offset(const granular::Body& b);

struct BedInfo {
  std::string cache_file;  // empty if not cached
  std::string bed_file;    // bed.file, when the bed was read from a file
  bool from_cache = false;
  granular::RelaxReport relax;
  double build_wall_s = 0.0;
};

// Read the scenario's bed.file (when set), else build (deposit + relax) or load the scenario's bed.  The cache key covers every bed, material and
// rotation parameter and the seed; directory: $MOLESIM_CACHE, else $XDG_CACHE_HOME/molesim, else
// ~/.cache/molesim.
granular::BedState make_bed(const Scenario& sc, BedInfo* info = nullptr, bool verbose = false);
std::string bed_cache_key(const Scenario& sc);

// Checks that need no bed, done before the (possibly minutes long) bed build: run.dt against Eq. 9
// and the integrator's stability limit for the scenario's grains and penetrator, and the penetrator's
// shape.  InputError naming the key, value and allowed range.
void preflight(const Scenario& sc);

// Place a body with its lowest point `gap` above the highest disc under it (from_surface = false, the
// paper's placement) or `gap` above the local mean free surface (from_surface = true, a lab's release
// height; lifted to 10 um above the highest disc under it if that one reaches higher), centred at
// x_frac*width, moving down at `speed`; returns the body index.  Also returns the local free surface
// (depths are measured from it).
std::size_t place_body(granular::BedState& s, const granular::BedModel& m, const granular::Body& b,
                       double x_frac, double gap, double speed, double* surface_y, bool from_surface = false);

}  // namespace molesim::scenarios
