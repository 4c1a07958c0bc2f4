#include "granular/state.hpp"

#include <algorithm>
#include <cmath>

namespace molesim::granular {

void BedState::resize(std::size_t n_discs, std::size_t bodies) {
  n = n_discs;
  n_bodies = bodies;
  q.assign(6 * n + kBodyBlock * n_bodies, 0.0);
  r.assign(n, 0.0);
  m.assign(n, 0.0);
  inv_m.assign(n, 0.0);
  inv_I.assign(n, 0.0);
  wall_preload.assign(n, 0.0);
  id.resize(n);
  for (std::size_t i = 0; i < n; ++i) id[i] = static_cast<std::uint32_t>(i);
  species.assign(n, 0);
  body_force_ext.assign(n_bodies, Vec2{});
}

std::size_t BedState::add_body() {
  q.insert(q.end(), kBodyBlock, 0.0);
  body_force_ext.push_back(Vec2{});
  return n_bodies++;
}

void BedState::clear_bodies() {
  q.resize(6 * n);
  body_force_ext.clear();
  n_bodies = 0;
}

void set_disc(BedState& s, std::size_t i, const Species& sp, std::uint8_t species_index,
              double inertia_factor) {
  s.r[i] = sp.radius;
  s.m[i] = sp.mass;
  s.inv_m[i] = 1.0 / sp.mass;
  s.inv_I[i] = 1.0 / (inertia_factor * sp.mass * sp.radius * sp.radius);
  s.species[i] = species_index;
}

double Body::bounding_radius() const {
  if (vertices.empty()) return circle_radius;
  double r2 = 0.0;
  for (const auto& v : vertices) r2 = std::max(r2, v.x * v.x + v.y * v.y);
  return std::sqrt(r2);
}

}  // namespace molesim::granular
