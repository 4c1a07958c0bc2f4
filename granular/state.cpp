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
  // ids renumbered (j for the j-th disc kept); the id-keyed springs follow, those of removed discs go
  std::uint32_t id_end = 0;
  for (const std::uint32_t v : s.id) id_end = std::max(id_end, v + 1);
  std::vector<std::uint32_t> new_id(id_end, UINT32_MAX);
  for (std::size_t j = 0; j < m; ++j) new_id[s.id[keep[j]]] = static_cast<std::uint32_t>(j);
  std::vector<std::uint32_t> sa, sb;
  std::vector<double> sx;
  for (std::size_t c = 0; c < s.spring_xi.size(); ++c) {
    const std::uint32_t a = s.spring_a[c] < id_end ? new_id[s.spring_a[c]] : UINT32_MAX;
    const std::uint32_t b = s.spring_b[c] < id_end ? new_id[s.spring_b[c]] : UINT32_MAX;
    if (a == UINT32_MAX || b == UINT32_MAX) continue;
    sa.push_back(std::min(a, b));
    sb.push_back(std::max(a, b));
    sx.push_back(s.spring_xi[c]);
  }
  s.spring_a.swap(sa);
  s.spring_b.swap(sb);
  s.spring_xi.swap(sx);
  if (!s.spring_wall.empty()) {
    std::vector<double> wall(m, 0.0);
    for (std::size_t j = 0; j < m; ++j)
      if (s.id[keep[j]] < s.spring_wall.size()) wall[j] = s.spring_wall[s.id[keep[j]]];
    s.spring_wall.swap(wall);
  }
  s.id.resize(m);
  for (std::size_t j = 0; j < m; ++j) s.id[j] = static_cast<std::uint32_t>(j);
  s.q.swap(q2);
  s.n = m;
}
}  // namespace molesim::granular
