#pragma once
// Force evaluation: a fixed pipeline of named stages, run for every force evaluation
// (once per velocity-Verlet step, four times per RK4 step):
//   1. pair_contacts   grain-grain Eq. 3/4 over the Verlet list (OpenMP, per-thread buffers)
//   2. reduce          add the per-thread buffers of the boundary discs (fixed order: deterministic at a fixed thread count)
//   3. bottom_wall     standard wall (Eq. 3/4 against a plane) or absorbing wall (Eq. 10)
//   4. body_contacts   tip/projectile vs grains, Eq. 3/4 with k scaled by Body::k_factor
// Gravity and the accelerations are added when the derivative is assembled (simulation.cpp).
#include <cstdint>
#include <vector>

#include "granular/body_contact.hpp"
#include "granular/model.hpp"
#include "granular/neighbor.hpp"
#include "granular/state.hpp"

namespace molesim::granular {

struct BodyLoad {
  double fx = 0.0, fy = 0.0;  // N, grain force on the body (world frame)
  double tq = 0.0;            // N m, torque about the body's reference point
  int contacts = 0;
};

// Wall-clock seconds spent in each stage (steady_clock around whole stages, a few calls per step,
// so the cost of timing is negligible); for the benchmark's time split.
struct StageTimes {
  double neighbour = 0.0;  // list checks and rebuilds (grid, sort, pairs, body candidates)
  double pairs = 0.0;      // stage 1+2: grain-grain contacts and the reduction
  double walls_bodies = 0.0;  // stages 3+4
  double total = 0.0;      // whole steps (the rest is integration)
};

// The pair stage's chunks (granular/forces.cpp): C + 1 disc boundaries with about equal list entries
// between them, and per chunk the window [wlo, whi) of other chunks' discs its entries reach, whose
// reactions it keeps in buf from off on.  Laid out once per neighbour-list build.
struct ChunkPlan {
  std::size_t builds = static_cast<std::size_t>(-1), n = 0, entries = 0, total = 0, layouts = 0;
  std::vector<std::uint32_t> b, wlo, whi;
  std::vector<std::size_t> off;
};

struct ForceWork {
  int threads = 1;
  std::vector<double> buf;         // per chunk, over its window: fx | fy | tq of the reactions on other chunks' discs; all zero between calls
  std::vector<std::uint32_t> window;  // per chunk: [lo, hi) of the discs it wrote into its buffer
  ChunkPlan plan;
  std::vector<double> fx, fy, tq;  // reduced grain forces and torques
  std::vector<BodyLoad> body;      // per body
  std::vector<std::vector<std::uint32_t>> body_candidates;  // discs near each body
  std::vector<Vec2> body_ref;      // body position when its candidate list was built
  std::vector<double> body_ref_th;
  // Tangential springs xi (m) of the Spring law (contact_law.hpp; empty under the Viscous law):
  // pair_xi per entry of the neighbour list (carried over its rebuilds, granular/contact_history.hpp),
  // wall_xi and body_xi (body b at b * id_count) by disc id, which survives the re-ordering.
  std::vector<double> pair_xi, wall_xi, body_xi;
  std::size_t id_count = 0;  // 1 + the largest disc id
  long evaluations = 0;
  StageTimes times;
  std::vector<EdgeGeom> edges;  // scratch of body_contacts: the current body's polygon edges
};

// Chunks of the pair stage for a bed of n discs: the largest power of two <= n / 512 within [1, 64],
// never the thread count, so
// that the forces (and so a run) are the same sums whatever the thread count.
int chunk_count(std::size_t n);
void plan_chunks(const NeighborList& nl, std::size_t n, ForceWork& w);

// Compute all contact forces for the configuration q (same layout as BedState::q).  Spring law: the
// springs advance by v_t * dt_spring before the force (once per step: the Verlet step passes its dt,
// any other evaluation 0, which leaves them where they are apart from the Coulomb cap).
void compute_forces(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                    const double* q, const NeighborList& nl, ForceWork& w, double dt_spring = 0.0);

// Rebuild the candidate list of body b from the grid in nl (grid must be current within skin/2).
void build_body_candidates(const BedModel& model, const Body& body, std::size_t b,
                           const BedState& s, const NeighborList& nl, ForceWork& w, double r_max = -1.0);

// Elastic energy stored in all contacts of configuration q (J), for energy balances.
double elastic_energy(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                      const double* q, const NeighborList& nl, const ForceWork& w);

// Periodic minimum-image difference a - b in x.
inline double wrap_dx(double d, double width) {
  if (d > 0.5 * width) return d - width;
  if (d < -0.5 * width) return d + width;
  return d;
}

}  // namespace molesim::granular
