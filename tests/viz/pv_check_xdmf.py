# Run by pvpython (ParaView's own Python): open DIR/results.xmf with ParaView's XDMF reader and check
# what ParaView reads against what molesim stored in DIR/results.h5 (read with h5py): the time steps,
# the number of points and cells of every snapshot, the attribute ranges, and the outline polygon.
# Usage: pvpython pv_check_xdmf.py DIR [expected number of series]
import os
import sys

import h5py
import numpy as np
from paraview import servermanager as sm
from paraview.simple import XDMFReader

out = os.path.abspath(sys.argv[1])
want_series = int(sys.argv[2]) if len(sys.argv) > 2 else 1
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAILED:", what)


def close(a, b, rel=1e-9):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-300)


f = h5py.File(os.path.join(out, "results.h5"), "r")
series = []  # (parent path, sorted snapshot groups)
f.visititems(lambda name, obj: series.append((name.rsplit("/snapshots", 1)[0], obj))
             if isinstance(obj, h5py.Group) and name.split("/")[-1] == "snapshots" else None)
check(len(series) == want_series, f"{len(series)} snapshot series in results.h5, expected {want_series}")

reader = XDMFReader(FileNames=[os.path.join(out, "results.xmf")])
times = np.array(reader.TimestepValues, dtype=float).ravel()
stored = sorted({float(g[k].attrs["t"]) for _, g in series for k in g})
print(f"ParaView: {len(times)} time steps {times[0]:.4g} .. {times[-1]:.4g} s; stored {len(stored)}")
check(len(times) == len(stored) and np.allclose(times, stored, rtol=0, atol=1e-12), "time steps differ from the stored snapshot times")

checked = 0
for t in stored:
    reader.UpdatePipeline(t)
    data = sm.Fetch(reader)
    blocks = {}
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        # ParaView names the blocks "discs", "discs[1]", ...
        blocks.setdefault(it.GetCurrentMetaData().Get(data.NAME()).split("[")[0], []).append(it.GetCurrentDataObject())
        it.GoToNextItem()
    # the stored snapshots at this time, one per series whose snapshot times include t
    snaps = [g[k] for _, g in series for k in g if float(g[k].attrs["t"]) == t]
    discs = blocks.get("discs", [])
    check(len(discs) == len(snaps), f"t = {t}: {len(discs)} disc blocks, {len(snaps)} stored snapshots")
    # order-free comparison: match each block to the stored snapshot with the same point count and radius sum
    for s in snaps:
        n = s["x"].shape[0]
        r, speed, force = s["r"][:], np.hypot(s["vx"][:], s["vy"][:]), s["force"][:]
        match = [b for b in discs if b.GetNumberOfPoints() == n and close(
            float(np.sum([b.GetPointData().GetArray("radius").GetValue(i) for i in range(0, n, max(1, n // 50))])),
            float(np.sum(r[::max(1, n // 50)])))]
        check(len(match) >= 1, f"t = {t}: no ParaView block with the {n} discs of {s.name}")
        if not match:
            continue
        b = match[0]
        pd = b.GetPointData()
        check(b.GetNumberOfCells() == n, f"{s.name}: {b.GetNumberOfCells()} vertex cells for {n} discs")
        check(b.GetCellType(0) == 2, f"{s.name}: cell type {b.GetCellType(0)}, expected VTK_POLY_VERTEX (2)")
        lo, hi = pd.GetArray("radius").GetRange(0)
        check(close(lo, r.min()) and close(hi, r.max()), f"{s.name}: radius range {lo, hi} vs stored {r.min(), r.max()}")
        v = pd.GetArray("velocity")
        check(v.GetNumberOfComponents() == 3, f"{s.name}: velocity has {v.GetNumberOfComponents()} components")
        vmag = v.GetRange(-1)
        check(close(vmag[1], speed.max(), 1e-7) and close(vmag[0], speed.min(), 1e-6) or speed.max() == 0.0,
              f"{s.name}: |velocity| range {vmag} vs stored {speed.min(), speed.max()}")
        check(v.GetRange(2) == (0.0, 0.0) or v.GetRange(2) == (-0.0, -0.0), f"{s.name}: velocity has a z component")
        fr = pd.GetArray("contact_force").GetRange(0)
        check(close(fr[0], force.min()) and close(fr[1], force.max()), f"{s.name}: contact_force range {fr} vs {force.min(), force.max()}")
        bx = b.GetBounds()
        check(close(bx[0], s["x"][:].min()) and close(bx[3], s["y"][:].max()) and bx[4] == bx[5] == 0.0,
              f"{s.name}: bounds {bx} vs stored x, y")
        checked += 1
    for p in blocks.get("penetrator", []):
        check(p.GetNumberOfCells() == 1 and p.GetCellType(0) == 7, "penetrator is not one VTK_POLYGON (7)")
        m = p.GetCell(0).GetNumberOfPoints()
        check(m >= 3, f"outline polygon with {m} points")

print(f"checked {checked} disc snapshots against results.h5")
check(checked == sum(len(g) for _, g in series), "not every stored snapshot was checked")
if failures:
    print(f"{len(failures)} check(s) failed")
    sys.exit(1)
print("ParaView reads every snapshot as stored")
