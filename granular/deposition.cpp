#include "granular/deposition.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

#include "granular/simulation.hpp"

namespace molesim::granular {

BedState deposit(const DepositionParams& p) {
  if (p.species.empty() || p.species.size() != p.fractions.size()) throw std::invalid_argument("deposit: species/fractions mismatch");
  BedState s;
  s.resize(p.particles, 0);
  std::mt19937_64 rng(p.seed);
  // exact counts per kind, then shuffled order
  std::vector<std::uint8_t> kind(p.particles, 0);
  std::size_t filled = 0;
  for (std::size_t k = 0; k < p.species.size(); ++k) {
    std::size_t cnt = (k + 1 == p.species.size()) ? p.particles - filled
                                                  : static_cast<std::size_t>(std::llround(p.fractions[k] * static_cast<double>(p.particles)));
    cnt = std::min(cnt, p.particles - filled);
    std::fill(kind.begin() + static_cast<std::ptrdiff_t>(filled), kind.begin() + static_cast<std::ptrdiff_t>(filled + cnt), static_cast<std::uint8_t>(k));
    filled += cnt;
  }
  std::shuffle(kind.begin(), kind.end(), rng);
  double rmax = 0.0;
  for (const auto& sp : p.species) rmax = std::max(rmax, sp.radius);
  const int nb = std::max(3, static_cast<int>(std::floor(p.width / (2.0 * rmax))));
  const double bw = p.width / nb;
  std::vector<std::vector<std::uint32_t>> bins(static_cast<std::size_t>(nb));
  std::uniform_real_distribution<double> ux(0.0, p.width);
  double* x = s.x();
  double* y = s.y();
  for (std::size_t i = 0; i < p.particles; ++i) {
    const Species& sp = p.species[kind[i]];
    set_disc(s, i, sp, kind[i], p.inertia_factor);
    const double r = sp.radius;
    double best_y = 1e300, best_x = 0.0;
    for (int c = 0; c < p.candidates; ++c) {
      const double xc = ux(rng);
      const int b0 = static_cast<int>(xc / bw) % nb;
      double yr = r;  // resting on the floor
      for (int db = -1; db <= 1; ++db) {
        const int b = ((b0 + db) % nb + nb) % nb;
        for (const std::uint32_t j : bins[static_cast<std::size_t>(b)]) {
          double dx = std::abs(x[j] - xc);
          dx = std::min(dx, p.width - dx);
          const double rs = r + s.r[j];
          if (dx < rs) yr = std::max(yr, y[j] + std::sqrt(rs * rs - dx * dx));
        }
      }
      if (yr < best_y) { best_y = yr; best_x = xc; }
    }
    x[i] = best_x;
    y[i] = best_y;
    bins[static_cast<std::size_t>(static_cast<int>(best_x / bw) % nb)].push_back(static_cast<std::uint32_t>(i));
  }
  s.surface_y = free_surface(s, p.width);
  return s;
}

RelaxReport relax(BedModel model, BedState& s, const RelaxParams& p) {
  model.bottom.kind = BottomKind::Standard;
  // The bed is prepared under the paper's tangential law (Eq. 4, viscous) whatever law the run uses:
  // the preparation protocol is the paper's (deposition, then integration "to constant energy"), and a
  // bed at rest under it carries no tangential load, so the spring law takes it over with unstretched
  // springs in equilibrium.  Relaxing under the spring law itself is far slower: its stiffer packing
  // keeps long-wavelength modes that the pairwise dashpots hardly damp (a 2,000-disc bed: 2.3 s vs
  // 0.6 s simulated to the energy criterion; the 28,000-disc bed had not reached it after 3 s).
  model.grain.tangential = TangentialLaw::Viscous;
  if (p.eta_t > 0.0) model.grain.eta_t = p.eta_t;  // the preparation's own eta_t (bed.relax_eta_t)
  Simulation sim(model, {}, s, p.integrator, p.dt, p.threads);
  double mm = 0.0, mr = 0.0;
  for (std::size_t i = 0; i < s.n; ++i) { mm += s.m[i]; mr += s.r[i]; }
  mm /= static_cast<double>(s.n);
  mr /= static_cast<double>(s.n);
  RelaxReport rep;
  rep.threshold = p.tolerance * mm * model.gravity * mr;
  const long per_check = std::max(1L, std::lround(p.check_every / p.dt));
  double quiet_since = -1.0;
  const double t0 = s.t;
  while (s.t - t0 < p.max_time) {
    for (long k = 0; k < per_check; ++k) sim.step();
    rep.kinetic_per_disc = sim.kinetic_energy() / static_cast<double>(s.n);
    if (rep.kinetic_per_disc < rep.threshold) {
      if (quiet_since < 0.0) quiet_since = s.t;
      if (s.t - quiet_since >= p.window && s.t - t0 >= p.min_time) { rep.converged = true; break; }
    } else {
      quiet_since = -1.0;
    }
  }
  rep.time = s.t - t0;
  rep.steps = sim.steps();
  // at rest: zero the residual velocities, restart the clock
  std::fill(s.q.begin() + static_cast<std::ptrdiff_t>(2 * s.n), s.q.begin() + static_cast<std::ptrdiff_t>(4 * s.n), 0.0);
  std::fill(s.q.begin() + static_cast<std::ptrdiff_t>(5 * s.n), s.q.begin() + static_cast<std::ptrdiff_t>(6 * s.n), 0.0);
  s.t = 0.0;
  s.surface_y = free_surface(s, model.width);
  return rep;
}

BedState tile_periodic(const BedState& unit, double width, int copies) {
  if (copies < 1) throw std::invalid_argument("tile_periodic: copies must be >= 1");
  const std::size_t n = unit.n, N = n * static_cast<std::size_t>(copies);
  BedState s;
  s.resize(N, 0);
  for (int c = 0; c < copies; ++c) {
    const std::size_t o = n * static_cast<std::size_t>(c);
    for (std::size_t blk = 0; blk < 6; ++blk)
      for (std::size_t i = 0; i < n; ++i) s.q[blk * N + o + i] = unit.q[blk * n + i];
    for (std::size_t i = 0; i < n; ++i) {
      double xi = std::fmod(unit.x()[i], width);
      if (xi < 0.0) xi += width;
      s.x()[o + i] = xi + c * width;
      s.r[o + i] = unit.r[i];
      s.m[o + i] = unit.m[i];
      s.inv_m[o + i] = unit.inv_m[i];
      s.inv_I[o + i] = unit.inv_I[i];
      s.wall_preload[o + i] = unit.wall_preload[i];
      s.species[o + i] = unit.species[i];
    }
  }
  s.t = unit.t;
  s.surface_y = unit.surface_y;
  return s;
}

double free_surface_near(const BedState& s, double width, double x0, double half_width, double bin) {
  const int nb = std::max(1, static_cast<int>(std::floor(width / bin)));
  const double bw = width / nb;
  std::vector<double> top(static_cast<std::size_t>(nb), -1e300);
  const double* x = s.x();
  const double* y = s.y();
  for (std::size_t i = 0; i < s.n; ++i) {
    double xi = std::fmod(x[i], width);
    if (xi < 0) xi += width;
    const auto b = static_cast<std::size_t>(std::min(nb - 1, static_cast<int>(xi / bw)));
    top[b] = std::max(top[b], y[i] + s.r[i]);
  }
  double sum = 0.0;
  int cnt = 0;
  for (int b = 0; b < nb; ++b) {
    const double xc = (b + 0.5) * bw;
    double d = std::abs(xc - x0);
    d = std::min(d, width - d);
    if (d > half_width || top[static_cast<std::size_t>(b)] < -1e299) continue;
    sum += top[static_cast<std::size_t>(b)];
    ++cnt;
  }
  return cnt > 0 ? sum / cnt : 0.0;
}

double free_surface(const BedState& s, double width, double bin) {
  return free_surface_near(s, width, 0.5 * width, width, bin);
}

}  // namespace molesim::granular
