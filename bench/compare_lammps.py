#!/usr/bin/python3
"""Helper of bench/compare_lammps: writes the LAMMPS input (`input`) and reports the comparison (`report`).

Contact law conversion (molesim's Eq. 3/4 with material.damping=always -> LAMMPS gran/hooke):
  molesim  F_n = k d + m_r eta_n v_n                 LAMMPS  F_n = kn d - m_eff gamma_n v_n (v_n < 0 approaching)
           F_t = min(mu F_n, m_r eta_t |v_t|)                F_t = min(xmu |F_n|, m_eff gamma_t |v_t|), dampflag = 1
  with m_r = m_eff = m_i m_j / (m_i + m_j) in both (the wall: m_r = m_i), hence
  kn = k [N/m], kt = 0 (gran/hooke keeps no tangential spring; kt is unused), gamma_n = eta_n [1/s],
  gamma_t = eta_t [1/s], xmu = mu, dampflag = 1.  These are 2D forces on discs in both codes: no
  thickness enters because LAMMPS's Hookean gran styles use k and gamma as given, independent of
  radius, and the masses are identical (the data file's density is chosen so that LAMMPS's
  mass = density * 4/3 pi r^3 equals our 3D-equivalent disc mass; checked below with write_dump).
  One difference remains: the Coulomb cap of a contact whose total normal force is tensile (the
  dashpot pulls at the end of unloading) is mu |F_n| in LAMMPS, 0 in molesim (mu max(F_n, 0)).
The bottom: LAMMPS fix wall/gran hooke with the same coefficients at y = 0 == molesim's standard wall.
The projectile: one sphere atom of its own type (same pair coefficients, since the bench's
penetrator.k_factor = 1 and penetrator.mu = material.mu), x force zeroed (molesim: vertical motion),
no rotation anywhere (fix nve, not nve/sphere: molesim's rotation effect is off).
"""
import argparse
import json
import math
import re
import statistics
import sys
import tomllib
from pathlib import Path


def fail(msg, code=3):
    print("compare_lammps: " + msg, file=sys.stderr)
    sys.exit(code)


def data_header(path):
    atoms = types = None
    with open(path) as f:
        next(f)
        for line in f:
            t = line.split()
            if t[-2:] == ["atom", "types"]:
                types = int(t[0])
            elif t[-1:] == ["atoms"]:
                atoms = int(t[0])
            if line.startswith("Atoms"):
                break
    if not atoms or not types:
        fail(f"{path}: no 'atoms' / 'atom types' header")
    return atoms, types


def cmd_input(a):
    sc = tomllib.load(open(a.scenario, "rb"))
    mat, pen, bed, run = sc["material"], sc["penetrator"], sc["bed"], sc["run"]
    # the cases gran/hooke cannot represent: refuse rather than compare unequal physics
    enabled = [k for k, v in sc.get("effects", {}).items() if isinstance(v, dict) and v.get("enabled")]
    if enabled:
        fail("effects enabled in the bench scenario (" + ", ".join(enabled) + "): gran/hooke has none of them")
    if pen["shape"] != "disc" or pen["motion"] != "vertical":
        fail("the bench projectile must be a disc moving vertically")
    if pen["k_factor"] != 1.0 or pen["mu"] != mat["mu"]:
        fail("gran/hooke has one set of coefficients: needs penetrator.k_factor = 1 and penetrator.mu = material.mu")
    if run["integrator"] != "verlet":
        fail("LAMMPS integrates with velocity Verlet: the bench must use run.integrator = verlet")
    atoms, types = data_header(a.data)
    k, en, et, mu = mat["k"], mat["eta_n"], mat["eta_t"], mat["mu"]
    law = f"{k!r} 0.0 {en!r} {et!r} {mu!r} 1"
    text = f"""# LAMMPS input written by bench/compare_lammps.py from {a.scenario}
# molesim's bench (material.damping=always, bed.bottom=standard) as LAMMPS gran/hooke; conversion in the .py header
units           si
dimension       2
atom_style      sphere
atom_modify     map array
boundary        p m p
processors      * 1 1
read_data       {a.data}
neighbor        {bed['skin']!r} multi
comm_modify     mode multi vel yes
neigh_modify    delay 0 every 1 check yes collection/type 2 1*{types - 1} {types}
pair_style      gran/hooke {law}
pair_coeff      * *
timestep        {run['dt']!r}
group           proj type {types}
fix             integ all nve
fix             grav all gravity {bed['gravity']!r} vector 0 -1 0
fix             floor all wall/gran hooke {law} yplane 0.0 NULL
fix             vertical proj setforce 0.0 NULL 0.0
fix             twod all enforce2d
variable        py equal y[{atoms}]
fix             traj all print 10 "$(step) ${{py}}" file ${{traj}} screen no
write_dump      all custom ${{masses}} id type mass radius modify format float %.17g
thermo          {a.steps}
run             {a.steps}
"""
    Path(a.out, "in.bench").write_text(text)


LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def lammps_rate(log):
    m = LOOP.search(Path(log).read_text())
    if not m:
        fail(f"{log}: no 'Loop time' line (LAMMPS did not finish)")
    loop, procs, steps, atoms = float(m[1]), int(m[2]), int(m[3]), int(m[4])
    # discs only (atoms - the projectile), as molesim's particle_steps_per_s counts bed discs
    return (atoms - 1) * steps / loop, procs, loop


def read_traj_lammps(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    return [int(r[0]) for r in rows], [float(r[1]) for r in rows]


def cmd_report(a):
    import h5py
    import numpy as np
    out = Path(a.out)
    sc = tomllib.load(open(out / "bench.toml", "rb"))
    dt = sc["run"]["dt"]
    r_small = min(sc["bed"]["small_radius"], sc["bed"]["large_radius"])
    res = {"steps": a.steps, "dt_s": dt, "pairs": a.pairs, "cores": {}}
    ok = True
    # ---- masses: LAMMPS's (write_dump) against ours (CSV export), bit for bit
    ours = {}
    with open(a.csv) as f:
        rows = [l for l in f if not l.startswith("#")]
    cols = rows[0].strip().split(",")
    for l in rows[1:]:
        v = dict(zip(cols, l.strip().split(",")))
        ours[int(v["id"]) + 1] = float(v["mass_kg"])
    same = worst = 0.0
    text = (out / "masses_lammps.txt").read_text()
    if "ITEM: ATOMS id type mass radius" not in text:
        fail("masses_lammps.txt: not a write_dump of id type mass radius")
    lam = [l.split() for l in text.split("ITEM: ATOMS id type mass radius", 1)[1].splitlines() if l.strip()]
    for t in lam:
        i, m = int(t[0]), float(t[2])
        if i in ours:
            same += m == ours[i]
            worst = max(worst, abs(m / ours[i] - 1.0))
    print(f"masses: {int(same)} of {len(ours)} discs identical to the last bit in LAMMPS (max rel. difference {worst:.1e})")
    res["masses_identical"] = int(same)
    res["masses_max_rel_diff"] = worst
    if worst > 1e-12:
        ok = False
        print("FAIL: LAMMPS's masses differ from molesim's (density convention)")
    # ---- throughput, A B A B
    print(f"\n{'cores':>5} {'pair':>4} {'LAMMPS Mps/s':>13} {'molesim Mps/s':>14} {'ratio':>7}")
    for c in a.cores.split():
        lr, mr, ratios = [], [], []
        for p in range(1, a.pairs + 1):
            l, procs, _ = lammps_rate(out / f"lammps_{c}c_{p}.log")
            s = json.loads((out / f"molesim_{c}c_{p}" / "summary.json").read_text())
            m = s["particle_steps_per_s"]
            if s["steps"] != a.steps or s["threads"] != int(c) or procs != int(c):
                fail(f"pair {p}, {c} cores: runs disagree on steps/threads ({s['steps']}, {s['threads']}, {procs} procs)")
            lr.append(l)
            mr.append(m)
            ratios.append(m / l)
            print(f"{c:>5} {p:>4} {l / 1e6:13.2f} {m / 1e6:14.2f} {m / l:7.2f}")
        res["cores"][c] = {"lammps_particle_steps_per_s": lr, "molesim_particle_steps_per_s": mr, "ratios": ratios,
                           "median_lammps": statistics.median(lr), "median_molesim": statistics.median(mr),
                           "median_ratio": statistics.median(ratios), "particles": s["particles"]}
        print(f"{c:>5} {'med':>4} {statistics.median(lr) / 1e6:13.2f} {statistics.median(mr) / 1e6:14.2f} "
              f"{statistics.median(ratios):7.2f}   <- molesim / LAMMPS, median of {a.pairs} pairs")
    # ---- the projectile trajectory: depth below the start, LAMMPS vs molesim
    g = h5py.File(out / "molesim_trajectory" / "results.h5", "r")["trajectory"]
    tm, dm = g["t"][:], g["depth"][:] - g["depth"][0]
    print(f"\ntrajectory: depth difference |LAMMPS - molesim|, tolerance {a.tol_mm} mm over the first {a.check_ms} ms "
          f"(small-grain radius {1e3 * r_small:.2f} mm)")
    res["trajectory"] = {"tolerance_mm": a.tol_mm, "check_ms": a.check_ms, "runs": {}}
    for c in a.cores.split():
        for p in range(1, a.pairs + 1):
            steps, y = read_traj_lammps(out / f"traj_lammps_{c}c_{p}.txt")
            n = min(len(steps), len(tm))
            tl = np.array(steps[:n]) * dt
            if np.max(np.abs(tl - tm[:n])) > 1e-3 * dt:
                fail("trajectory samples of LAMMPS and molesim are not at the same times")
            dl = y[0] - np.array(y[:n])
            diff = np.abs(dl - dm[:n])
            win = tl <= a.check_ms * 1e-3 + 0.5 * dt
            dwin, dall = 1e3 * diff[win].max(), 1e3 * diff.max()
            passed = dwin <= a.tol_mm
            ok &= bool(passed)
            res["trajectory"]["runs"][f"{c}c_{p}"] = {"max_diff_window_mm": dwin, "max_diff_all_mm": dall,
                                                      "max_depth_mm": 1e3 * dm[:n].max(), "pass": bool(passed)}
            print(f"  LAMMPS {c} core(s) run {p}: max {dwin:.4f} mm over 0-{min(a.check_ms, 1e3 * tl[-1]):.0f} ms, {dall:.4f} mm over "
                  f"0-{1e3 * tl[-1]:.0f} ms (max depth {1e3 * dm[:n].max():.2f} mm)  {'ok' if passed else 'FAIL'}")
    res["pass"] = bool(ok)
    (out / "compare.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"\n{'PASS' if ok else 'FAIL'}: results in {out}/compare.json")
    sys.exit(0 if ok else 1)


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    i = sub.add_parser("input")
    i.add_argument("--scenario", required=True)
    i.add_argument("--data", required=True)
    i.add_argument("--steps", type=int, required=True)
    i.add_argument("--out", required=True)
    r = sub.add_parser("report")
    r.add_argument("--out", required=True)
    r.add_argument("--cores", required=True)
    r.add_argument("--pairs", type=int, required=True)
    r.add_argument("--steps", type=int, required=True)
    r.add_argument("--check-ms", type=float, required=True)
    r.add_argument("--tol-mm", type=float, required=True)
    r.add_argument("--csv", required=True)
    a = ap.parse_args()
    cmd_input(a) if a.cmd == "input" else cmd_report(a)


if __name__ == "__main__":
    main()
