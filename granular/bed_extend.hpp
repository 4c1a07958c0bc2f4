#pragma once
// Extending a bed below its bottom (the hammer's moving window, runs/hammer.cpp, docs/coupling.md
// "Long runs: the bed follows the mole").
//
// Why a mirror: a packing cut by a plane leaves discs straddling the cut, so a slab pasted against any
// cut overlaps or gaps by up to a disc radius.  The bottom wall is the one plane no disc crosses.  The
// bottom slab S (discs whose lowest point lies at most L above the wall, y + r <= y_b + L) mirrored about
// the wall plane is a packing of the same density and size mix whose top face is the mirror of S's
// bottom face: laid under the old bottom, every old bottom disc meets its own image at the old wall's
// plane (overlap 2 delta_w where it overlapped the wall by delta_w), and no other pair overlaps more.
// Everything (discs and bodies) is then lifted by L so that the wall stays at y_b and the images fill
// [y_b, y_b + L); an image's lowest point is at least y_b (it came from y + r <= y_b + L), so none
// overlaps the wall, and the images of S's rough top face leave gaps of up to a diameter above it:
// the caller lets the bed settle on a standard wall and freezes the absorbing wall's static reaction
// again (runs/hammer.cpp).  The images' stress grows upward where the column's grows downward (a
// mirror does not mirror gravity): a mismatch of at most the slab's own weight, gamma L.
//
// State: images get new ids (id_count(s), ... in the order of their originals' ids, so a pair keeps
// its orientation), velocities mirrored (vy, theta, omega change sign), the pair springs inside S copied
// with the sign changed (a mirror reverses the tangent: xi' = -xi), no wall springs (the old bottom
// layer left the wall; the images have none yet) and no frozen wall reaction (0 for every disc until
// the caller freezes it).  surface_y rises by L.  Returns the number of discs added.
#include <cstddef>

#include "granular/state.hpp"

namespace molesim::granular {

std::size_t extend_below(BedState& s, double wall_y, double L);

}  // namespace molesim::granular
