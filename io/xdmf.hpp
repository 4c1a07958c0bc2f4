#pragma once
// XDMF descriptor of a results file, so ParaView opens the bed snapshots directly, through time.
//
// Every group named `snapshots` in the file (docs/hdf5.md: an impact's, each tip's, a hammering
// run's) becomes one temporal collection named after its parent ("impact", "cone60",
// "wall_contrast/standard", "hammer", ...).  Each snapshot is a spatial collection of two grids:
//   discs       the disc centres as points (Polyvertex, z = 0) with point attributes
//               radius (m), velocity (vector vx, vy, 0; m/s) and contact_force (|F|, N), and id;
//   penetrator  the penetrator's or casing's outline as one polygon.
// The descriptor only points into results.h5 (no data copied), with plain HDF DataItems that every XDMF
// reader of ParaView 5.11 takes as they are: the legacy "XDMF Reader" and the Xdmf3 readers, Xdmf3ReaderS
// (the one File > Open picks for .xmf) and Xdmf3ReaderT.  Coordinates and velocities come from the
// snapshots' (n, 3) datasets xyz / vxyz / outline_xyz (z = 0), the vertex cells from vertex_cells.
// Earlier descriptors made (x, y, 0) from the x and y columns with XDMF 2 JOIN functions, which only the
// legacy reader evaluates: the Xdmf3 readers skipped them ("Skipping unrecognized array type") and showed
// an empty scene.  tests/app/viz/pv_check_xdmf.py checks all three readers against the HDF5 data.
#include <string>

namespace molesim::io {

// Scan the complete HDF5 file `h5_path` and write `xmf_path` (temporary name + rename).  Returns the
// number of snapshot series described; writes nothing when the file holds none.
int write_xdmf(const std::string& h5_path, const std::string& xmf_path);

}  // namespace molesim::io
