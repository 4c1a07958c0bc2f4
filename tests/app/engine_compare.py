#!/usr/bin/python3
"""The LAMMPS engine against the native engine (issue 16, item 2; docs/lammps.md "The LAMMPS engine").

One bed (1,500 discs, 6 cm, built and relaxed by molesim, then handed to each engine), a 6.1 mm disc of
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
And the engine's refusals: a law LAMMPS has not got (the paper's loading-only damping) and a command
the engine does not run yet (hammer) each give one line naming the key, exit 2, and no --out directory.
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
LAWS = {
    "viscous": [],
    "spring+rotation": ["--set", "material.tangential=spring", "--set", "effects.rotation.enabled=true"],
}


def run(molesim, scen, out, extra):
    cmd = [molesim, "impact", scen, "--out", out, "-q"] + extra
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode == 2 and "built without LAMMPS" in p.stderr:
        print("skip: " + p.stderr.strip())
        sys.exit(77)
    if p.returncode != 0:
        print(f"FAIL: {' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
        sys.exit(1)
    with h5py.File(os.path.join(out, "results.h5"), "r") as f:
        t, z = f["trajectory/t"][:], f["trajectory/depth"][:]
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
    ok &= refused(molesim, out, ["hammer", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scenarios", "hammering.toml"), "--set", "bed.engine=lammps"],
                  ["bed.engine", "lammps", "allowed: 'native'"])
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
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
