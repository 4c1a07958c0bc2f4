#pragma once
// One granular simulation: model (BedModel + bodies, immutable) acting on a BedState (mutable).
// A step is a fixed pipeline:  [neighbour check/rebuild] -> integrator stages, each calling
// compute_forces (forces.hpp) -> derivative assembly (gravity, accelerations, body motion).
#include <memory>
#include <utility>
#include <vector>

#include "granular/contact_history.hpp"
#include "granular/forces.hpp"
#include "granular/health.hpp"
#include "granular/model.hpp"
#include "granular/neighbor.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"

namespace molesim::granular {

class Simulation {
 public:
  // Checks dt against time_step_limits (throws std::invalid_argument with the limit).
  Simulation(BedModel model, std::vector<Body> bodies, BedState& state, Integrator integ, double dt,
             int threads = 1);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // One step, then every health_every() steps the blow-up check (health.hpp): throws BlowUp.
  void step();
  void advance(double duration);  // whole steps covering duration
  // Background damping of the discs (the hammering runner's rest phase between blows, docs/coupling.md):
  // after every step the disc velocities and spins are multiplied by exp(-gamma dt), the exact solution
  // of dv/dt = -gamma v split off the step.  0 (the default) = off, and the step is unchanged.
  void set_velocity_damping(double gamma) { damping_ = gamma; }
  double velocity_damping() const { return damping_; }
  // The MD quench (FIRE with alpha = 0, Bitzek et al. 2006, PRL 97 170201; the hammering runner's rest
  // phase with hammer.rest_solver = "quench"): after every Verlet step, if the power of the forces on the
  // discs P = sum_i m_i a_i.v_i + I_i alpha_i omega_i (gravity included; a and v both at the step's end) is
  // negative, every disc velocity and spin is set to zero.  The discs then move undamped down the energy
  // and stop where they would start to climb, reaching a static state faster than a viscous decay where
  // the bed creeps.  The sum runs serially in index order, so the decision does not depend on the thread
  // count.  Verlet only (RK4 keeps no end-of-step forces); off by default.
  void set_velocity_quench(bool on) { quench_ = on; }
  long quenches() const { return quenches_; }  // quench events so far

  // Step-averaged grain force on body b over the last step (from the impulse accumulators).
  Vec2 body_mean_force(std::size_t b) const { return last_mean_force_[b]; }
  // Force of the last evaluation (per disc arrays in forces()).
  const ForceWork& forces() const { return work_; }
  const NeighborList& neighbors() const { return nl_; }
  const BedModel& model() const { return model_; }
  const std::vector<Body>& bodies() const { return bodies_; }
  BedState& state() { return s_; }
  const BedState& state() const { return s_; }
  double dt() const { return dt_; }
  Integrator integrator() const { return integ_; }
  long steps() const { return steps_; }
  long rebuilds() const { return static_cast<long>(nl_.builds); }
  // Blow-up check interval in steps (0 = off) and thresholds; default every 10 steps, the grain-grain
  // overlap scan every 5th check (health.hpp).
  void set_health_check(int every, HealthLimits lim = {}) { health_every_ = every; health_ = lim; }
  int health_every() const { return health_every_; }
  // Run the blow-up check now (with the grain-grain overlap scan unless pairs = false); throws BlowUp
  // naming the time, the disc or body and the likely cause.
  void check_health(bool pairs = true) const;

  // Call after changing positions from outside (e.g. the coupling moved a body, or discs were edited).
  void invalidate() { need_rebuild_ = true; primed_ = false; }
  // Spring law (contact_law.hpp): write the running tangential springs into the BedState's id-keyed
  // record (BedState::spring_*), as the destructor does, so that the state can be handed on or saved
  // with its static friction.  A new Simulation reads them at its first neighbour-list build.
  void store_springs();
  // Freeze the absorbing wall's static reaction: each disc's current standard-wall force k*delta.
  void freeze_wall_preload();
  // The caller added or removed discs of the state between two steps (the hammer's moving window,
  // granular/bed_extend.hpp).  Start again from the state as a new Simulation would (neighbour list,
  // force work, Verlet's derivative of the last evaluation; the pair and wall springs from the state's
  // id-keyed record, so call store_springs() before changing it), keeping what belongs to no disc
  // index: the body springs by disc id, the counters and the stage timers.  The neighbour list is built
  // at once (a checkpoint written before the next step then holds the running springs).
  void state_changed();
  // The bed's frame was lifted by dy since this Simulation's model was built (bed_extend.hpp): what the
  // model holds in bed coordinates follows (the cohesive crust's free surface).
  void frame_moved_up(double dy);
  // The body springs by disc id (ForceWork::body_xi, body b at b * id_count) and that id count, to hand
  // to another Simulation of the same bodies on the same state (set_body_springs).
  std::vector<double> body_springs(std::size_t* id_count) const;
  void set_body_springs(std::vector<double> xi, std::size_t id_count);
  // Energies of the current state (J): translational+rotational kinetic, gravity, elastic.
  double kinetic_energy() const;
  double potential_energy() const;
  double elastic_energy();
  // Overburden effect: (disc index, downward force N) of the current surface discs.
  const std::vector<std::pair<std::uint32_t, double>>& surface_load() const { return surface_load_; }

  // The simulation's memory from one step to the next besides BedState: the neighbour list (its pair
  // order fixes the order of the force sums), the force work arrays, Verlet's derivative of the last
  // evaluation (taken with the half-step velocities, so it cannot be recomputed from the state) and
  // the counters.  A checkpoint stores it with the BedState (io/checkpoint.cpp) so that a
  // resumed run continues bit for bit.  A new member that carries state across steps belongs here.
  struct Memory {
    NeighborList nl;
    ForceWork work;  // work.buf is scratch and not kept
    std::vector<double> acc;
    std::vector<Vec2> last_mean_force;
    std::vector<std::pair<std::uint32_t, double>> surface_load;  // overburden effect, from the last rebuild
    bool need_rebuild = true, primed = false;
    long steps = 0;
  };
  Memory memory() const;
  // Restore after the BedState has been restored (same model, bodies and thread count).
  void restore(Memory m);

 private:
  // max_disp: largest disc displacement since the last build when the caller already knows it
  // (the Verlet drift computes it on the fly), < 0 to compute it here.
  void maybe_rebuild(double margin, double max_disp = -1.0);
  void rebuild();
  void refresh_surface_load();
  void evaluate(const double* q, double* dq);
  void body_derivatives(const double* q, double* dq) const;
  void step_rk4();
  void step_verlet();

  BedModel model_;
  std::vector<Body> bodies_;
  BedState& s_;
  Integrator integ_;
  double dt_;
  NeighborList nl_;
  ForceWork work_;
  std::vector<double> acc_;  // Verlet: derivative of the last evaluation
  std::vector<double> acc_old_, imp0_;  // per-step scratch (bodies only), kept to avoid allocation
  std::vector<Vec2> last_mean_force_;
  std::vector<std::pair<std::uint32_t, double>> surface_load_;  // overburden effect
  bool need_rebuild_ = true;
  bool primed_ = false;
  bool springs_pending_ = false;  // Spring law: read BedState::spring_* at the next build
  SpringTable carry_;             // Spring law: the old list's springs during a rebuild (scratch)
  std::vector<std::uint32_t> carry_ids_, carry_of_, carry_old_of_;  // ids in the old order; old index of each new disc; of each id
  long steps_ = 0;
  int health_every_ = 10;
  double damping_ = 0.0;  // 1/s, set_velocity_damping
  bool quench_ = false;   // set_velocity_quench
  long quenches_ = 0;
  void quench_if_climbing();
  bool damped_in_kick_ = false;  // step_verlet applied damping_ in its last kick
  HealthLimits health_;
  double r_min_ = 0.0;  // smallest disc radius (the per-step speed limit is max_step_travel r_min / dt)
  double r_max_ = 0.0;  // largest disc radius (cell size, body reach): radii do not change during a run
  bool speeds_checked_ = false, speeds_sane_ = true;  // the Verlet kick did the per-step speed test
  struct Rk4;
  std::unique_ptr<Rk4> rk4_;
};

// Species list of a state (distinct radius/mass pairs), for time-step checks.
std::vector<Species> species_of(const BedState& s);

}  // namespace molesim::granular
