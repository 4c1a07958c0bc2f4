#pragma once
// The bed a run starts from: read from bed.file, loaded from the cache, or built (deposition +
// relaxation) and cached; settled under the effects that change its equilibrium; a body placed in it.
#include <cstddef>
#include <string>

#include "granular/deposition.hpp"
#include "granular/model.hpp"
#include "coupling/bed.hpp"
#include "granular/state.hpp"
#include "io/results.hpp"
#include "scenarios/scenario.hpp"

namespace molesim::runs {

// Read the scenario's bed.file (when set), else build (deposit + relax) or load the scenario's bed.  The cache key covers every bed, material and
// rotation parameter and the seed; directory: $MOLESIM_CACHE, else $XDG_CACHE_HOME/molesim, else
// ~/.cache/molesim.
granular::BedState make_bed(const scenarios::Scenario& sc, io::BedInfo* info = nullptr, bool verbose = false);
std::string bed_cache_key(const scenarios::Scenario& sc);

// Relax the (cached, effect-free) bed again under the effects that change its static equilibrium
// (settle_needed, scenarios/setup.hpp), with the bed.relax_* criterion (granular::relax, standard
// wall, bounded by bed.relax_max_time), before any body is placed.  Returns false (bed untouched)
// when no such effect is on.
bool settle_under_effects(const scenarios::Scenario& sc, granular::BedState& bed, granular::RelaxReport* report = nullptr);

// Half-width (m) of the window around a body's x in which the local free surface (granular::
// free_surface_near: the mean of the highest disc tops in 5 mm bins) is taken: the depth zero of
// impacts and of the mole's insertion depth alike (docs/physics.md, "Depth zero").
inline constexpr double kSurfaceHalfWidth = 0.025;

// Place a body centred at x_frac*width, moving down at `speed`, by its first touch with the bed: the
// height at which its outline (circle, or polygon in its current orientation) moving straight down
// first touches a grain (granular::first_touch_height, exact, periodic in x).  from_surface = false
// (the paper's placement): its lowest point `gap` above that first-touch point (gap = 0: touching,
// zero overlap); from_surface = true (a lab's release height): `gap` above the local mean free surface,
// raised to the first-touch height if a grain reaches higher.  Returns the body index; also the local
// free surface (depth zero, kSurfaceHalfWidth) and the height of the body's lowest point at first touch.
std::size_t place_body(granular::BedState& s, const granular::BedModel& m, const granular::Body& b,
                       double x_frac, double gap, double speed, double* surface_y, bool from_surface = false,
                       double* touch_y = nullptr);

// 3D (bed.dimension = 3, the LAMMPS engine): the LAMMPS data file of the scenario's bed of spheres.
// bed.file when set; else the bed cache's file for the scenario's key (make_bed builds it there when it
// is missing, or always with bed.cache = false).
std::string bed3d_file(const scenarios::Scenario& sc);

// 3D placement: a body of revolution about the vertical axis through (x_frac W, W/2), by its first touch
// with the spheres of a frame (granular::first_touch_height of the meridian profile at each sphere's
// horizontal distance from the axis) and the local mean free surface (the mean of the highest sphere
// tops in square bins of max(5 mm, 2 r_max) within kSurfaceHalfWidth of the axis); as place_body.
// the local mean free surface of a 3D frame about the vertical axis through (x0, z0)
double free_surface_3d(const coupling::BedFrame& fr, double W, double x0, double z0);
coupling::BodyPose place_body_3d(const coupling::BedFrame& fr, const granular::BedModel& m, const granular::Body& b,
                                 double x_frac, double gap, double speed, double* surface_y, bool from_surface,
                                 double* touch_y);

}  // namespace molesim::runs
