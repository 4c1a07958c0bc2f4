#pragma once
// results.h5 layouts of the run records (docs/hdf5.md).
#include <H5Cpp.h>

#include <vector>

#include "io/results.hpp"

namespace molesim::io {

// g/trajectory/{t,depth,velocity,force,tip_depth}, g/probes, g/snapshots/<k>/..., attributes.
void write_impact(H5::Group& g, const ImpactResult& r);
// g/strokes, g/ledger, g/series, g/snapshots.
void write_hammer(H5::Group& g, const HammerResult& r);
// g/snapshots/<k>/{x,y,r,vx,vy,force,id,outline_x,outline_y} and, for ParaView's readers, the same as
// {xyz,vxyz,outline_xyz} (n x 3, z = 0) and vertex_cells (0..n-1); attribute t (docs/hdf5.md).
void write_snapshots(H5::Group& g, const std::vector<Snapshot>& snaps);

}  // namespace molesim::io
