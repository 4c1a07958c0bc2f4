#!/usr/bin/python3
"""The LAMMPS engine against the native engine (issue 16, item 2; docs/lammps.md "The LAMMPS engine").

Impacts: one bed (1,500 discs, 6 cm, built and relaxed by molesim, then handed to each engine), a 6.1 mm disc of
11.2 g at 3.6 m/s, 0.3 s, for two laws LAMMPS has: Eq. 3/4 with the viscous tangential law (gran/hooke)
and the spring law with rotation (gran/hooke/history, fix nve/sphere disc).  Both engines then run the
same discrete model (damping always, cap mu |F_n|, projected spring frame, standard wall, velocity
Verlet, the body contacts by the same function), so they may differ by round-off only, which the bed's
chaos amplifies.  Two tests per law:
  1. identity: over the first 20 ms the depth agrees to 1e-8 m (measured: the first difference above
     1e-12 m comes at 22.6 ms; a wrong force, sign, pose or step order is off by far more at once);
  2. the whole trajectory: max |depth difference| native vs LAMMPS <= 2 x LAMMPS's own dt sensitivity,
     max |depth(dt) - depth(dt/3)| on the LAMMPS engine (the issue's criterion; factor 2 as in
     bench/compare_lammps).
The hammer: 3 strokes of the HP3 preset on a 6,000-disc bed under the spring law, every stroke to rest
on both engines, the first 10 ms of stroke 1 identical to 1e-8 m and every stroke's depth within 2x
LAMMPS's own dt/3 sensitivity (+ 0.05 mm).
And the engine's refusals: a law LAMMPS has not got (the paper's loading-only damping) and a study it
cannot run (the tip study's wall contrast, whose probes read the native discs) each give one line naming
the key, exit 2, and no --out directory.
Exit 0 pass, 1 fail, 77 skip (this molesim was built without LAMMPS).
Usage: engine_compare.py MOLESIM OUTDIR
"""
import json
import os
import subprocess
import sys

import h5py
import numpy as np

SCENARIO = """[run]
dt = 2e-5
integrator = "verlet"
duration = 0.3
sample_every = 2e-4
snapshots = 1
plot = false
threads = 1
stop_speed = 0.0
[bed]
width = 0.06
particles = 1500
bottom = "standard"
[material]
damping = "always"
friction_cap = "absolute"
spring_frame = "projected"
[penetrator]
shape = "disc"
radius = 0.0061
mass = 0.0112
speed = 3.6
"""
HAMMER = """[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false
[bed]
width = 0.1
particles = 6000
bottom = "standard"
relax_max_time = 1.0
[material]
tangential = "spring"
spring_frame = "projected"
damping = "always"
friction_cap = "absolute"
[mole]
length = 0.12
initial_depth = 0.05
settle_time = 0.03
[hammer]
strokes = 3
stroke_max_time = 0.5
rest_damping = 60.0
snapshot_every = 0
"""
LAWS = {
    "viscous": [],
    "spring+rotation": ["--set", "material.tangential=spring", "--set", "effects.rotation.enabled=true"],
}


def run(molesim, scen, out, extra, command="impact"):
    cmd = [molesim, command, scen, "--out", out, "-q"] + extra
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode == 2 and "built without LAMMPS" in p.stderr:
        print("skip: " + p.stderr.strip())
        sys.exit(77)
    if p.returncode != 0:
        print(f"FAIL: {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
        sys.exit(1)
    with h5py.File(os.path.join(out, "results.h5"), "r") as f:
        g = "trajectory" if command == "impact" else "series"
        t, z = f[g + "/t"][:], f[g + ("/depth" if command == "impact" else "/z_casing")][:]
    with open(os.path.join(out, "summary.json")) as fh:
        s = json.load(fh)
    return t, z, s


def refused(molesim, out, args, words):
    target = os.path.join(out, "refused")
    p = subprocess.run([molesim] + args + ["--out", target, "-q"], capture_output=True, text=True)
    lines = p.stderr.strip().splitlines()
    good = p.returncode == 2 and len(lines) == 1 and all(w in lines[0] for w in words) and not os.path.exists(target)
    print(f"refusal {' '.join(args[:1] + args[2:])}: exit {p.returncode}, {lines[:2]} {'pass' if good else 'FAIL'}")
    return good


def hammer(molesim, out):
    """The 3-stroke hammer (HP3 preset, spring law, a 6,000-disc bed): each stroke to rest on both engines;
    the casing's z over the first 10 ms of stroke 1 agrees to 1e-8 m (measured: 1e-12 m is passed 2.6 ms
    into stroke 1 and 1e-9 m at 17.6 ms, the bed's chaos amplifying round-off), and every stroke's depth agrees
    within 2x LAMMPS's own dt/3 sensitivity (the largest per-stroke depth difference dt vs dt/3) plus
    0.05 mm."""
    scen = os.path.join(out, "engine_compare_hammer.toml")
    with open(scen, "w") as fh:
        fh.write(HAMMER)
    tn, zn, sn = run(molesim, scen, os.path.join(out, "hammer_native"), [], "hammer")
    tl, zl, sl = run(molesim, scen, os.path.join(out, "hammer_lammps"), ["--set", "bed.engine=lammps"], "hammer")
    _, _, s3 = run(molesim, scen, os.path.join(out, "hammer_lammps_dt3"),
                   ["--set", "bed.engine=lammps", "--set", f"run.dt={2e-5 / 3!r}"], "hammer")
    t0 = tn[0]
    early_n, early_l = tn <= t0 + 0.010, tl <= t0 + 0.010
    if early_n.sum() != early_l.sum() or np.max(np.abs(tn[early_n] - tl[early_l])) > 1e-9:
        print("FAIL hammer: the two engines sampled stroke 1 at different times")
        return False
    ident = float(np.max(np.abs(zn[early_n] - zl[early_l])))
    dn = [x["depth_m"] for x in sn["strokes"]]
    dl = [x["depth_m"] for x in sl["strokes"]]
    d3 = [x["depth_m"] for x in s3["strokes"]]
    rest = all(x["at_rest"] for x in sn["strokes"] + sl["strokes"])
    if not (len(dn) == len(dl) == len(d3) == 3):
        print(f"FAIL hammer: strokes {len(dn)}, {len(dl)}, {len(d3)} (want 3 each)")
        return False
    sens = max(abs(a - b) for a, b in zip(dl, d3))
    diff = max(abs(a - b) for a, b in zip(dn, dl))
    p1, p2 = ident <= 1e-8, diff <= 2.0 * sens + 5e-5
    print(f"hammer (3 strokes): depth per stroke native {[round(x * 1e3, 3) for x in dn]} mm, LAMMPS "
          f"{[round(x * 1e3, 3) for x in dl]} mm, LAMMPS dt/3 {[round(x * 1e3, 3) for x in d3]} mm; all at rest: {rest}; "
          f"stroke 1's first 10 ms max |z_c diff| {ident:.2e} m (limit 1e-8) {'pass' if p1 else 'FAIL'}; "
          f"max |depth diff| {diff * 1e3:.3f} mm vs dt/3 sensitivity {sens * 1e3:.3f} mm (limit 2x + 0.05 mm) "
          f"{'pass' if p2 else 'FAIL'}; run wall {sn['run_wall_s']:.1f} s native, {sl['run_wall_s']:.1f} s LAMMPS")
    return p1 and p2 and rest


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    scen = os.path.join(out, "engine_compare.toml")
    with open(scen, "w") as fh:
        fh.write(SCENARIO)
    ok = True
    run(molesim, scen, os.path.join(out, "probe"), ["--set", "bed.engine=lammps", "--set", "run.duration=1e-4"])  # skips without LAMMPS
    ok &= refused(molesim, out, ["impact", scen, "--set", "bed.engine=lammps", "--set", "material.damping=loading"],
                  ["material.damping", "loading", "allowed: 'always'"])
    ok &= refused(molesim, out, ["tips", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scenarios", "tip_study.toml"), "--set", "bed.engine=lammps",
                   "--set", "tips.wall_contrast=true"],
                  ["tips.wall_contrast", "true", "allowed: false"])
    for law, extra in LAWS.items():
        tag = law.replace("+", "_")
        tn, zn, sn = run(molesim, scen, os.path.join(out, tag + "_native"), extra)
        tl, zl, sl = run(molesim, scen, os.path.join(out, tag + "_lammps"), extra + ["--set", "bed.engine=lammps"])
        t3, z3, _ = run(molesim, scen, os.path.join(out, tag + "_lammps_dt3"),
                        extra + ["--set", "bed.engine=lammps", "--set", f"run.dt={2e-5 / 3!r}"])
        if len(tn) != len(tl) or np.max(np.abs(tn - tl)) > 1e-9:
            print(f"FAIL {law}: the two engines sampled different times ({len(tn)} vs {len(tl)} samples)")
            ok = False
            continue
        d = np.abs(zn - zl)
        early = tn <= 0.020
        ident = float(np.max(d[early]))
        sens = float(np.max(np.abs(zl - np.interp(tl, t3, z3))))
        whole = float(np.max(d))
        p1 = ident <= 1e-8
        p2 = whole <= 2.0 * sens
        ok = ok and p1 and p2
        print(f"{law}: native max depth {sn['max_depth_m'] * 1e3:.4f} mm, LAMMPS {sl['max_depth_m'] * 1e3:.4f} mm; "
              f"0-20 ms max |diff| {ident:.2e} m (limit 1e-8) {'pass' if p1 else 'FAIL'}; whole 0.3 s {whole * 1e3:.4f} mm "
              f"vs LAMMPS dt/3 sensitivity {sens * 1e3:.4f} mm (limit 2x) {'pass' if p2 else 'FAIL'}; "
              f"wall {sn['impact_wall_s']:.2f} s native, {sl['impact_wall_s']:.2f} s LAMMPS")
    ok &= hammer(molesim, out)
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
