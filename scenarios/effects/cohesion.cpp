// cohesion: a constant attraction between touching (and nearly touching) discs
// (granular/effect_cohesion.hpp).  Changes the bed's equilibrium.
#include "scenarios/effects/unit.hpp"
#include "scenarios/setup.hpp"

namespace molesim::scenarios::effects {

EffectUnit cohesion() {
  EffectUnit u;
  u.name = "cohesion";
  u.keys = {
      effect_switch(u.name, "cohesion: a constant attraction between touching discs (and up to a small gap), as a liquid bridge or cement"),
      effect_param(u.name, "bond_number", 10.0, 0.0, 1000.0, "", "attraction force / weight of a mean disc (Bond number)"),
      effect_param(u.name, "range", 0.05, 0.0, 0.5, "", "the attraction acts up to this gap (fraction of the smaller radius)"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.bed) return;
    m.bed->effects.cohesion.enabled = true;
    // Bond number Bo = F_c / (mean disc weight); mean over the species by number fraction
    m.bed->effects.cohesion.force = sc.f("effects.cohesion.bond_number") * mean_disc_mass(sc) * m.bed->gravity;
    m.bed->effects.cohesion.range = sc.f("effects.cohesion.range");
  };
  u.changes_bed_equilibrium = always_changes_equilibrium;
  return u;
}

}  // namespace molesim::scenarios::effects
