#pragma once
// The mutable state of a granular simulation (MuJoCo's "data").  Hot per-disc data are laid out as
// structure of arrays inside ONE flat vector q so that the whole state is a single ODE vector for
// Boost.Odeint (RK4) and a checkpoint is a copy of q plus the per-disc constants.
//
// q layout: x[n] y[n] vx[n] vy[n] th[n] w[n] | body 0 (9 entries) | body 1 | ...
//   (th/w exist always, so the layout does not depend on the rotation switch; they stay 0 when the
//   rotation effect is off.)
// Each body block: X Y TH VX VY W IX IY WORK, where IX, IY are the time integrals of the grain force
// on the body (impulse) and WORK the integral of the grain force power on it: their change over a step
// gives the step-averaged force with the integrator's own quadrature (needed by the mole coupling).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "granular/model.hpp"

namespace molesim::granular {

inline constexpr std::size_t kBodyBlock = 9;
enum BodySlot : std::size_t { BX = 0, BY, BTH, BVX, BVY, BW, BIX, BIY, BWORK };

// A new member must also go into its field list, fields(A&, BedState&) in io/fields.hpp (checkpoints,
// the MPI codec and the bed cache all use it).
struct BedState {
  std::size_t n = 0;            // discs
  std::size_t n_bodies = 0;
  double t = 0.0;               // s
  std::vector<double> q;        // see layout above
  std::vector<double> r, m, inv_m, inv_I;   // per-disc constants
  std::vector<double> wall_preload;         // N, frozen static reaction of the absorbing wall
  std::vector<std::uint32_t> id;            // original index (discs are re-ordered for locality)
  std::vector<std::uint8_t> species;
  std::vector<Vec2> body_force_ext;         // N, external force per body (tether, coupling)
  double surface_y = 0.0;                   // m, free-surface height of the bed at rest
  // Tangential springs of the Spring law (granular/contact_law.hpp) by disc id, so that a bed handed
  // from one Simulation to the next (relaxation -> bed cache -> impact) keeps its static friction:
  // pair springs (spring_a[k] < spring_b[k], only xi != 0) and the bottom wall's (by id; empty: none).
  // Written when a Simulation ends (or by Simulation::store_springs), read when one starts.
  std::vector<std::uint32_t> spring_a, spring_b;
  std::vector<double> spring_xi;
  std::vector<double> spring_wall;

  double* x() { return q.data(); }
  double* y() { return q.data() + n; }
  double* vx() { return q.data() + 2 * n; }
  double* vy() { return q.data() + 3 * n; }
  double* th() { return q.data() + 4 * n; }
  double* w() { return q.data() + 5 * n; }
  const double* x() const { return q.data(); }
  const double* y() const { return q.data() + n; }
  const double* vx() const { return q.data() + 2 * n; }
  const double* vy() const { return q.data() + 3 * n; }
  const double* th() const { return q.data() + 4 * n; }
  const double* w() const { return q.data() + 5 * n; }
  double* body(std::size_t b) { return q.data() + 6 * n + kBodyBlock * b; }
  const double* body(std::size_t b) const { return q.data() + 6 * n + kBodyBlock * b; }

  // Resize for n discs (species/radii filled by the caller) and n_bodies bodies.
  void resize(std::size_t n_discs, std::size_t bodies);
  // Append a body block (zeros) at the end of q.
  std::size_t add_body();
  // Drop all bodies (keeps the discs).
  void clear_bodies();
};

// Fill r, m, inv_m, inv_I for disc i.
void set_disc(BedState& s, std::size_t i, const Species& sp, std::uint8_t species_index,
              double inertia_factor);

}  // namespace molesim::granular

namespace molesim::granular {
// Remove the discs for which drop[i] is true (keeps order; bodies untouched).
void remove_discs(BedState& s, const std::vector<bool>& drop);
}  // namespace molesim::granular
