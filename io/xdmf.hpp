#pragma once
// XDMF descriptor of a results file, so ParaView opens the bed snapshots directly, through time.
//
// Every group named `snapshots` in the file (docs/hdf5.md: an impact's, each tip's, a hammering
// run's) becomes one temporal collection named after its parent ("impact", "cone60",
// "wall_contrast/standard", "hammer", ...).  Each snapshot is a spatial collection of two grids:
//   discs       the disc centres as points (Polyvertex, z = 0) with point attributes
//               radius (m), velocity (vector vx, vy, 0; m/s) and contact_force (|F|, N), and id;
//   penetrator  the penetrator's or casing's outline as one polygon.
// The descriptor only points into results.h5 (no data copied): XDMF 2 with JOIN functions to make
// (x, y, 0) from the stored x and y.  Read it with ParaView's "XDMF Reader" (the Xdmf 2 reader; the
// Xdmf3 readers of ParaView 5.11 read neither X_Y_Z geometry from HDF5 nor the JOIN function).
#include <string>

namespace molesim::io {

// Scan the complete HDF5 file `h5_path` and write `xmf_path` (temporary name + rename).  Returns the
// number of snapshot series described; writes nothing when the file holds none.
int write_xdmf(const std::string& h5_path, const std::string& xmf_path);

}  // namespace molesim::io
