#include "granular/bed_extend.hpp"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

#include "granular/contact_history.hpp"

namespace molesim::granular {

std::size_t extend_below(BedState& s, double wall_y, double L) {
  const std::size_t n = s.n;
  // the slab, in the order of the ids (so the images' ids keep every pair's orientation)
  std::vector<std::size_t> slab;
  for (std::size_t i = 0; i < n; ++i)
    if (s.y()[i] + s.r[i] <= wall_y + L) slab.push_back(i);
  std::sort(slab.begin(), slab.end(), [&](std::size_t a, std::size_t b) { return s.id[a] < s.id[b]; });
  const std::size_t m = slab.size(), n2 = n + m;
  const auto id0 = static_cast<std::uint32_t>(id_count(s));
  std::vector<std::uint32_t> image_of(id0, UINT32_MAX);  // original id -> image id
  for (std::size_t k = 0; k < m; ++k) image_of[s.id[slab[k]]] = id0 + static_cast<std::uint32_t>(k);

  // q: the six disc blocks grow from n to n2 (images after the originals), then the bodies, lifted
  std::vector<double> q2(6 * n2 + kBodyBlock * s.n_bodies);
  for (std::size_t blk = 0; blk < 6; ++blk) {
    std::copy_n(s.q.begin() + static_cast<std::ptrdiff_t>(blk * n), n, q2.begin() + static_cast<std::ptrdiff_t>(blk * n2));
    // the mirror y -> 2 y_b - y, then the lift: y' = 2 y_b + L - y; vy, theta, omega change sign
    const double sign = (blk == 0 || blk == 2) ? 1.0 : -1.0;
    for (std::size_t k = 0; k < m; ++k) q2[blk * n2 + n + k] = sign * s.q[blk * n + slab[k]];
  }
  for (std::size_t i = 0; i < n; ++i) q2[n2 + i] += L;
  for (std::size_t k = 0; k < m; ++k) q2[n2 + n + k] += 2.0 * wall_y + L;
  std::copy(s.q.begin() + static_cast<std::ptrdiff_t>(6 * n), s.q.end(), q2.begin() + static_cast<std::ptrdiff_t>(6 * n2));
  for (std::size_t b = 0; b < s.n_bodies; ++b) q2[6 * n2 + kBodyBlock * b + BY] += L;

  const auto grow = [&](auto& v) {
    v.resize(n2);
    for (std::size_t k = 0; k < m; ++k) v[n + k] = v[slab[k]];
  };
  grow(s.r);
  grow(s.m);
  grow(s.inv_m);
  grow(s.inv_I);
  grow(s.species);
  s.wall_preload.assign(n2, 0.0);
  s.id.resize(n2);
  for (std::size_t k = 0; k < m; ++k) s.id[n + k] = id0 + static_cast<std::uint32_t>(k);
  // the springs of pairs inside the slab, mirrored
  const std::size_t np = s.spring_xi.size();
  for (std::size_t c = 0; c < np; ++c) {
    const std::uint32_t a = s.spring_a[c], b = s.spring_b[c];
    if (a >= id0 || b >= id0 || image_of[a] == UINT32_MAX || image_of[b] == UINT32_MAX) continue;
    s.spring_a.push_back(image_of[a]);
    s.spring_b.push_back(image_of[b]);
    s.spring_xi.push_back(-s.spring_xi[c]);
  }
  s.spring_wall.clear();
  s.q.swap(q2);
  s.n = n2;
  s.surface_y += L;
  return m;
}

}  // namespace molesim::granular
