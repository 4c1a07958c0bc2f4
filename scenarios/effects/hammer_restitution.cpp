// hammer_restitution: extra internal loss at the hammer-anvil impact (mole/effect_hammer_restitution.hpp).
// Mole only.
#include "mole/effect_hammer_restitution.hpp"
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit hammer_restitution() {
  EffectUnit u;
  u.name = "hammer_restitution";
  u.keys = {
      effect_switch(u.name, "extra internal loss at the hammer-anvil impact (mole only)"),
      effect_param(u.name, "loss", 0.5, 0.0, 1.0, "", "fraction of the restitution lost: e = (1 - loss) * mole.e_hammer"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.mole) return;
    m.mole->e_hammer = mole::hammer_restitution(m.mole->e_hammer, sc.f("effects.hammer_restitution.loss"));
  };
  u.acts_on_impact = false;
  return u;
}

}  // namespace molesim::scenarios::effects
