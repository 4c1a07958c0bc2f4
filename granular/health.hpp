#pragma once
// Blow-up detection: a cheap stage that Simulation::step runs every `health_every` steps.  A blown-up
// run (a numerical instability, or an input far outside the model's range) shows one of:
//   * a non-finite coordinate or velocity (NaN/inf) of a disc or body;
//   * a runaway overlap: a grain-grain, grain-wall or grain-body overlap larger than
//     max_overlap_fraction (default 2) times the smaller radius, i.e. the smaller disc lies wholly
//     inside the other (or wholly behind the wall / inside the body): the contact has lost its
//     geometry.  Sound runs of the paper's soft bed (k = 1e3..1.5e3 N/m) come surprisingly close
//     (measured, 3,000-disc bed, largest pair overlap / smaller radius over the run): 60 deg tip at
//     3.6 m/s 0.67, 120 deg tip 0.87, steel ball 0.68, hammering mole 0.19, but a 120 deg tip at
//     7 m/s reaches 1.29 and at 12 m/s 1.87, so a 50 % threshold would stop sound runs;
//   * a runaway speed: a disc or body that would travel more than max_step_travel (default 1) times
//     the smallest disc radius in one step, |v| dt > r_min.  Contacts cannot then be resolved at all,
//     and no scenario of this model comes near: at the shipped dt that is 20-30 m/s, against
//     impact speeds of 3.6 m/s and grain speeds below ~1 m/s.
// The stage reads the state and the current neighbour and body-candidate lists only (no extra search).
// Cost: the per-disc scans are linear and cheap; the grain-grain scan (`pairs`) is a pass over the
// Verlet list, so Simulation runs it on every 5th check only (measured, 15,000 discs, 1 thread: the
// full check every 10 steps cost 3.5 % of the step time).  Between checks velocities_sane runs every
// step.
// On a finding, Simulation throws BlowUp with the time, the disc (stable id) or body, and the likely
// cause, comparing dt with the Eq. 9 contact time and the integrator's stability limit (timestep.hpp).
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "granular/forces.hpp"
#include "granular/model.hpp"
#include "granular/neighbor.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"

namespace molesim::granular {

struct HealthLimits {
  double max_overlap_fraction = 2.0;  // overlap / smaller radius
  double max_step_travel = 1.0;       // |v| dt / r_min
};

// What is wrong with the state (one phrase naming the disc or body), or nothing.
std::optional<std::string> find_blow_up(const BedModel& model, const std::vector<Body>& bodies, const BedState& s,
                                        const NeighborList& nl, const ForceWork& w, double dt,
                                        const HealthLimits& lim = {}, bool pairs = true);

// The per-step fast path: true while every disc velocity is finite and below v_limit (one fused pass
// over vx, vy; a NaN fails the comparison).  An instability grows by its amplification factor every
// step, so this catches it before positions run off (which would make the next neighbour-grid
// rebuild enormous).
bool velocities_sane(const BedState& s, double v_limit);

// The likely cause, from dt against the limits of the stiffest contact of the current state.
std::string likely_cause(Integrator integ, double dt, const TimeStepLimits& lim);

class BlowUp : public std::runtime_error {
 public:
  BlowUp(double t, std::string where, std::string cause);
  double t;            // s, simulated time at detection
  std::string where;   // e.g. "disc 1234 overlaps disc 567 by 73 % of its radius"
  std::string cause;   // e.g. "dt = 5e-05 s is 1.8x the velocity-Verlet stability limit ..."
};

}  // namespace molesim::granular
