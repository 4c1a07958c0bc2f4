// tether_drag: a smoothed constant-magnitude drag on the penetrator or the mole's casing
// (granular/effect_tether_drag.hpp).  Sets granular::Body::drag_force / drag_vreg (3D values): the
// Simulation applies it to a free or vertical body; for the casing, whose motion the mole prescribes,
// the hammering run applies it in the coupled step (runs/hammer.cpp, scaled by the slice factor).
#include "scenarios/effects/unit.hpp"

namespace molesim::scenarios::effects {

EffectUnit tether_drag() {
  EffectUnit u;
  u.name = "tether_drag";
  u.keys = {
      effect_switch(u.name, "tether drag: a force of constant magnitude opposing the penetrator's (casing's) motion, smoothed near rest"),
      effect_param(u.name, "force", 0.5, 0.0, 1e3, "N", "drag magnitude (3D value; the mole's share is scaled by the slice factor)"),
      effect_param(u.name, "v_reg", 1e-3, 1e-6, 1.0, "m/s", "smoothing speed: drag = force * tanh(v / v_reg)"),
  };
  u.apply = [](const Scenario& sc, const Models& m) {
    if (!m.body) return;
    m.body->drag_force = sc.f("effects.tether_drag.force");
    m.body->drag_vreg = sc.f("effects.tether_drag.v_reg");
  };
  return u;
}

}  // namespace molesim::scenarios::effects
