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

namespace molesim::granular {
void remove_discs(BedState& s, const std::vector<bool>& drop) {
  const std::size_t n = s.n;
  std::vector<double> body(s.q.begin() + static_cast<std::ptrdiff_t>(6 * n), s.q.end());
  std::size_t k = 0;
  std::vector<double> q2;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < n; ++i)
    if (!drop[i]) keep.push_back(i);
  const std::size_t m = keep.size();
  q2.resize(6 * m + body.size());
  for (std::size_t blk = 0; blk < 6; ++blk)
    for (k = 0; k < m; ++k) q2[blk * m + k] = s.q[blk * n + keep[k]];
  std::copy(body.begin(), body.end(), q2.begin() + static_cast<std::ptrdiff_t>(6 * m));
  auto sel = [&](auto& v) {
    auto out = v;
    out.resize(m);
    for (std::size_t j = 0; j < m; ++j) out[j] = v[keep[j]];
    v.swap(out);
  };
  sel(s.r);
  sel(s.m);
  sel(s.inv_m);
  sel(s.inv_I);
  sel(s.wall_preload);
  sel(s.species);
  s.id.resize(m);
  for (std::size_t j = 0; j < m; ++j) s.id[j] = static_cast<std::uint32_t>(j);  // ids renumbered
  s.q.swap(q2);
  s.n = m;
}
}  // namespace molesim::granular
