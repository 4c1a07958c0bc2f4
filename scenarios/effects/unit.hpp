#pragma once
// The scenario side of one candidate effect (LAMMPS-style units selected by name): its keys under
// [effects.<name>], the translation of those keys into the parameters of its physics unit
// (granular/effect_<name>.hpp, mole/effect_<name>.hpp, or the plain law's own parameters), and
// whether it changes the bed's static equilibrium.  One file per effect (scenarios/effects/<name>.cpp),
// one registry (registry.cpp) that the schema, the catalogue (`molesim effects`), settle_needed()
// and the translation to models (scenarios/setup.cpp) all read.  docs/physics.md, "Effects".
#include <string>
#include <vector>

#include "granular/model.hpp"
#include "mole/three_mass.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

// The models an effect may change; a translation sets the one it builds, the others stay null.
struct Models {
  granular::BedModel* bed = nullptr;   // bed_model()
  granular::Body* body = nullptr;      // the penetrator (penetrator_body) or the mole's casing (casing_body)
  mole::MoleParams* mole = nullptr;    // mole_params() (3D values)
};

struct EffectUnit {
  std::string name;           // exactly the [effects.<name>] table
  std::vector<KeySpec> keys;  // effects.<name>.enabled first (its doc is the description), then the
                              // parameters, the main strength first (the diagnosis fits it)
  // Keys -> the unit's parameters, into whichever of `m` is set; called only when the effect is enabled.
  void (*apply)(const Scenario& sc, const Models& m) = nullptr;
  // When enabled: does it change the bed's static equilibrium (the runners then settle the cached,
  // effect-free bed under it)?  nullptr: never.
  bool (*changes_bed_equilibrium)(const Scenario& sc) = nullptr;
  bool acts_on_impact = true;   // changes a single-impact run
  bool acts_on_hammer = true;   // changes a hammering run
  bool in_cached_bed = false;   // part of the cached bed's model and key (rotation only)
};

// The registry, in the order of the schema and of `molesim effects`.
const std::vector<EffectUnit>& effect_units();

// Apply every enabled effect to the models set in `m` (registry order); cached_bed_only: only those
// in the cached bed (the model the cached bed is relaxed with).
void apply_effects(const Scenario& sc, const Models& m, bool cached_bed_only = false);

// Helpers for the units' key declarations.
inline KeySpec effect_switch(const std::string& effect, std::string doc) {
  return {"effects." + effect + ".enabled", KType::Bool, false, 0, 1, {}, "", std::move(doc)};
}
inline KeySpec effect_param(const std::string& effect, const std::string& param, double def, double lo, double hi,
                            std::string unit, std::string doc) {
  return {"effects." + effect + "." + param, KType::Float, def, lo, hi, {}, std::move(unit), std::move(doc)};
}
inline bool always_changes_equilibrium(const Scenario&) { return true; }

}  // namespace molesim::scenarios
