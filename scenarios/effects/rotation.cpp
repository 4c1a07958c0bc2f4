// rotation: Eq. 8 with omega x r in Eq. 2 (granular/effect_rotation.hpp).  Part of the cached bed (its
// model and key): the bed is relaxed with it, so it needs no settling of its own.
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit rotation() {
  EffectUnit u;
  u.name = "rotation";
  u.keys = {
      effect_switch(u.name, "Eq. 8 rotation with omega x r in Eq. 2 (off in the paper)"),
      effect_param(u.name, "inertia_factor", 0.5, 0.01, 1.0, "", "disc moment of inertia I = factor * m r^2 (0.5: uniform disc)"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->effects.rotation.enabled = true;
    m.bed->effects.rotation.inertia_factor = sc.f("effects.rotation.inertia_factor");
  };
  u.in_cached_bed = true;
  return u;
}

}  // namespace molesim::scenarios::effects
