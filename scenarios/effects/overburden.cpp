// overburden: a line load on the free surface (granular/effect_overburden.hpp).  Changes the bed's
// equilibrium.
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit overburden() {
  EffectUnit u;
  u.name = "overburden";
  u.keys = {
      effect_switch(u.name, "a lithostatic surcharge on the free surface: each surface disc carries its share of a line load"),
      effect_param(u.name, "load", 3.0, 0.0, 1e4, "N/m", "surcharge per unit width of the free surface (the weight of ~2 cm of this sand is ~3 N/m)"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->effects.overburden.enabled = true;
    m.bed->effects.overburden.load = sc.f("effects.overburden.load");
  };
  u.changes_bed_equilibrium = always_changes_equilibrium;
  return u;
}

}  // namespace molesim::scenarios::effects
