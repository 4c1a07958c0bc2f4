#pragma once
// Bed <-> mole co-simulation (docs/coupling.md).
//
// Scheme: explicit, staggered (Gauss-Seidel, bed first), multirate.  For each bed step of fixed dt:
//   1. the casing is a PRESCRIBED rigid body of the bed, moving at the mole's casing velocity v_c
//      (constant over the step) from the mole's casing position;
//   2. the bed advances one step with its own integrator; the grain force on the casing is taken as
//      its step average F = (impulse over the step)/dt, from the integrator's own quadrature
//      (BedState body accumulators);
//   3. the mole's internal dynamics (three_mass.hpp) are integrated by SUNDIALS/CVODE over the same dt
//      with that force held constant (zero-order hold), resolving any number of hammer and
//      suppressor impacts inside the step with root finding;
//   4. the casing's new position and velocity go back to the bed.
// The hold makes the scheme first order in dt (global error O(dt)); the test suite checks that the
// depth after a few strokes converges as dt is halved.
//
// 2D slice <-> 3D mapping (docs/physics.md, "One slice"): the bed is a slab of thickness b, the same b
// for the bed, the mole and every projectile, derived from the bed's disc masses and the grains'
// density: b_i = m_i / (rho_s pi r_i^2) per species, b their mass-weighted mean (scenarios/setup.cpp,
// slice_thickness).  A slab of thickness b through the axis of a cylinder of diameter D is given the
// fraction f = 4 b / (pi D) of its cross-section (the 2D body is D wide over the thickness b), so every
// extensive quantity of the mole is scaled by f for the slice: masses, spring stiffnesses, damper,
// brake preload, tether force (hence forces and energies); lengths, velocities, times and accelerations are unchanged
// (all frequencies k/m are preserved).  A ball of diameter D gets the volume fraction of the slab
// |z| < b/2 through its centre, f = (b / 2D)(3 - b^2/D^2) for b < D, else 1.  Bed forces on the slice
// body are used as they are; to quote a 3D force, impulse or energy divide by f.
#include "coupling/bed.hpp"
#include "coupling/lateral_load.hpp"
#include "granular/model.hpp"
#include "mole/three_mass.hpp"
#include "mole/tip.hpp"

namespace molesim::coupling {

// b_i = m / (rho_s pi r^2): the thickness of a slab of grain density rho_s (kg/m^3) that holds the
// mass m (kg) of a disc of radius r (m) over the disc's area.
double disc_slice_thickness(double mass, double radius, double grain_density);
// f = 4 b / (pi D): a cylinder (the mole, a polygon penetrator of base width D) cut to the slice b.
double cylinder_fraction(double b, double diameter);
// The volume fraction of a ball of diameter D inside the slab of thickness b through its centre:
// (pi (b R^2 - b^3/12)) / (4/3 pi R^3) = (b / 2D)(3 - b^2/D^2), R = D/2; 1 for b >= D.
double sphere_fraction(double b, double diameter);

struct SliceMapping {
  double slice_thickness = 7.39e-3;  // m, b (the paper's discs and quartz: scenarios::slice_thickness)
  double mole_diameter = 0.027;     // m, D
  double fraction() const;          // f = 4 b / (pi D)
};

mole::MoleParams scale_to_slice(const mole::MoleParams& p3d, const SliceMapping& map);

struct CasingGeometry {
  mole::TipSpec tip;         // tip.base_width = mole diameter
  double length = 0.4;       // m, whole casing (tip + hull)
  double hull_mu = 0.674;    // grain-hull friction ("skin friction")
  double tip_mu = 0.674;     // grain-tip friction
  double k_factor = 100.0;
};

// The casing as a bed body: tip + straight hull; hull edges (and the back cap) get hull_mu.
granular::Body make_casing_body(const CasingGeometry& g, double slice_mass);

class MoleCoupler {
 public:
  // `bed` is any engine behind the bed interface (bed.hpp); `casing` is the index of the casing body
  // in it (motion must be prescribed).  The current casing position defines z_c = 0.
  MoleCoupler(Bed& bed, std::size_t casing, mole::MoleIntegrator& mole);
  // The same with z_c = 0 at bed height y_ref (a resumed run: the casing has moved since the start).
  MoleCoupler(Bed& bed, std::size_t casing, mole::MoleIntegrator& mole, double y_ref);
  // One coupled step of the bed's dt.  Returns the bed force on the casing along +z (N, slice).
  // f_extra (N, slice, +z) is a further external force on the casing held over the step with the
  // bed force (the tether_drag effect); the mole books its work with the bed's in W_ext.
  double step(mole::MoleState& ms, double f_extra = 0.0);
  // Pinning (lateral_load.hpp): from now on the casing's lateral position is a degree of freedom under
  // the load; its velocity starts from the bed's pose of the casing (0 after insertion; a resumed run's
  // checkpointed value).  Without it (or with load.force = 0) x stays where it is, as before.
  void set_lateral_load(const LateralLoad& load);
  double lateral_velocity() const { return vx_; }
  // The arm re-pressed (mole.lateral_load_repress): its contact point moves to the casing's present x,
  // so it presses with F_L from here (lateral_load.hpp: F_scoop(x) = max(0, F_L - k_s (x - x_wall))).
  void repress_at_casing() { lat_.x_wall = bed_.pose(casing_).x; }
  double scoop_x_wall() const { return lat_.x_wall; }
  // N (slice): the scoop's present load on the hull, F_scoop(x) of lateral_load.hpp (0 when not pinned)
  double scoop_load() const;
  // The runner's rest phase (docs/coupling.md): the lateral velocity decays as the grains' do,
  // v_x *= exp(-gamma dt) after each step (0 = off).
  void set_lateral_damping(double gamma) { lat_gamma_ = gamma; }
  double last_force_x() const { return fx_last_; }  // N (slice), the grains' step-averaged x force
  // Put the casing at the mole's position/velocity (after start_stroke or external edits).
  void sync(const mole::MoleState& ms);
  double last_force() const { return f_last_; }
  double bed_work() const;  // J, work of the grains on the casing so far (bed-side accumulator)
  double y_of(double z_c) const { return y_ref_ - z_c; }
  double y_ref() const { return y_ref_; }
  // The bed's frame was lifted by dy (the moving window, granular/bed_extend.hpp): the casing, lifted
  // with the grains, keeps its z_c.
  void lift(double dy) { y_ref_ += dy; }

 private:
  Bed& bed_;
  std::size_t casing_;
  mole::MoleIntegrator& mole_;
  double y_ref_ = 0.0;
  double f_last_ = 0.0;
  LateralLoad lat_;      // off unless set_lateral_load
  double vx_ = 0.0;      // m/s, lateral velocity of the casing (pinning only)
  double lat_gamma_ = 0.0;  // 1/s, set_lateral_damping
  double fx_last_ = 0.0;
};

}  // namespace molesim::coupling
