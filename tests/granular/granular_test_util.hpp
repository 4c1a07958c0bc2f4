#pragma once
// Small builders shared by the granular tests: hand-placed discs in a BedState, lookup of a disc by
// its original index (Simulation re-orders discs by cell at rebuilds, BedState::id keeps the original).
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "granular/model.hpp"
#include "granular/simulation.hpp"
#include "granular/state.hpp"

namespace molesim::granular::testutil {

// The paper's bidisperse sand (Sec. 3.2): R1 = 0.6 mm, M1 = 0.022 g; R2 = 0.9 mm, M2 = 0.05 g.
inline const Species kSmall{0.6e-3, 0.022e-3};
inline const Species kLarge{0.9e-3, 0.05e-3};

struct DiscInit {
  Species sp;
  double x = 0.0, y = 0.0, vx = 0.0, vy = 0.0;
};

inline BedState make_state(const std::vector<DiscInit>& d) {
  BedState s;
  s.resize(d.size(), 0);
  for (std::size_t i = 0; i < d.size(); ++i) {
    set_disc(s, i, d[i].sp, d[i].sp.radius == kLarge.radius ? 1 : 0, 0.5);
    s.x()[i] = d[i].x;
    s.y()[i] = d[i].y;
    s.vx()[i] = d[i].vx;
    s.vy()[i] = d[i].vy;
  }
  return s;
}

// Current index of the disc that was number `orig` when the state was built.
inline std::size_t idx(const BedState& s, std::uint32_t orig) {
  for (std::size_t i = 0; i < s.n; ++i)
    if (s.id[i] == orig) return i;
  throw std::logic_error("disc id not found");
}

// A model with no gravity, a wide periodic box and the wall far below (the "free space" of the
// analytic collision tests): discs live at y ~ 1 m, the wall at y = 0.
inline BedModel free_space_model() {
  BedModel m;
  m.width = 0.1;
  m.gravity = 0.0;
  m.bottom.kind = BottomKind::Standard;
  m.bottom.y = 0.0;
  return m;
}

}  // namespace molesim::granular::testutil
