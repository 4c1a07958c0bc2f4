// reflecting_bottom: the standard Eq. 3/4 wall at the bottom instead of the absorbing one of Eq. 10.
// No kernel hook of its own: it sets the plain law's wall (granular::BottomWall::kind, k_factor).
// Changes the bed's equilibrium unless k_factor = 1 (the cached bed is relaxed on that very wall).
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit reflecting_bottom() {
  EffectUnit u;
  u.name = "reflecting_bottom";
  u.keys = {
      effect_switch(u.name, "the standard Eq. 3/4 wall at the bottom instead of the absorbing one of Eq. 10"),
      effect_param(u.name, "k_factor", 1.0, 0.01, 100.0, "", "wall stiffness / grain k"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->bottom.kind = granular::BottomKind::Standard;
    m.bed->bottom.k_factor = sc.f("effects.reflecting_bottom.k_factor");
  };
  u.changes_bed_equilibrium = [](const Scenario& sc) { return sc.f("effects.reflecting_bottom.k_factor") != 1.0; };
  return u;
}

}  // namespace molesim::scenarios::effects
