#pragma once
// Cohesion effect: a constant attraction F_c between two discs (a liquid bridge or a weak cement),
// acting while they overlap and up to a gap g_c = range * min(r_i, r_j):
//   F_net = F_rep - F_c   (delta > -g_c),   F_rep = Eq. 3 (or the Hertz spring) >= 0 in contact,
// and 0 beyond g_c.  Eq. 4's Coulomb cap is mu * F_rep, the repulsive part only: the bond presses
// the contact, so the friction a bonded pair can carry is mu (F_net + F_c).  At rest a bonded pair
// sits at delta = F_c / k.  The work needed to break a bond from that rest state is
// F_c^2 / (2k) + F_c g_c (unloading is undamped under the paper's theta(v_n)).  Grain-grain only (no
// adhesion to walls or bodies).
// Hook: the effect branch (Fx) of the pair kernel (granular/forces.cpp); Effects::reach widens the
// neighbour list by range * r_max.  Energy: the attraction's potential is not in elastic_energy
// (docs/physics.md).  Scenario side: scenarios/effects/cohesion.cpp.
#include <cmath>

namespace molesim::granular {

struct CohesionEffect {
  bool enabled = false;
  double force = 0.0;  // N (scenario: bond_number * mean disc weight)
  double range = 0.05; // fraction of the smaller radius
};

// Attraction (N, >= 0) at surface separation `gap` (= -delta) between discs of smaller radius r_min.
inline double cohesion_force(const CohesionEffect& c, double gap, double r_min) {
  return gap <= c.range * r_min ? c.force : 0.0;
}

}  // namespace molesim::granular
