#include "granular/contact_history.hpp"

#include <algorithm>

namespace molesim::granular {

std::size_t id_count(const BedState& s) {
  std::uint32_t end = 0;
  for (const std::uint32_t v : s.id) end = std::max(end, v + 1);
  return end;
}

void carry_pair_springs(const SpringTable& src, const std::vector<std::uint32_t>& src_of,
                        const NeighborList& nl, std::vector<double>& xi, int threads) {
  const std::size_t n = nl.start.empty() ? 0 : nl.start.size() - 1;
  xi.assign(nl.j.size(), 0.0);
  const std::size_t ns = src.start.empty() ? 0 : src.start.size() - 1;
  if (ns == 0 || src.xi.size() != src.partner.size() || src_of.size() < n) return;
  // the spring of (a, b) in src: a's entries are scanned for b (a few, in 2D at most ~8)
  const auto find = [&](std::uint32_t a, std::uint32_t b, double& out) {
    if (a >= ns) return false;
    for (std::uint32_t k = src.start[a]; k < src.start[a + 1]; ++k)
      if (src.partner[k] == b) {
        out = src.xi[k];
        return true;
      }
    return false;
  };
#pragma omp parallel for num_threads(std::max(1, threads)) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t a = src_of[i];
    if (a == UINT32_MAX) continue;
    for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::uint32_t b = src_of[nl.j[k]];
      if (b == UINT32_MAX) continue;
      double v = 0.0;
      if (find(a, b, v) || find(b, a, v)) xi[k] = v;
    }
  }
}

void store_springs(const NeighborList& nl, const ForceWork& w, BedState& s) {
  s.spring_a.clear();
  s.spring_b.clear();
  s.spring_xi.clear();
  const std::size_t n = nl.start.empty() ? 0 : nl.start.size() - 1;
  if (w.pair_xi.size() == nl.j.size() && n == s.n)
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        if (w.pair_xi[k] == 0.0) continue;
        const std::uint32_t a = s.id[i], b = s.id[nl.j[k]];
        s.spring_a.push_back(std::min(a, b));
        s.spring_b.push_back(std::max(a, b));
        s.spring_xi.push_back(w.pair_xi[k]);
      }
  s.spring_wall = w.wall_xi;
  // trailing zeros carry nothing
  while (!s.spring_wall.empty() && s.spring_wall.back() == 0.0) s.spring_wall.pop_back();
}

void load_springs(const BedState& s, const NeighborList& nl, ForceWork& w, int threads) {
  const std::size_t ids = id_count(s);
  std::vector<std::uint32_t> index_of(ids, UINT32_MAX);
  for (std::size_t i = 0; i < s.n; ++i) index_of[s.id[i]] = static_cast<std::uint32_t>(i);
  // the id-keyed pairs as a CSR over the current order, then the same lookup as a rebuild's carry
  SpringTable t;
  t.start.assign(s.n + 1, 0);
  const auto idx = [&](std::uint32_t id) { return id < ids ? index_of[id] : UINT32_MAX; };
  for (std::size_t c = 0; c < s.spring_xi.size(); ++c)
    if (idx(s.spring_a[c]) != UINT32_MAX && idx(s.spring_b[c]) != UINT32_MAX) ++t.start[idx(s.spring_a[c]) + 1];
  for (std::size_t i = 0; i < s.n; ++i) t.start[i + 1] += t.start[i];
  t.partner.resize(t.start[s.n]);
  t.xi.resize(t.start[s.n]);
  std::vector<std::uint32_t> fill(t.start.begin(), t.start.end() - 1);
  for (std::size_t c = 0; c < s.spring_xi.size(); ++c) {
    const std::uint32_t a = idx(s.spring_a[c]), b = idx(s.spring_b[c]);
    if (a == UINT32_MAX || b == UINT32_MAX) continue;
    t.partner[fill[a]] = b;
    t.xi[fill[a]++] = s.spring_xi[c];
  }
  std::vector<std::uint32_t> self(s.n);
  for (std::size_t i = 0; i < s.n; ++i) self[i] = static_cast<std::uint32_t>(i);
  carry_pair_springs(t, self, nl, w.pair_xi, threads);
  w.wall_xi.assign(ids, 0.0);
  std::copy_n(s.spring_wall.begin(), std::min(s.spring_wall.size(), ids), w.wall_xi.begin());
}

void size_springs(const BedState& s, const NeighborList& nl, std::size_t n_bodies, ForceWork& w) {
  if (w.pair_xi.size() != nl.j.size()) w.pair_xi.assign(nl.j.size(), 0.0);
  const std::size_t ids = id_count(s);
  if (ids > w.id_count || w.body_xi.size() != n_bodies * std::max(ids, w.id_count)) {
    const std::size_t nid = std::max(ids, w.id_count);
    std::vector<double> body(n_bodies * nid, 0.0);
    for (std::size_t b = 0; b < n_bodies; ++b)
      for (std::size_t d = 0; d < w.id_count && b * w.id_count + d < w.body_xi.size(); ++d) body[b * nid + d] = w.body_xi[b * w.id_count + d];
    w.body_xi.swap(body);
    w.id_count = nid;
  }
  if (w.wall_xi.size() < w.id_count) w.wall_xi.resize(w.id_count, 0.0);
}

}  // namespace molesim::granular
