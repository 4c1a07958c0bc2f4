#!/usr/bin/python3
"""LAMMPS's own contact models on the LAMMPS engine (lammps.pair = "granular", docs/lammps.md "LAMMPS's own
contact models"), and the tether drag on a free body there.

The bed and disc of engine_compare.py (1,500 discs, a 6.1 mm disc of 11.2 g at 3.6 m/s), 0.06 s:
  1. pair granular = the same law: hooke k eta_n + damping mass_velocity + linear_nohistory (x_gamma_t =
     eta_t / eta_n) is Eq. 3 (always) + Eq. 4 (cap mu |F_n|), so its disc follows the gran/hooke engine's and
     the native engine's to round-off: 1e-8 m over the first 20 ms (a wrong coefficient is off by far more).
     The spring law (linear_history, whose spring is projected and rescaled to its length) against the
     native engine's spring_frame = "rotating": the same, 1e-8 m over 20 ms.  Not compared: the spring law
     with rotation, where pair granular's torque arm is r - delta/2 (molesim's and gran/hooke's: r).
  2. rolling sds (lammps.rolling_mu = 0.3, with rotation): a torque resisting the grains' rolling makes the
     bed stronger, so the disc stops shallower than with rotation and no rolling resistance, by more than
     2x LAMMPS's own dt/3 sensitivity of that run (the difference is the effect, not chaos).
  3. the tether drag (effects.tether_drag, 0.5 N) on the free disc, now on the LAMMPS engine: the same
     trajectory as the native engine's, 1e-8 m over 20 ms, and shallower than without it.
  4. refusals, one line naming the key, exit 2: rolling without rotation, pair granular on the native
     engine, pair granular with the projected spring frame.
Exit 0 pass, 1 fail, 77 skip (built without LAMMPS).  Usage: engine_pair_granular.py MOLESIM OUTDIR
"""
import os
import subprocess
import sys

import h5py
import numpy as np

SCENARIO = """[run]
dt = 2e-5
integrator = "verlet"
duration = 0.06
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
[penetrator]
shape = "disc"
radius = 0.0061
mass = 0.0112
speed = 3.6
"""
LAMMPS = ["--set", "bed.engine=lammps"]
GRANULAR = LAMMPS + ["--set", "lammps.pair=granular"]
SPRING = ["--set", "material.tangential=spring", "--set", "material.spring_frame=rotating"]
ROT = ["--set", "effects.rotation.enabled=true"]
DRAG = ["--set", "effects.tether_drag.enabled=true", "--set", "effects.tether_drag.force=0.5"]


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
        return f["trajectory/t"][:], f["trajectory/depth"][:]


def same(a, b, what):
    (ta, za), (tb, zb) = a, b
    if len(ta) != len(tb) or np.max(np.abs(ta - tb)) > 1e-9:
        print(f"FAIL {what}: different sample times")
        return False
    early = ta <= 0.020
    d = float(np.max(np.abs(za[early] - zb[early])))
    good = d <= 1e-8
    print(f"{what}: 0-20 ms max |depth diff| {d:.2e} m (limit 1e-8) {'pass' if good else 'FAIL'}")
    return good


def refused(molesim, scen, out, extra, words):
    target = os.path.join(out, "refused")
    p = subprocess.run([molesim, "impact", scen, "--out", target, "-q"] + extra, capture_output=True, text=True)
    lines = p.stderr.strip().splitlines()
    good = p.returncode == 2 and len(lines) == 1 and all(w in lines[0] for w in words) and not os.path.exists(target)
    print(f"refusal {' '.join(extra)}: exit {p.returncode}, {lines[:2]} {'pass' if good else 'FAIL'}")
    return good


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    scen = os.path.join(out, "pair_granular.toml")
    with open(scen, "w") as fh:
        fh.write(SCENARIO)
    r = lambda tag, extra: run(molesim, scen, os.path.join(out, tag), extra)  # noqa: E731
    ok = True
    gran = r("gran", LAMMPS)
    granular = r("granular", GRANULAR)
    native = r("native", [])
    ok &= same(granular, gran, "viscous law: pair granular vs gran/hooke")
    ok &= same(granular, native, "viscous law: pair granular vs the native engine")
    ok &= same(r("granular_spring", GRANULAR + SPRING), r("native_spring", SPRING), "spring law: pair granular vs native (rotating frame)")
    # rolling resistance: shallower than without it, beyond the run's own dt/3 sensitivity
    t0, z0 = r("rot", GRANULAR + ROT)
    t3, z3 = r("rot_dt3", GRANULAR + ROT + ["--set", f"run.dt={2e-5 / 3!r}"])
    t1, z1 = r("roll", GRANULAR + ROT + ["--set", "lammps.rolling_mu=0.3"])
    sens = abs(z0[-1] - np.interp(t0[-1], t3, z3))
    gain = z0[-1] - z1[-1]
    good = gain > 2.0 * sens
    print(f"rolling sds mu_roll 0.3: final depth {z1[-1] * 1e3:.3f} mm vs {z0[-1] * 1e3:.3f} mm without "
          f"(shallower by {gain * 1e3:.3f} mm; dt/3 sensitivity {sens * 1e3:.3f} mm, limit 2x) {'pass' if good else 'FAIL'}")
    ok &= good
    # the tether drag on a free body, LAMMPS engine vs native
    drag_l = r("drag_lammps", LAMMPS + DRAG)
    ok &= same(drag_l, r("drag_native", DRAG), "tether drag 0.5 N: LAMMPS engine vs native")
    good = drag_l[1][-1] < gran[1][-1]
    print(f"tether drag: final depth {drag_l[1][-1] * 1e3:.3f} mm vs {gran[1][-1] * 1e3:.3f} mm without {'pass' if good else 'FAIL'}")
    ok &= good
    ok &= refused(molesim, scen, out, GRANULAR + ["--set", "lammps.rolling_mu=0.3"], ["lammps.rolling_mu", "effects.rotation.enabled = true"])
    ok &= refused(molesim, scen, out, ["--set", "lammps.pair=granular"], ["lammps.pair", "bed.engine = 'lammps'"])
    ok &= refused(molesim, scen, out, GRANULAR + ["--set", "material.tangential=spring", "--set", "material.spring_frame=projected"],
                  ["spring_frame", "allowed: 'rotating'"])
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
