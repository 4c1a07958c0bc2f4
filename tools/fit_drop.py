#!/usr/bin/python3
"""Calibration of the sand's contact constants on the steel-ball drop (paper Sec. 3.2), on an ENSEMBLE of beds.

The paper fitted by hand ("no formal fitting method"); we make the search explicit and repeatable.  One
`molesim impact` of scenarios/drop_steel_ball.toml per (bed seed, k, eta_n, eta_t), scored by the
ensemble mean of the final depth against the lab's 22 +- 1 mm.

Beds: one relaxed bed per (seed, k), built (or taken from the cache) by `molesim export-bed` with the
scenario's own relaxation and written to a CSV, then read by every impact of that (seed, k) with
bed.file, so the impacts that vary eta_n or eta_t start from the same packings and the ensemble spread
over the seeds is the packing's.  The beds are relaxed with the scenario's eta_t and eta_n (not the
point's): a fit of the impact's law on a sand prepared one way.  CAVEAT (docs/calibration.md): a bed
relaxed with another eta_t is another packing (eta_t = 1.06e3 packs the drop bed 0.6-1.0 mm denser than
8e3, and the ball then stops ~2.5 mm shallower), so this fit is NOT that of a run whose bed is relaxed
with the fitted law.  A different k is a different bed (its overlaps scale with 1/k).

Output: DIR/fit.json (every point; per parameter set the mean, standard deviation and standard error of
the final depth over the seeds; the linear fit of the mean depth against eta_t, where several eta_t
are given, with the eta_t that gives the target and its uncertainty), printed as it goes.

usage: tools/fit_drop.py OUTDIR [--seeds 1,2,3,4] [--k 1e3] [--eta-n 1e4] [--eta-t 8e3] [--jobs 2]
                         [--threads 1] [--set key=value ...]
"""
import argparse, concurrent.futures as cf, itertools, json, math, os, statistics, subprocess, sys

ap = argparse.ArgumentParser()
ap.add_argument("out")
ap.add_argument("--seeds", default="1,2,3,4")
ap.add_argument("--k", default="1e3")
ap.add_argument("--eta-n", default="1e4")
ap.add_argument("--eta-t", default="8e3")
ap.add_argument("--target", type=float, default=0.022)
ap.add_argument("--jobs", type=int, default=2, help="runs side by side")
ap.add_argument("--threads", type=int, default=1, help="run.threads of each run (the relaxation's thread count is part of a bed)")
ap.add_argument("--set", action="append", default=[], help="further scenario overrides for every run")
ap.add_argument("--binary", default=os.path.join(os.path.dirname(__file__), "..", "build", "molesim"))
a = ap.parse_args()
root = os.path.join(os.path.dirname(__file__), "..")
scenario = os.path.join(root, "scenarios/drop_steel_ball.toml")
os.makedirs(os.path.join(a.out, "beds"), exist_ok=True)
seeds, ks, ens, ets = (x.split(",") for x in (a.seeds, a.k, a.eta_n, a.eta_t))
common = ["--set", f"run.threads={a.threads}"] + [x for s in a.set for x in ("--set", s)]


def bed(seed, k):
    path = os.path.join(a.out, "beds", f"seed{seed}_k{k}.csv")
    if not os.path.exists(path):
        subprocess.run([a.binary, "export-bed", scenario, "--format", "csv", "--out", path, "-q",
                        "--set", f"bed.seed={seed}", "--set", f"material.k={k}"] + common, check=True)
    return path


def impact(seed, k, en, et):
    d = os.path.join(a.out, f"seed{seed}_k{k}_en{en}_et{et}")
    if not os.path.exists(os.path.join(d, "summary.json")):
        subprocess.run([a.binary, "impact", scenario, "--out", d, "--quiet", "--no-plot",
                        "--set", f"bed.file={bed(seed, k)}", "--set", f"bed.seed={seed}", "--set", f"material.k={k}",
                        "--set", f"material.eta_n={en}", "--set", f"material.eta_t={et}"] + common, check=True)
    s = json.load(open(os.path.join(d, "summary.json")))
    row = {"seed": int(seed), "k": float(k), "eta_n": float(en), "eta_t": float(et), "final_depth_m": s["final_depth_m"],
           "max_depth_m": s["max_depth_m"], "first_touch_depth_m": s["first_touch_depth_m"], "stopped": s["stopped"],
           "wall_s": s["wall_s"]}
    print(json.dumps(row), flush=True)
    return row


# the beds first (one per (seed, k), side by side), then every impact
with cf.ThreadPoolExecutor(a.jobs) as ex:
    list(ex.map(lambda sk: bed(*sk), itertools.product(seeds, ks)))
    rows = list(ex.map(lambda p: impact(*p), itertools.product(seeds, ks, ens, ets)))

sets = []
for k, en, et in itertools.product(ks, ens, ets):
    d = [r["final_depth_m"] for r in rows if (r["k"], r["eta_n"], r["eta_t"]) == (float(k), float(en), float(et))]
    sd = statistics.stdev(d) if len(d) > 1 else float("nan")
    sets.append({"k": float(k), "eta_n": float(en), "eta_t": float(et), "n": len(d), "mean_m": statistics.fmean(d),
                 "std_m": sd, "stderr_m": sd / math.sqrt(len(d)), "miss_m": abs(statistics.fmean(d) - a.target)})
out = {"target_m": a.target, "seeds": [int(s) for s in seeds], "points": rows, "sets": sets}

# the eta_t fit, per (k, eta_n) with >= 2 eta_t: least squares of the per-seed depths on ln(eta_t) (the
# depth falls by about the same amount per halving of eta_t), eta_t* where the line meets the target; its
# standard error by the delta method from the fit's covariance (residuals over the seeds and eta_t),
# and the eta_t range over which the line is within the lab's +-1 mm
fits = []
for k, en in itertools.product(ks, ens):
    pts = [(math.log(r["eta_t"]), r["final_depth_m"]) for r in rows if (r["k"], r["eta_n"]) == (float(k), float(en))]
    if len({x for x, _ in pts}) < 2:
        continue
    n = len(pts)
    mx = sum(x for x, _ in pts) / n
    my = sum(y for _, y in pts) / n
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    slope = sum((x - mx) * (y - my) for x, y in pts) / sxx
    icpt = my - slope * mx
    res = [y - (icpt + slope * x) for x, y in pts]
    s2 = sum(e * e for e in res) / (n - 2) if n > 2 else float("nan")
    var_b = s2 / sxx
    x0 = (a.target - icpt) / slope
    # var(x0) for x0 = (T - a - b mx_shift): line written about mx, y = my + b (x - mx)
    var_x0 = (s2 / n + (x0 - mx) ** 2 * var_b) / slope ** 2
    sx0 = math.sqrt(var_x0)
    fits.append({"k": float(k), "eta_n": float(en), "slope_m_per_ln_eta_t": slope, "intercept_m": icpt,
                 "residual_std_m": math.sqrt(s2), "eta_t_at_target": math.exp(x0),
                 "eta_t_1sigma": [math.exp(x0 - sx0), math.exp(x0 + sx0)],
                 "eta_t_lab_band": sorted(math.exp((a.target + d - icpt) / slope) for d in (-1e-3, 1e-3))})
out["eta_t_fits"] = fits
fit = os.path.join(a.out, "fit.json")
with open(fit + ".tmp", "w") as f:  # temporary + rename: never a half-written fit.json
    json.dump(out, f, indent=2)
os.replace(fit + ".tmp", fit)
for s in sets:
    print(f"k={s['k']:g} eta_n={s['eta_n']:g} eta_t={s['eta_t']:g}: final depth {1e3 * s['mean_m']:.2f} "
          f"+- {1e3 * s['stderr_m']:.2f} mm (std {1e3 * s['std_m']:.2f} mm over {s['n']} beds)")
for f in fits:
    print(f"k={f['k']:g} eta_n={f['eta_n']:g}: eta_t = {f['eta_t_at_target']:.4g} 1/s (1 sigma {f['eta_t_1sigma'][0]:.4g}..{f['eta_t_1sigma'][1]:.4g}) gives "
          f"{1e3 * a.target:g} mm; the lab's +-1 mm spans eta_t {f['eta_t_lab_band'][0]:.4g}..{f['eta_t_lab_band'][1]:.4g}")
