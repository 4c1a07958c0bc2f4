#!/usr/bin/python3
"""Figures of a molesim diagnosis (tools/plot.py draws those of the run commands).

Usage:  /usr/bin/python3 tools/plot_diagnosis.py DIR
        DIR holds diagnosis.json and diagnosis.h5 (written by `molesim diagnose`)

Writes DIR/residual_map.png (RMS residual over noise per observable x phase x depth band, the
significant cells framed) and DIR/overlays.png (per condition: measured depth, the calibrated
baseline and the best candidate; residuals below).  Prints each path written; exit 0 if both
were written, 1 otherwise.
"""
import json
import os
import sys

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

try:
    import h5py
except ImportError:  # pragma: no cover
    h5py = None


def residual_map(d, j):
    cells = j["cells"]
    obs = sorted({c["observable"] for c in cells})
    phases = []
    for c in cells:
        if c["phase"] not in phases:
            phases.append(c["phase"])
    order = ["approach", "entry", "penetration", "arrest", "rebound/collapse",
             "early strokes", "middle strokes", "late strokes"]
    phases.sort(key=lambda p: order.index(p) if p in order else 99)
    bands = sorted({tuple(c["depth_band_m"]) for c in cells})
    fig, axes = plt.subplots(1, len(obs), figsize=(4.2 * len(obs) + 1.5, 3.6), squeeze=False)
    vmax = max(3.0, max(c["rms_over_noise"] for c in cells))
    for a, o in zip(axes[0], obs):
        m = np.full((len(bands), len(phases)), np.nan)
        for c in cells:
            if c["observable"] != o:
                continue
            i, k = bands.index(tuple(c["depth_band_m"])), phases.index(c["phase"])
            m[i, k] = c["rms_over_noise"]
            a.text(k, i, "%.1f" % c["rms_over_noise"], ha="center", va="center", fontsize=8,
                   color="white" if c["rms_over_noise"] > 0.6 * vmax else "black")
            if c["significant"]:
                a.add_patch(Rectangle((k - 0.5, i - 0.5), 1, 1, fill=False, lw=2.5, ec="red"))
        im = a.imshow(m, origin="upper", aspect="auto", cmap="viridis", vmin=0, vmax=vmax)
        a.set_xticks(range(len(phases)))
        a.set_xticklabels(phases, rotation=30, ha="right", fontsize=8)
        a.set_yticks(range(len(bands)))
        a.set_yticklabels(["%.0f-%.0f mm" % (1e3 * b[0], 1e3 * b[1]) for b in bands], fontsize=8)
        a.set_title("%s: RMS residual / noise (red: significant)" % o, fontsize=9)
        a.grid(False)
        fig.colorbar(im, ax=a, fraction=0.05)
    fig.suptitle("where the calibrated model departs from the data (verdict: %s)" % j["verdict"], fontsize=10)
    fig.tight_layout()
    p = os.path.join(d, "residual_map.png")
    fig.savefig(p, dpi=150)
    plt.close(fig)
    return p


def overlays(d, j):
    best = j["ranking"][0]["effect"] if j.get("ranking") and j["verdict"] == "effect" else None
    with h5py.File(os.path.join(d, "diagnosis.h5"), "r") as f:
        names = [n for n in f]
        fig, axes = plt.subplots(2, len(names), figsize=(4.2 * len(names), 5.6), squeeze=False,
                                 gridspec_kw={"height_ratios": [3, 1.4]}, sharex="col")
        for k, n in enumerate(names):
            g = f[n]
            t, data, base, bst = (np.asarray(g[x]) for x in ("t", "data", "baseline", "best"))
            a, r = axes[0][k], axes[1][k]
            a.plot(1e3 * t, 1e3 * data, ".", ms=2.5, color="0.3", label="data")
            a.plot(1e3 * t, 1e3 * base, "-", color="tab:blue", label="calibrated baseline")
            r.plot(1e3 * t, 1e3 * (data - base), "-", color="tab:blue")
            if best:
                a.plot(1e3 * t, 1e3 * bst, "-", color="tab:red", label="with %s" % best)
                r.plot(1e3 * t, 1e3 * (data - bst), "-", color="tab:red")
            a.invert_yaxis()
            a.set_title(n, fontsize=9)
            a.set_ylabel("depth (mm)")
            r.axhline(0, color="k", lw=0.6)
            r.set_ylabel("data - model (mm)")
            r.set_xlabel("t (ms)")
            if k == 0:
                a.legend(loc="lower left")
        fig.tight_layout()
        p = os.path.join(d, "overlays.png")
        fig.savefig(p, dpi=150)
        plt.close(fig)
    return p


def main(argv):
    if len(argv) != 2:
        print("usage: plot_diagnosis.py DIR", file=sys.stderr)
        return 2
    d = argv[1]
    if h5py is None:
        print("h5py is not installed: no plots", file=sys.stderr)
        return 1
    try:
        with open(os.path.join(d, "diagnosis.json")) as fh:
            j = json.load(fh)
    except (OSError, ValueError) as e:
        print("cannot read diagnosis.json: %s" % e, file=sys.stderr)
        return 1
    n = 0
    for fn in (residual_map, overlays):
        try:
            print(fn(d, j))
            n += 1
        except Exception as e:  # report, keep the other figure
            print("%s failed: %s: %s" % (fn.__name__, type(e).__name__, e), file=sys.stderr)
    return 0 if n == 2 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
