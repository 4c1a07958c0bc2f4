// hull_friction: the grain-penetrator friction coefficient.  No kernel hook of its own: it sets the
// plain law's body friction (granular::Body::edge_mu / circle_mu) of the penetrator (replacing
// penetrator.mu) or of the mole's casing (replacing mole.hull_mu and mole.tip_mu).
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit hull_friction() {
  EffectUnit u;
  u.name = "hull_friction";
  u.keys = {
      effect_switch(u.name, "grain-penetrator friction different from grain-grain: replaces penetrator.mu, mole.hull_mu and mole.tip_mu"),
      effect_param(u.name, "mu", 0.2, 0.0, 5.0, "", "grain-penetrator (skin) friction coefficient"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.body) return;
    const double mu = sc.f("effects.hull_friction.mu");
    m.body->edge_mu.assign(m.body->edge_mu.size(), mu);
    if (m.body->circle_radius > 0.0) m.body->circle_mu = mu;
  };
  return u;
}

}  // namespace molesim::scenarios::effects
