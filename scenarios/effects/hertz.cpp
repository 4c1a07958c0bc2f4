// hertz: the Hertzian normal spring of Eq. 3 (granular/effect_hertz.hpp).  Changes the bed's equilibrium.
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit hertz() {
  EffectUnit u;
  u.name = "hertz";
  u.keys = {
      effect_switch(u.name, "Hertzian normal law F = k d_ref (d/d_ref)^n instead of Hooke's k d (Eq. 3's spring), damping unchanged"),
      effect_param(u.name, "exponent", 1.5, 1.0, 2.5, "", "exponent n (1.5: Hertz; 1: Hooke, no effect)"),
      effect_param(u.name, "ref_overlap", 0.02, 1e-4, 0.5, "", "overlap d_ref (fraction of the smaller radius) at which the Hertz force equals Hooke's"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->effects.hertz.enabled = true;
    m.bed->effects.hertz.exponent = sc.f("effects.hertz.exponent");
    m.bed->effects.hertz.ref_overlap = sc.f("effects.hertz.ref_overlap");
  };
  u.changes_bed_equilibrium = always_changes_equilibrium;
  return u;
}

}  // namespace molesim::scenarios::effects
