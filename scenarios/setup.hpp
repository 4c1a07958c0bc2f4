#pragma once
// From a validated Scenario to the physics objects: no physics here, only translation (and the
// checks of a scenario that need no bed).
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
// reflecting_bottom with k_factor != 1): the runners settle the cached bed under them
// (runs/bed.hpp, settle_under_effects).
bool settle_needed(const Scenario& sc);
// Height (body frame) of the penetrator's lowest point below its origin (> 0), and the reference
// point offset: depth is measured at the base (tips) or at the lowest point (discs).
double lowest_point_offset(const granular::Body& b);



// Checks that need no bed, done before the (possibly minutes long) bed build: run.dt against Eq. 9
// and the integrator's stability limit for the scenario's grains and penetrator, and the penetrator's
// shape.  InputError naming the key, value and allowed range.
void preflight(const Scenario& sc);


}  // namespace molesim::scenarios
