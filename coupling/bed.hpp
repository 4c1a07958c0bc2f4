#pragma once
// The one narrow interface through which the coupling sees the granular bed, whatever engine runs the
// grains (the native DEM of granular/, or another engine behind the same interface).  What crosses it
// is what a co-simulation of a rigid body in a bed needs and nothing else:
//   in:  the pose and velocity of a prescribed body (set before each step), an external force on it;
//   one step of the bed's fixed dt;
//   out: the step-averaged grain force on the body, its time integral (impulse) and the work of the
//        grains on it since the start (cumulative, from the engine's own quadrature),
//        the bed's time, and the kinetic energy of the grains (rest checks);
//   the rest phase's velocity damping of the grains (on/off);
//   a frame: the grains and a body's outline now, for snapshots (results.h5, XDMF, plots).
// A virtual call per bed step (not per pair): the cost is nil against the step itself.
#include <cstddef>
#include <vector>

#include "granular/forces.hpp"
#include "granular/model.hpp"

namespace molesim::coupling {

struct BodyPose {  // bed frame: x along the surface, y up (m, rad, m/s, rad/s)
  double x = 0.0, y = 0.0, theta = 0.0;
  double vx = 0.0, vy = 0.0, omega = 0.0;
};

struct BodyLoad {  // grains on the body (N, N s, J); +y up
  double fx = 0.0, fy = 0.0;          // step average over the last step
  double impulse_x = 0.0, impulse_y = 0.0;  // since the start
  double work = 0.0;                  // since the start
};

struct BedFrame {  // a picture of the bed at time t, world frame
  double t = 0.0;
  std::vector<double> x, y, r, vx, vy;   // per grain (m, m/s)
  std::vector<double> z, vz;             // per grain (m, m/s): 3D engines only (empty in 2D)
  std::vector<double> force;             // per grain, |contact force| of the last evaluation (N)
  std::vector<int> id;                   // the grain's original index (engines may reorder grains)
  std::vector<double> outline_x, outline_y;  // the body's outline, closed (first point repeated)
  std::vector<double> outline_z;             // 3D: the outline is the meridian section, in the plane z = W/2
};

// The closed outline of body b at pose (x, y, theta) appended to fr (a disc: 48 chords), for every engine.
void append_outline(const granular::Body& b, double x, double y, double theta, BedFrame& fr);

class Bed {
 public:
  virtual ~Bed() = default;
  virtual double dt() const = 0;
  virtual double time() const = 0;
  virtual BodyPose pose(std::size_t body) const = 0;
  // A prescribed body moves as set here over the next step (constant velocity).
  virtual void set_pose(std::size_t body, const BodyPose& p) = 0;
  virtual void step() = 0;
  virtual BodyLoad load(std::size_t body) const = 0;
  virtual double grain_kinetic_energy() const = 0;
  // From the next step on, the grains' velocities (and spins) decay as v exp(-gamma dt) per step, applied
  // after the step's second half kick (the hammer's rest phase, docs/coupling.md); 0 = off.
  virtual void set_velocity_damping(double gamma) = 0;
  // From the next step on, the MD quench of granular::Simulation::set_velocity_quench (the hammer's rest
  // phase with hammer.rest_solver = "quench").  Returns false when the engine has none (LAMMPS: the
  // scenario check refuses the combination first).
  virtual bool set_velocity_quench(bool on) { return !on; }
  virtual BedFrame frame(std::size_t body) const = 0;
  // Wall time spent so far, cumulative (s), by stage.  Native engine: its force stages (neighbour list,
  // grain pairs, walls + bodies) and whole steps.  LAMMPS engine: neighbour = 0, pairs = LAMMPS's own
  // work (its whole step outside molesim's callback: pairs, neighbour lists, communication, the grains'
  // integration), walls_bodies = molesim's body contacts in the callback, total = whole steps (the rest
  // is the hand-over between the threads and the bodies' kicks).
  virtual granular::StageTimes stage_times() const = 0;
  // Restart points and checkpoints (docs/checkpoints.md).  The native engine's checkpoints archive its
  // whole state directly, so for it these do nothing.  The LAMMPS engine ends its run at a restart point
  // (the hammer calls one before every stroke, checkpoint or not) and starts a new one, writing its grains
  // with their contact histories to `restart_file` when that is not empty; engine_state() is the rest of
  // its state, to archive beside the file (coupling/lammps_bed.hpp, make_lammps_bed_from_restart).
  virtual void restart_point(const std::string& restart_file) { (void)restart_file; }
  virtual std::vector<double> engine_state() const { return {}; }
  virtual void set_engine_state(const std::vector<double>& state) { (void)state; }
};

}  // namespace molesim::coupling
