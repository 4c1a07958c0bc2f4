// rolling_resistance: a couple against the relative rolling of two touching discs
// (granular/effect_rolling_resistance.hpp).  Switches rotation on.  Changes the bed's equilibrium.
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit rolling_resistance() {
  EffectUnit u;
  u.name = "rolling_resistance";
  u.keys = {
      effect_switch(u.name, "rolling resistance: a torque -mu_r r_eff F_n opposing the relative rolling of two discs (a shape proxy); implies rotation"),
      effect_param(u.name, "mu_r", 0.1, 0.0, 1.0, "", "rolling friction coefficient mu_r"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->effects.rolling.enabled = true;
    m.bed->effects.rolling.mu_r = sc.f("effects.rolling_resistance.mu_r");
    m.bed->effects.rotation.enabled = true;  // rolling resistance acts on spins
  };
  u.changes_bed_equilibrium = always_changes_equilibrium;
  return u;
}

}  // namespace molesim::scenarios::effects
