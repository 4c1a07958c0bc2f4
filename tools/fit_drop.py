#!/usr/bin/python3
"""Calibration of the sand's contact constants (k, eta_n, eta_t) on the steel-ball drop (paper Sec. 3.2).

The paper fitted by hand ("no formal fitting method"); we make the search explicit: a coarse grid over
the three constants around the paper's values, each point one `molesim impact` of
scenarios/drop_steel_ball.toml, scored by |final depth - 22 mm|.  Every point builds (or reuses) its own
bed, because the bed is relaxed with the same contact law.  Results go to DIR/fit.json.

usage: tools/fit_drop.py OUTDIR [--k 1e3,1.5e3] [--eta-n 1e4] [--eta-t 8e3,1.2e4]
"""
import argparse, itertools, json, os, subprocess, sys

ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--k", default="1e3")
ap.add_argument("--eta-n", default="1e4")
ap.add_argument("--eta-t", default="8e3")
ap.add_argument("--target", type=float, default=0.022)
ap.add_argument("--binary", default=os.path.join(os.path.dirname(__file__), "..", "build", "molesim"))
a = ap.parse_args()
root = os.path.join(os.path.dirname(__file__), "..")
os.makedirs(a.out, exist_ok=True)
rows = []
for k, en, et in itertools.product(a.k.split(","), a.eta_n.split(","), a.eta_t.split(",")):
    d = os.path.join(a.out, f"k{k}_en{en}_et{et}")
    cmd = [a.binary, "impact", os.path.join(root, "scenarios/drop_steel_ball.toml"), "--out", d, "--quiet",
           "--no-plot", "--set", f"material.k={k}", "--set", f"material.eta_n={en}", "--set", f"material.eta_t={et}"]
    subprocess.run(cmd, check=True)
    s = json.load(open(os.path.join(d, "summary.json")))
    row = {"k": float(k), "eta_n": float(en), "eta_t": float(et), "final_depth_m": s["final_depth_m"],
           "max_depth_m": s["max_depth_m"], "miss_m": abs(s["final_depth_m"] - a.target), "wall_s": s["wall_s"]}
    rows.append(row)
    print(json.dumps(row), flush=True)
rows.sort(key=lambda r: r["miss_m"])
fit = os.path.join(a.out, "fit.json")
with open(fit + ".tmp", "w") as f:  # temporary + rename: never a half-written fit.json
    json.dump({"target_m": a.target, "points": rows, "best": rows[0]}, f, indent=2)
os.replace(fit + ".tmp", fit)
print("best:", json.dumps(rows[0]))
