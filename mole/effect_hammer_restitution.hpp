#pragma once
// Hammer-restitution effect: an extra internal loss at the hammer-anvil impact of the three-mass
// model (mole/three_mass.hpp, MoleParams::e_hammer), e = (1 - loss) e_hammer.  No energy term of its
// own: the extra kinetic energy lost is booked in D_imp (impact dissipation) of the energy ledger.
// Scenario side: scenarios/effects/hammer_restitution.cpp.
namespace molesim::mole {

inline double hammer_restitution(double e_hammer, double loss) { return e_hammer * (1.0 - loss); }

}  // namespace molesim::mole
