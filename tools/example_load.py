#!/usr/bin/python3
"""Load a molesim results.h5 with h5py and print its main numbers (see docs/hdf5.md).

Usage:  python3 tools/example_load.py OUT_DIR_OR_results.h5
"""
import os
import sys

import h5py
import numpy as np


def text(v):
    """String attributes may come back as str or bytes depending on the h5py version."""
    return v.decode() if isinstance(v, bytes) else str(v)


def show_impact(g, indent=""):
    """One impact group: the file root (`impact`), /tips/<name> or /wall_contrast/<bottom>."""
    tr = g["trajectory"]
    t, depth, vel = tr["t"][:], tr["depth"][:], tr["velocity"][:]
    print(f"{indent}{text(g.attrs['name'])}: final depth {1e3 * g.attrs['final_depth_m']:.2f} mm, "
          f"max {1e3 * g.attrs['max_depth_m']:.2f} mm, at rest at t = {g.attrs['stop_time_s']:.4f} s, "
          f"bottom {text(g.attrs['bottom'])}")
    print(f"{indent}  {t.size} samples over {t[-1]:.4f} s, peak speed {np.max(np.abs(vel)):.2f} m/s, "
          f"peak grain force {np.max(tr['force'][:]):.2f} N")
    snaps = sorted(g["snapshots"].keys(), key=int)
    if snaps:
        last = g["snapshots"][snaps[-1]]
        speed = np.hypot(last["vx"][:], last["vy"][:])
        print(f"{indent}  {len(snaps)} snapshots; last at t = {last.attrs['t']:.4f} s: "
              f"{last['x'].size} discs, fastest {speed.max():.3f} m/s")
    if "probes" in g:
        vy = g["probes/vy"][:]                       # shape (samples, probes)
        for p, d in enumerate(g["probes/depth"][:]):
            print(f"{indent}  probe {1e3 * d:.0f} mm below the tip: min vy {vy[:, p].min():+.3f} m/s")


def main(path):
    if os.path.isdir(path):
        path = os.path.join(path, "results.h5")
    with h5py.File(path, "r") as f:
        command = text(f.attrs["command"])
        print(f"{path}: command = {command}")
        # the fully resolved scenario (TOML text): e.g. the bed width
        import tomllib
        scenario = tomllib.loads(text(f.attrs["scenario"]))
        print(f"bed width {scenario['bed']['width']} m, {scenario['bed']['particles']} discs")
        if command == "impact":
            show_impact(f)
        elif command == "tips":
            for name in f["tips"]:
                show_impact(f["tips"][name], "  ")
            if "wall_contrast" in f:
                for bottom in f["wall_contrast"]:
                    show_impact(f["wall_contrast"][bottom], "  wall contrast ")
        else:
            f.visit(print)  # anything else: list every group and dataset


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
