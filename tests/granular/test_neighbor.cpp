// The neighbour list and the force loop against brute force (O(N^2) over all pairs with the
// minimum image), on a deposited bed whose discs are then jiggled, sorted and unsorted, on 1 and 2
// threads.  The list must hold every pair within r_i + r_j + skin exactly once (a missed pair is a
// missed contact: wrong physics, not a tolerance question), and the forces must equal the brute-force
// sum up to roundoff of a different summation order (a few ulp of the largest contact force).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <utility>

#include "granular/contact_law.hpp"
#include "granular/deposition.hpp"
#include "granular/forces.hpp"
#include "granular/neighbor.hpp"
#include "granular/simulation.hpp"

using namespace molesim::granular;

namespace {
BedState jiggled_bed(std::size_t n, double width, double amp) {
  DepositionParams p;
  p.width = width;
  p.species = {{0.6e-3, 0.022e-3}, {0.9e-3, 0.05e-3}};
  p.fractions = {0.5, 0.5};
  p.particles = n;
  BedState s = deposit(p);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-amp, amp);
  for (std::size_t i = 0; i < n; ++i) {  // overlaps up to ~amp: many touching pairs, random velocities
    s.x()[i] = std::fmod(s.x()[i] + u(rng) + width, width);
    s.y()[i] += u(rng);
    s.vx()[i] = 1e3 * u(rng);
    s.vy()[i] = 1e3 * u(rng);
  }
  return s;
}

std::set<std::pair<std::uint32_t, std::uint32_t>> brute_pairs(const BedState& s, double width, double skin) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> out;
  for (std::uint32_t i = 0; i < s.n; ++i)
    for (std::uint32_t j = i + 1; j < s.n; ++j) {
      const double dx = wrap_dx(s.x()[j] - s.x()[i], width), dy = s.y()[j] - s.y()[i];
      const double cut = s.r[i] + s.r[j] + skin;
      if (dx * dx + dy * dy < cut * cut) out.insert({i, j});
    }
  return out;
}
}  // namespace

TEST_CASE("Neighbour list holds every pair within the cut-off once, sorted or not, on 1 and 2 threads", "[granular][neighbor]") {
  const double width = 0.03, skin = 0.5e-3;
  BedState s = jiggled_bed(1200, width, 0.1e-3);
  const auto expect = brute_pairs(s, width, skin);
  for (const bool sorted : {false, true}) {
    for (const int threads : {1, 2}) {
      BedState t = s;
      NeighborList nl;
      build_grid(nl.grid, t, width, 2.0 * 0.9e-3 + skin);
      if (sorted) sort_by_cell(nl.grid, t, threads);
      build_pairs(nl, t, width, skin, 0.0, threads);
      std::set<std::pair<std::uint32_t, std::uint32_t>> got;
      std::size_t entries = 0;
      for (std::uint32_t i = 0; i < t.n; ++i)
        for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
          CHECK(nl.i[k] == i);
          const std::uint32_t a = t.id[i], b = t.id[nl.j[k]];  // original indices
          got.insert({std::min(a, b), std::max(a, b)});
          ++entries;
          // the stored image is the minimum image
          const double dx = t.x()[nl.j[k]] + nl.shift[k] * width - t.x()[i];
          CHECK(std::abs(dx) < 0.5 * width);
        }
      INFO("sorted " << sorted << ", threads " << threads);
      CHECK(entries == got.size());  // no pair twice
      CHECK(got == expect);
    }
  }
}

TEST_CASE("Flat force loop equals the brute-force sum of Eq. 3/4 over all pairs, bit for bit the same on 1 to 3 threads and on a second call", "[granular][neighbor]") {
  const double width = 0.06;
  BedModel m;
  m.width = width;
  m.skin = 0.5e-3;
  m.bottom.y = -1.0;  // no wall contact
  BedState s = jiggled_bed(4200, width, 0.1e-3);
  REQUIRE(chunk_count(s.n) == 8);  // the pair stage in chunks, with reactions across chunk boundaries
  NeighborList nl;
  build_grid(nl.grid, s, width, 2.0 * 0.9e-3 + m.skin);
  sort_by_cell(nl.grid, s, 1);
  build_pairs(nl, s, width, m.skin, m.bottom.y, 1);
  // brute force with the contact law's own functions
  std::vector<double> bx(s.n, 0.0), by(s.n, 0.0);
  double fmax = 0.0;
  int contacts = 0;
  for (std::size_t i = 0; i < s.n; ++i)
    for (std::size_t j = i + 1; j < s.n; ++j) {
      const double dx = wrap_dx(s.x()[j] - s.x()[i], width), dy = s.y()[j] - s.y()[i];
      const double d = std::hypot(dx, dy), delta = s.r[i] + s.r[j] - d;
      if (delta <= 0.0) continue;
      ++contacts;
      const double nx = dx / d, ny = dy / d;
      const double dvx = s.vx()[i] - s.vx()[j], dvy = s.vy()[i] - s.vy()[j];
      const double vn = dvx * nx + dvy * ny, vt = -dvx * ny + dvy * nx;
      const double mr = reduced_mass(s.inv_m[i], s.inv_m[j]);
      const double fn = normal_force(m.grain, m.grain.k, mr, delta, vn);
      const double ft = tangential_force(m.grain.mu, m.grain.eta_t, mr, fn, vt);
      const double fx = -fn * nx - ft * ny, fy = -fn * ny + ft * nx;
      bx[i] += fx; by[i] += fy; bx[j] -= fx; by[j] -= fy;
      fmax = std::max(fmax, std::hypot(fx, fy));
    }
  REQUIRE(contacts > 1500);  // the jiggle makes about half of the resting contacts overlap
  std::vector<double> fx1, fy1;
  for (const int threads : {1, 2, 3}) {
    ForceWork w;
    w.threads = threads;
    // twice with the same work arrays: the per-chunk buffers must be left zero by the first call
    for (int call = 1; call <= 2; ++call) {
      compute_forces(m, {}, s, s.q.data(), nl, w);
      double worst = 0.0;
      for (std::size_t i = 0; i < s.n; ++i) worst = std::max({worst, std::abs(w.fx[i] - bx[i]), std::abs(w.fy[i] - by[i])});
      INFO("threads " << threads << ", call " << call << ": worst difference " << worst << " N, largest contact force " << fmax << " N");
      CHECK(worst <= 1e-13 * fmax);  // ~6 contacts per disc summed in another order: a few ulp (2.2e-16) of fmax
      // the chunks, not the threads, fix the order of every sum: the same bits on any thread count
      if (threads == 1 && call == 1) {
        fx1 = w.fx;
        fy1 = w.fy;
      } else {
        CHECK(w.fx == fx1);
        CHECK(w.fy == fy1);
      }
    }
  }
}

TEST_CASE("A run is the same bit for bit on 1 and 2 threads (chunked pair sums), viscous and spring law, with a body", "[granular][neighbor]") {
  // A deposited bed, shaken, with a heavy free disc dropped onto it: contacts open and close, the list
  // is rebuilt, the springs are carried over, the body's load is summed in shares.
  const double width = 0.06;
  BedState s0 = jiggled_bed(4200, width, 0.05e-3);
  for (std::size_t i = 0; i < s0.n; ++i) {
    s0.vx()[i] *= 1e-3;  // ~0.05 m/s: lively, not absurd
    s0.vy()[i] *= 1e-3;
  }
  double top = 0.0;
  for (std::size_t i = 0; i < s0.n; ++i) top = std::max(top, s0.y()[i] + s0.r[i]);
  Body ball;
  ball.name = "ball";
  ball.circle_radius = 5e-3;
  ball.mass = 5e-3;
  ball.inertia = 0.5 * ball.mass * ball.circle_radius * ball.circle_radius;
  const std::size_t b = s0.add_body();
  s0.body(b)[BX] = 0.5 * width;
  s0.body(b)[BY] = top + ball.circle_radius;
  s0.body(b)[BVY] = -2.0;
  for (const TangentialLaw law : {TangentialLaw::Viscous, TangentialLaw::Spring}) {
    BedModel m;
    m.width = width;
    m.skin = 0.5e-3;
    m.grain.tangential = law;
    std::vector<std::vector<double>> q;
    for (const int threads : {1, 2}) {
      BedState s = s0;
      Simulation sim(m, {ball}, s, Integrator::Verlet, 2e-5, threads);
      for (int k = 0; k < 400; ++k) sim.step();
      INFO("law " << (law == TangentialLaw::Spring ? "spring" : "viscous") << ", threads " << threads << ", rebuilds " << sim.neighbors().builds);
      CHECK(sim.neighbors().builds > 3);
      CHECK(sim.forces().body[0].contacts > 0);
      q.push_back(sim.state().q);
    }
    CHECK(q[0] == q[1]);
  }
}
