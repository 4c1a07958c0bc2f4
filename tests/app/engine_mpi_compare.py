#!/usr/bin/python3
"""One LAMMPS bed over two MPI ranks against the same bed on one (issue 16, items 1 and 4; docs/parallel.md,
"One bed over many ranks").

Under `mpirun -np 2` the LAMMPS engine cuts the bed's width into two domains, each rank owning the grains
of its half; the bodies are replicated, their loads summed over the ranks in rank order.  The discrete
model is the same as on one rank, but LAMMPS's own force sums and the bodies' load sums run in another
order, so the runs may differ by round-off, which the bed's chaos amplifies.  Cases:
  1. 2D impact (1,500 discs, spring law, 0.3 s): over the first 10 ms the depth agrees to 1e-8 m (a lost
     or doubled grain-body contact at the domain boundary, a spring that does not travel with its grain,
     or a load summed on one rank only is off by far more at once); the whole run agrees within 2x
     LAMMPS's own dt sensitivity (max |depth(dt) - depth(dt/3)| on one rank).
  2. 3D impact (the 12.2 mm steel ball into 2,000 coarse spheres): the bed built by LAMMPS on both ranks
     together (kept as bed-<hash>-np2.data), the same file read by a one-rank run; the same two checks.
  3. 2D hammer, 1 stroke of the HP3 preset (3,000 discs, spring law): the stroke ends at rest on both;
     the casing's z over the first 5 ms agrees to 1e-8 m and the stroke's depth within 2x the one-rank
     dt/3 sensitivity plus 0.05 mm.
  4. A bed too narrow for the ranks (`--set bed.width=0.005` over 3 ranks: 1.7 mm domains against a 2.3 mm
     neighbour cutoff) is refused: exit 2, one molesim line naming bed.width (mpirun adds its own notice
     of a rank's non-zero exit), no --out directory.
Exit 0 pass, 1 fail, 77 skip (no LAMMPS in this molesim, or no mpirun).
Usage: engine_mpi_compare.py MOLESIM OUTDIR
"""
import glob
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

IMPACT_2D = """[run]
dt = 2e-5
integrator = "verlet"
duration = 0.3
sample_every = 2e-4
snapshots = 1
plot = false
threads = 1
stop_speed = 0.0
[bed]
engine = "lammps"
width = 0.06
particles = 1500
bottom = "standard"
[material]
tangential = "spring"
damping = "always"
friction_cap = "absolute"
spring_frame = "projected"
[penetrator]
shape = "disc"
radius = 0.0061
mass = 0.0112
speed = 3.6
"""
IMPACT_3D = """[run]
dt = 2e-5
integrator = "verlet"
duration = 0.15
sample_every = 2e-4
snapshots = 1
plot = false
threads = 1
stop_speed = 0.0
[bed]
engine = "lammps"
dimension = 3
width = 0.06
particles = 2000
small_radius = 2e-3
large_radius = 3e-3
bottom = "standard"
relax_max_time = 0.6
[material]
damping = "always"
friction_cap = "absolute"
[penetrator]
shape = "disc"
radius = 0.0122
mass = 0.0112
speed = 3.6
"""
HAMMER_2D = """[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false
[bed]
engine = "lammps"
width = 0.08
particles = 3000
bottom = "standard"
relax_max_time = 1.0
[material]
tangential = "spring"
spring_frame = "projected"
damping = "always"
friction_cap = "absolute"
[mole]
length = 0.12
initial_depth = 0.04
settle_time = 0.03
[hammer]
strokes = 1
stroke_max_time = 0.5
rest_damping = 60.0
snapshot_every = 0
"""
MPIRUN = ["mpirun", "--oversubscribe", "--allow-run-as-root"]


def run(molesim, scen, out, extra, command="impact", ranks=1):
    cmd = ([*MPIRUN, "-np", str(ranks)] if ranks > 1 else []) + [molesim, command, scen, "--out", out, "-q"] + extra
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


def write(out, name, text):
    path = os.path.join(out, name)
    with open(path, "w") as fh:
        fh.write(text)
    return path


def compare(name, t1, z1, t2, z2, z3, window, slack=0.0):
    """identity over the first `window` s; the whole run within 2x the dt/3 sensitivity (+ slack)."""
    n = min(len(z1), len(z2), len(z3))
    if len(t1) != len(t2) or len(t1) != len(z3) or np.max(np.abs(t1[:n] - t2[:n])) > 1e-9:
        print(f"FAIL {name}: the runs sampled different times ({len(t1)}, {len(t2)}, {len(z3)} samples)")
        return False
    early = t1[:n] <= t1[0] + window
    ident = float(np.max(np.abs(z1[:n][early] - z2[:n][early])))
    whole = float(np.max(np.abs(z1[:n] - z2[:n])))
    sens = float(np.max(np.abs(z1[:n] - z3[:n])))
    ok = ident <= 1e-8 and whole <= 2.0 * sens + slack
    print(f"{name}: np1 vs np2 {ident:.2e} m over the first {1e3 * window:.0f} ms (limit 1e-8), "
          f"{1e3 * whole:.3f} mm over the run vs 2 x dt/3 sensitivity {1e3 * 2 * sens:.3f} mm"
          f"{f' + {1e3 * slack:.2f} mm' if slack else ''}: {'pass' if ok else 'FAIL'}")
    return ok


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    if shutil.which("mpirun") is None:
        print("skip: mpirun not found")
        return 77
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    os.environ["MOLESIM_CACHE"] = os.path.join(out, "cache")  # every bed built here, by this code
    ok = True

    s2 = write(out, "impact2d.toml", IMPACT_2D)
    t1, z1, _ = run(molesim, s2, os.path.join(out, "i2_np1"), [])
    t2, z2, sm = run(molesim, s2, os.path.join(out, "i2_np2"), [], ranks=2)
    _, z3, _ = run(molesim, s2, os.path.join(out, "i2_dt3"), ["--set", f"run.dt={2e-5 / 3!r}"])
    ok &= compare("2D impact", t1, z1, t2, z2, z3, 0.010)
    if sm.get("mpi_ranks") != 2:
        print(f"FAIL 2D impact: summary.json says mpi_ranks = {sm.get('mpi_ranks')}, not 2")
        ok = False

    s3 = write(out, "impact3d.toml", IMPACT_3D)
    t2, z2, _ = run(molesim, s3, os.path.join(out, "i3_np2"), [], ranks=2)  # builds the bed on both ranks
    built = glob.glob(os.path.join(out, "cache", "**", "*-np2.data"), recursive=True)
    if len(built) != 1 or not os.path.exists(built[0] + ".relax"):
        print(f"FAIL 3D: the two-rank build left {built} (expected one bed-<hash>-np2.data with its .relax)")
        return 1
    same = ["--set", f"bed.file={built[0]}"]
    t1, z1, _ = run(molesim, s3, os.path.join(out, "i3_np1"), same)
    _, z3, _ = run(molesim, s3, os.path.join(out, "i3_dt3"), same + ["--set", f"run.dt={2e-5 / 3!r}"])
    ok &= compare("3D impact", t1, z1, t2, z2, z3, 0.010)

    sh = write(out, "hammer2d.toml", HAMMER_2D)
    t1, z1, h1 = run(molesim, sh, os.path.join(out, "h_np1"), [], "hammer")
    t2, z2, h2 = run(molesim, sh, os.path.join(out, "h_np2"), [], "hammer", ranks=2)
    _, _, h3 = run(molesim, sh, os.path.join(out, "h_dt3"), ["--set", f"run.dt={2e-5 / 3!r}"], "hammer")
    at_rest = all(s["strokes"][0]["at_rest"] for s in (h1, h2, h3))
    d1, d2, d3 = (s["strokes"][0]["depth_m"] for s in (h1, h2, h3))
    n = min(len(z1), len(z2))
    early = t1[:n] <= t1[0] + 0.005
    ident = float(np.max(np.abs(z1[:n][early] - z2[:n][early])))
    good = at_rest and ident <= 1e-8 and abs(d1 - d2) <= 2.0 * abs(d1 - d3) + 5e-5
    print(f"2D hammer: stroke at rest on np1/np2/dt3 {at_rest}; z_casing {ident:.2e} m over 5 ms (limit 1e-8); "
          f"depth {1e3 * d1:.3f} vs {1e3 * d2:.3f} mm, 2 x dt/3 sensitivity {2e3 * abs(d1 - d3):.3f} mm + 0.05: "
          f"{'pass' if good else 'FAIL'}")
    ok &= good

    target = os.path.join(out, "refused")
    p = subprocess.run([*MPIRUN, "-np", "3", molesim, "impact", s2, "--set", "bed.width=0.005", "--out", target, "-q"],
                       capture_output=True, text=True)
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.startswith("molesim")]
    good = p.returncode == 2 and len(lines) == 1 and "bed.width" in lines[0] and "allowed" in lines[0] \
        and not os.path.exists(target)
    print(f"a bed too narrow for 3 ranks: exit {p.returncode}, {lines[:2]}: {'pass' if good else 'FAIL'}")
    ok &= good
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
