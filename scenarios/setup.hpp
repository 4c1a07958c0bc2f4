#pragma once
// From a validated Scenario to the physics objects: no physics here, only translation (and the
// checks of a scenario that need no bed).
#include <string>

#include "coupling/lammps_bed.hpp"
#include "coupling/mole_coupler.hpp"
#include "granular/deposition.hpp"
#include "granular/model.hpp"
#include "granular/state.hpp"
#include "granular/timestep.hpp"
#include "mole/three_mass.hpp"
#include "mole/tip.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::scenarios {

// with_effects = false: the model of the cached bed (no candidate effect but rotation).
granular::BedModel bed_model(const Scenario& sc, bool with_effects = true);
double mean_disc_mass(const Scenario& sc);  // kg, number-weighted over the two species
// The one slice thickness of the bed, the mole and every projectile (coupling/mole_coupler.hpp,
// docs/physics.md "One slice"): b_i = m_i / (rho_s pi r_i^2) for the two species (bed.small_*,
// bed.large_*, rho_s = material.grain_density) and b their mean weighted by each species' share of the
// bed's mass (number fraction x disc mass).  m.
struct SliceThickness {
  double small = 0.0, large = 0.0, b = 0.0;
};
SliceThickness slice_thickness(const Scenario& sc);
// The slice fraction f of the [penetrator] (3D value = slice value / f): a disc stands for a ball of
// diameter 2 R (coupling::sphere_fraction), a tip for a cylinder of its base width
// (coupling::cylinder_fraction); 1 with penetrator.mass_mode = "slice" (a 2D experiment: no 3D body).
double penetrator_fraction(const Scenario& sc);
granular::DepositionParams deposition_params(const Scenario& sc);
granular::Integrator integrator(const Scenario& sc);
mole::TipSpec tip_spec(const Scenario& sc);  // of [penetrator]
// A tip of the given shape/angle/width with the [penetrator] ogive parameters.
mole::TipSpec tip_spec(const Scenario& sc, const std::string& shape, double angle_deg, double base_width);
// The penetrator of the [penetrator] section, with the effects on bodies (tether_drag, hull_friction).
granular::Body penetrator_body(const Scenario& sc);
granular::Body penetrator_shape(const Scenario& sc);  // the same with the [penetrator] keys only, no effect
// The mole's casing (coupling::make_casing_body) with the effects on bodies: hull_friction replaces
// geo's hull and tip friction; tether_drag sets its drag (3D), which the hammering run applies.
granular::Body casing_body(const Scenario& sc, const coupling::CasingGeometry& geo, double slice_mass);
// The three-mass mole of [mole] (3D values), with the effects on the mole (hammer_restitution).
mole::MoleParams mole_params(const Scenario& sc);
// Is an effect on that changes the bed's static equilibrium (its unit's changes_bed_equilibrium,
// scenarios/effects/)?  The runners then settle the cached bed under the effects (runs/bed.hpp,
// settle_under_effects).
bool settle_needed(const Scenario& sc);
// Height (body frame) of the penetrator's lowest point below its origin (> 0), and the reference
// point offset: depth is measured at the base (tips) or at the lowest point (discs).
double lowest_point_offset(const granular::Body& b);



// The settings of one impact run, read from the keys once (runs/impact.cpp reads no key).
struct ImpactSpec {
  double dt = 0.0, duration = 0.0, sample_every = 0.0;        // run.dt, run.duration, run.sample_every (s)
  double stop_speed = 0.0, stop_window = 0.0;                 // run.stop_speed (m/s), run.stop_window (s)
  long snapshots = 0;                                         // run.snapshots
  granular::Integrator integrator = granular::Integrator::RK4;  // run.integrator
  double x_frac = 0.5, gap = 0.0, speed = 0.0;                // penetrator.x (of the width), .gap (m), .speed (m/s)
  double slice_thickness = 0.0, slice_fraction = 1.0;         // b (m) and the penetrator's f (slice_thickness(), penetrator_fraction())
  bool gap_from_surface = false;                              // penetrator.gap_from = "surface"
  bool disc = false;                                          // penetrator.shape = "disc"
  long probes = 0;                                            // tips.probes (the Fig. 7 probes, when asked for)
  double probe_spacing = 0.0;                                 // tips.probe_spacing (m)
  std::string bottom;                                         // bed.bottom, as the result's label
};
ImpactSpec impact_spec(const Scenario& sc);

// The settings of one hammering run (the [mole] geometry and placement, the [hammer] stroke
// schedule and rest criteria), read from the keys once (runs/hammer.cpp reads no key).  The 3D
// mechanism is mole_params(); the tip is mole_tip().
struct HammerSpec {
  double slice_thickness = 0.0, diameter = 0.0, length = 0.0;  // b (slice_thickness()), mole.diameter, .length (m)
  double hull_mu = 0.0, tip_mu = 0.0, k_factor = 0.0;         // mole.hull_mu, mole.tip_mu, penetrator.k_factor
  double initial_depth = 0.0, clearance = 0.0;                 // mole.initial_depth, mole.clearance (m)
  double settle_time = 0.0;                                    // mole.settle_time (s)
  long particles = 0;                                          // bed.particles (for messages)
  double dt = 0.0;                                             // run.dt (s)
  granular::Integrator integrator = granular::Integrator::RK4;   // run.integrator
  long strokes = 0, snapshot_every = 0;                        // hammer.strokes, hammer.snapshot_every
  double sample_every = 0.0;                                   // hammer.sample_every (s)
  double stroke_max_time = 0.0, min_stroke_time = 0.0;         // hammer.stroke_max_time, .min_stroke_time (s)
  double rest_speed = 0.0, rest_window = 0.0, rest_tolerance = 0.0;  // hammer.rest_speed (m/s), .rest_window (s), .rest_tolerance
  double rest_damping = 0.0, wait = 0.0;                        // hammer.rest_damping (1/s), hammer.wait (s)
  bool rest_quench = false;                                    // hammer.rest_solver = "quench"
  bool rest_start_casing = false;                              // hammer.rest_start = "casing"
  long series_every = 1;                                       // hammer.series_every
  bool window = false;                                         // hammer.window (the bed follows the mole)
  double window_margin = 0.0, window_shift = 0.0, window_settle = 0.0;  // hammer.window_margin, _shift (m), _settle (s)
  // pinning (coupling/lateral_load.hpp): mole.lateral_load (N, 3D), .lateral_load_height (m, informational),
  // .lateral_load_mu, .lateral_load_vreg (m/s), .lateral_load_stiffness (N/m, 3D)
  double lateral_load = 0.0, lateral_load_height = 0.0, lateral_load_mu = 0.0, lateral_load_vreg = 0.0;
  double lateral_load_stiffness = 0.0;
  long lateral_load_repress = 0;  // mole.lateral_load_repress: strokes between the arm's re-presses (0 = never)
};
HammerSpec hammer_spec(const Scenario& sc);
// The mole's tip: mole.tip, mole.tip_angle_deg, base width mole.diameter, the [penetrator] ogive keys.
mole::TipSpec mole_tip(const Scenario& sc);

// Checks that need no bed, done before the (possibly minutes long) bed build: run.dt against Eq. 9
// and the integrator's stability limit for the scenario's grains and penetrator, and the penetrator's
// shape.  InputError naming the key, value and allowed range.
void preflight(const Scenario& sc);

// Which engine runs the grains (bed.engine), and its checks for `command` ("impact", "tips", "hammer",
// ...; "" for the checks that do not depend on it): bed.dimension, a LAMMPS engine built in, a command
// and a model it can run; with ranks > 1 (the processes of `mpirun -np K` sharing one LAMMPS bed,
// coupling::set_lammps_domains), a bed wide enough for that many domains.  Throws InputError
// (one line naming the key, its value and what is allowed).
enum class BedEngine { Native, Lammps };
BedEngine bed_engine(const Scenario& sc);
// The grains' pair law on the LAMMPS engine (lammps.*: LAMMPS's gran styles or its own pair granular).
coupling::LammpsGrainLaw lammps_law(const Scenario& sc);
void engine_preflight(const Scenario& sc, const std::string& command, int ranks = 1);


}  // namespace molesim::scenarios
