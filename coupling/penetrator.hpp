#pragma once
// Bridge from the mole's geometry (mole/tip.hpp) to a rigid body of the bed (granular/model.hpp).
// Lives in coupling/ because granular/ and mole/ know nothing of each other.
#include "granular/model.hpp"
#include "mole/tip.hpp"

namespace molesim::coupling {

// A tip (cone or ogive) with a straight body of `body_height` above its base; the body frame origin
// is the base centre (the depth reference point of the paper's Figs. 10-11).
granular::Body make_tip_body(const mole::TipSpec& tip, double body_height, double mass, double mu,
                             double k_factor, granular::BodyMotion motion);
// A disc projectile or a ball in the 2D bed (its centre is the body origin).
granular::Body make_disc_body(double radius, double mass, double mu, double k_factor,
                              granular::BodyMotion motion);

}  // namespace molesim::coupling
