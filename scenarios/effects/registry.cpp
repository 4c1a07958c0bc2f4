// The one list of candidate effects.  Adding an effect: its unit file scenarios/effects/<name>.cpp
// (defining effects::<name>()), its line below, its test (docs/physics.md, "Effects").
#include "scenarios/effects/unit.hpp"

#define MOLESIM_EFFECTS(X) \
  X(rotation)              \
  X(rolling_resistance)    \
  X(hertz)                 \
  X(cohesion)              \
  X(hull_friction)         \
  X(overburden)            \
  X(tether_drag)           \
  X(reflecting_bottom)     \
  X(hammer_restitution)

namespace molesim::scenarios {

namespace effects {
#define MOLESIM_DECLARE(name) EffectUnit name();
MOLESIM_EFFECTS(MOLESIM_DECLARE)
#undef MOLESIM_DECLARE
}  // namespace effects

const std::vector<EffectUnit>& effect_units() {
#define MOLESIM_ENTRY(name) effects::name(),
  static const std::vector<EffectUnit> r = {MOLESIM_EFFECTS(MOLESIM_ENTRY)};
#undef MOLESIM_ENTRY
  return r;
}

void apply_effects(const Scenario& sc, const Models& m, bool cached_bed_only) {
  for (const auto& u : effect_units()) {
    if (cached_bed_only && !u.in_cached_bed) continue;
    if (sc.b(u.keys.front().key)) u.apply(sc, m);
  }
}

}  // namespace molesim::scenarios
