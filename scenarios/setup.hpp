#pragma once
// From a validated Scenario to the physics objects: no physics here, only translation (and the
// checks of a scenario that need no bed).
#include <string>

#include "coupling/mole_coupler.hpp"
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
// The penetrator of the [penetrator] section, with the effects on bodies (tether_drag, hull_friction).
granular::Body penetrator_body(const Scenario& sc);
granular::Body penetrator_shape(const Scenario& sc);  // the same with the [penetrator] keys only, no effect
// The mole's casing (coupling::make_casing_body) with the effects on bodies: hull_friction replaces
// geo's hull and tip friction; tether_drag sets its drag (3D), which the hammering run applies.
granular::Body casing_body(const Scenario& sc, const coupling::CasingGeometry& geo, double slice_mass);
// The three-mass mole of [mole] (3D values), with the effects on the mole (hammer_restitution).
mole::MoleParams mole_params(const Scenario& sc);
// Is an effect on that changes the bed's static equilibrium (its unit's changes_bed_equilibrium,
// scenarios/effects/)?  The runners then settle the cached bed under the effects (runs/bed.hpp,
// settle_under_effects).
bool settle_needed(const Scenario& sc);
// Height (body frame) of the penetrator's lowest point below its origin (> 0), and the reference
// point offset: depth is measured at the base (tips) or at the lowest point (discs).
double lowest_point_offset(const granular::Body& b);



// Checks that need no bed, done before the (possibly minutes long) bed build: run.dt against Eq. 9
// and the integrator's stability limit for the scenario's grains and penetrator, and the penetrator's
// shape.  InputError naming the key, value and allowed range.
void preflight(const Scenario& sc);


}  // namespace molesim::scenarios
