# Run by pvpython (ParaView's own Python): open DIR/results.xmf with every XDMF reader ParaView offers and
# check what each reads against what molesim stored in DIR/results.h5 (read with h5py): the time steps, and
# at every time the disc blocks (points, one vertex cell per disc, radius, velocity, contact_force and id, value
# by value, so their ranges too) and the outline polygons.
#   1. the reader a user gets with File > Open, i.e. paraview.simple.OpenDataFile (Xdmf3ReaderS in 5.11);
#   2. the legacy "XDMF Reader" (XDMFReader, the Xdmf 2 library), and the Xdmf3 readers Xdmf3ReaderT and
#      Xdmf3ReaderS when the default was not that one already.
# A file that only one of them reads fails here: the JOIN functions of earlier versions were read by the legacy
# reader alone, the Xdmf3 readers showed 0 points ("Skipping unrecognized array type").
# Usage: pvpython pv_check_xdmf.py DIR [expected number of series]
import os
import sys

import h5py
import numpy as np
from paraview import servermanager as sm
from paraview import simple
from vtkmodules.util.numpy_support import vtk_to_numpy

out = os.path.abspath(sys.argv[1])
want_series = int(sys.argv[2]) if len(sys.argv) > 2 else 1
xmf = os.path.join(out, "results.xmf")
VTK_POLY_VERTEX, VTK_POLYGON = 2, 7
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAILED:", what)
    return cond


# ---- what molesim stored
f = h5py.File(os.path.join(out, "results.h5"), "r")
series = []  # (parent path, snapshots group)
f.visititems(lambda name, obj: series.append((name.rsplit("/snapshots", 1)[0], obj))
             if isinstance(obj, h5py.Group) and name.split("/")[-1] == "snapshots" else None)
check(len(series) == want_series, f"{len(series)} snapshot series in results.h5, expected {want_series}")
snaps = [g[k] for _, g in series for k in sorted(g, key=int)]
stored_times = sorted({float(s.attrs["t"]) for s in snaps})
n_outlines = sum(1 for s in snaps if s["outline_x"].shape[0] >= 4)
print(f"results.h5: {len(series)} series, {len(snaps)} snapshots at {len(stored_times)} times, "
      f"{sum(s['x'].shape[0] for s in snaps)} discs in all, {n_outlines} outlines")


def blocks_of(data):
    """(name or None, dataset) of every leaf; the legacy reader and Xdmf3ReaderT name them "discs", "discs[1]",
    ..., Xdmf3ReaderS gives no names."""
    out = []
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        md = it.GetCurrentMetaData()
        name = md.Get(data.NAME()).split("[")[0] if md is not None and md.Has(data.NAME()) else None
        out.append((name, it.GetCurrentDataObject()))
        it.GoToNextItem()
    return out


def kind(b):
    if b.GetPointData().GetArray("radius") is not None:
        return "discs"
    if b.GetNumberOfCells() == 1 and b.GetCellType(0) == VTK_POLYGON:
        return "penetrator"
    return None


def point_array(b, name):
    a = b.GetPointData().GetArray(name)
    return None if a is None else vtk_to_numpy(a)


def check_discs(label, s, b):
    """Every value of block b against the stored snapshot s."""
    n = s["x"].shape[0]
    x, y = s["x"][:], s["y"][:]
    pts = vtk_to_numpy(b.GetPoints().GetData())
    z = s["z"][:] if "z" in s else np.zeros(n)  # 3D beds store z (and vz); 2D points lie in z = 0
    ok = check(np.array_equal(pts, np.column_stack([x, y, z])), f"{label}: points differ from the stored (x, y, z)")
    ok &= check(b.GetNumberOfCells() == n, f"{label}: {b.GetNumberOfCells()} cells for {n} discs")
    types = vtk_to_numpy(b.GetCellTypesArray()) if b.GetNumberOfCells() else np.array([])
    ok &= check(np.all(types == VTK_POLY_VERTEX), f"{label}: cell types {sorted(set(types.tolist()))}, expected VTK_POLY_VERTEX (2)")
    conn = vtk_to_numpy(b.GetCells().GetConnectivityArray())
    ok &= check(np.array_equal(conn, np.arange(n)), f"{label}: the vertex cells are not the discs 0..{n - 1}, one each")
    for name, want in [("radius", s["r"][:]), ("contact_force", s["force"][:]), ("id", s["id"][:]),
                       ("velocity", np.column_stack([s["vx"][:], s["vy"][:], s["vz"][:] if "vz" in s else np.zeros(n)]))]:
        got = point_array(b, name)
        if not check(got is not None, f"{label}: no point array {name}"):
            ok = False
            continue
        ok &= check(got.shape == want.shape, f"{label}: {name} has shape {got.shape}, stored {want.shape}")
        ok &= check(got.shape == want.shape and np.array_equal(got, want), f"{label}: {name} differs from the stored values")
        if name != "id":  # what the colour map shows
            rng = b.GetPointData().GetArray(name).GetRange(-1 if name == "velocity" else 0)
            w = np.linalg.norm(want, axis=1) if name == "velocity" else want
            ok &= check(np.allclose(rng, (w.min(), w.max()), rtol=1e-12, atol=0),
                        f"{label}: {name} range {rng} vs stored {w.min(), w.max()}")
    return ok


def check_reader(label, reader):
    times = np.array(reader.TimestepValues, dtype=float).ravel()
    print(f"{label}: {len(times)} time steps {times.min() if len(times) else 'none'} .. {times.max() if len(times) else ''} s")
    check(len(times) == len(stored_times) and np.allclose(times, stored_times, rtol=0, atol=1e-12),
          f"{label}: time steps {times.tolist()} differ from the stored snapshot times {stored_times}")
    checked = outlines = points = cells = 0
    for t in stored_times:
        reader.UpdatePipeline(t)
        blocks = blocks_of(sm.Fetch(reader))
        here = [s for s in snaps if float(s.attrs["t"]) == t]
        discs, pens = [], []
        for name, b in blocks:
            k = kind(b)
            check(k is not None, f"{label}: t = {t}: a block with {b.GetNumberOfPoints()} points and {b.GetNumberOfCells()} "
                  f"cells that is neither discs nor an outline polygon")
            check(name is None or k is None or name == k, f"{label}: t = {t}: block named {name!r} holds {k}")
            (discs if k == "discs" else pens if k == "penetrator" else []).append(b)
        check(len(discs) == len(here), f"{label}: t = {t}: {len(discs)} disc blocks, {len(here)} stored snapshots")
        want_pens = [s for s in here if s["outline_x"].shape[0] >= 4]
        check(len(pens) == len(want_pens), f"{label}: t = {t}: {len(pens)} outline polygons, {len(want_pens)} stored")
        # order-free: match each stored snapshot to the block holding its points
        for s in here:
            n = s["x"].shape[0]
            xy = np.column_stack([s["x"][:], s["y"][:]])
            match = [b for b in discs if b.GetNumberOfPoints() == n and np.array_equal(vtk_to_numpy(b.GetPoints().GetData())[:, :2], xy)]
            if not check(len(match) >= 1, f"{label}: t = {t}: no block with the {n} discs of {s.name}"):
                continue
            if check_discs(f"{label}: {s.name}", s, match[0]):
                checked += 1
                points += match[0].GetNumberOfPoints()
                cells += match[0].GetNumberOfCells()
        # the outline: one polygon through the stored points (the last stored one repeats the first)
        for s in want_pens:
            m = s["outline_x"].shape[0]
            ring = np.column_stack([s["outline_x"][: m - 1], s["outline_y"][: m - 1], s["outline_xyz"][: m - 1, 2]])
            found = False
            for p in pens:
                c = p.GetCell(0)
                ids = [c.GetPointId(i) for i in range(c.GetNumberOfPoints())]
                got = vtk_to_numpy(p.GetPoints().GetData())[ids] if ids else np.zeros((0, 3))
                found |= got.shape == ring.shape and np.array_equal(got, ring)
            if check(found, f"{label}: t = {t}: no polygon through the {m - 1} outline points of {s.name}"):
                outlines += 1
    print(f"{label}: {checked} of {len(snaps)} snapshots as stored ({points} points, {cells} vertex cells), "
          f"{outlines} of {n_outlines} outline polygons")
    check(checked == len(snaps), f"{label}: not every stored snapshot read as stored")
    check(outlines == n_outlines, f"{label}: not every stored outline read as stored")


# 1. the default: what File > Open gives a user
default = simple.OpenDataFile(xmf)
if check(default is not None, "OpenDataFile found no reader for results.xmf"):
    default_name = default.GetXMLName()
    check_reader(f"default reader (OpenDataFile: {default_name})", default)
    simple.Delete(default)
else:
    default_name = None
# 2. every other XDMF reader ParaView offers
for name, make in [("XdmfReader", lambda: simple.XDMFReader(FileNames=[xmf])),
                   ("Xdmf3ReaderT", lambda: simple.Xdmf3ReaderT(FileName=[xmf])),
                   ("Xdmf3ReaderS", lambda: simple.Xdmf3ReaderS(FileName=[xmf]))]:
    if name == default_name:
        continue
    r = make()
    check_reader(name + (" (legacy XDMF Reader)" if name == "XdmfReader" else ""), r)
    simple.Delete(r)

if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("every ParaView XDMF reader reads every snapshot as stored")
