#pragma once
// Bed builder (paper Sec. 3.2): "the static position of each disc has to be defined according to the
// original scheme, which places the discs one after another at minimum height and with zero
// velocity", then the bed is integrated "to the moment when the energy of the system was constant".
#include <cstdint>
#include <vector>

#include "granular/model.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"

namespace molesim::granular {

struct DepositionParams {
  double width = 0.25;                // m
  std::vector<Species> species;       // disc kinds
  std::vector<double> fractions;      // number fraction of each kind (sums to 1)
  std::size_t particles = 15000;
  std::uint64_t seed = 1;
  int candidates = 8;                 // trial columns per disc; the lowest resting height wins
  double inertia_factor = 0.5;
};

// Sequential deposition: disc k (kinds shuffled with the seed) is tried at `candidates` random x
// positions; at each it falls vertically onto the floor (y = radius) or onto the highest disc it meets,
// and it is placed where that resting height is lowest, touching but not overlapping, at rest.
BedState deposit(const DepositionParams& p);

struct RelaxParams {
  double dt = 3e-5;            // s
  double tolerance = 1e-4;     // kinetic energy per disc, in units of mean(m) * g * mean(r)
  double window = 0.05;        // s, criterion must hold over this whole window...
  double check_every = 1e-3;   // s, ...checked at this interval
  double min_time = 0.05;      // s, never stop before
  double max_time = 3.0;       // s, give up (reported as not converged)
  double eta_t = 0.0;          // 1/s, Eq. 4's eta_t during the relaxation (<= 0: the model's own)
  int threads = 1;
  Integrator integrator = Integrator::Verlet;
};

struct RelaxReport {
  bool converged = false;
  double time = 0.0;             // s of simulated relaxation
  double kinetic_per_disc = 0.0; // J, at the end
  double threshold = 0.0;        // J per disc
  long steps = 0;
};

// Relax the bed on a STANDARD bottom wall (whatever model.bottom says) until the energy is constant:
// the kinetic energy per disc stays below tolerance * mean(m) g mean(r) at every check over `window`
// (so the potential + elastic energy can no longer change appreciably either).  Velocities are then
// zeroed and the free surface is measured.
RelaxReport relax(BedModel model, BedState& s, const RelaxParams& p);

// `copies` copies of a bed that is periodic in x over [0, width), side by side: a periodic bed of
// copies*width whose every disc has the same neighbours as in the unit (the seam is the unit's own
// periodic boundary), so a relaxed unit gives a relaxed wide bed at once.  Bodies are not copied.
BedState tile_periodic(const BedState& unit, double width, int copies);

// Free-surface height: the mean over x bins (of width `bin`) of the highest disc top in each bin.
double free_surface(const BedState& s, double width, double bin = 5e-3);
// Free-surface height near x0 (within +- half_width), same definition.
double free_surface_near(const BedState& s, double width, double x0, double half_width, double bin = 5e-3);

}  // namespace molesim::granular
