#!/usr/bin/python3
"""Checkpoints and `molesim resume` on the LAMMPS engine (issue 16, item 5; docs/checkpoints.md,
"The LAMMPS engine").

A 3-stroke hammer (spring law: grain-grain, wall and body springs all carry history) is run once
uninterrupted (checkpoints off) and once with a checkpoint at every stroke boundary, SIGKILLed as soon as
the checkpoint before stroke 2 is written (so strokes 2 and 3 run in the resumed process), then resumed.
Every dataset of results.h5 must be byte-identical.  Cases:
  1. 2D, 4,000 discs, one process;
  2. 3D, 2,000 spheres, the bed built by LAMMPS in the killed process itself (so the resumed process must
     line up LAMMPS's contact-history fix names: align_history_instance);
  3. 2D under `mpirun -np 2` (one bed over both ranks), resumed under `mpirun -np 2`; before that, a
     resume on 1 rank is refused (exit 2, one line naming the rank counts) and leaves the checkpoint.
Exit 0 pass, 1 fail, 77 skip (no LAMMPS in this molesim; case 3 also needs mpirun).
Usage: engine_resume.py MOLESIM OUTDIR
"""
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

COMMON = """[run]
dt = 2e-5
integrator = "verlet"
threads = 1
plot = false
[material]
tangential = "spring"
spring_frame = "projected"
damping = "always"
friction_cap = "absolute"
[hammer]
strokes = 3
stroke_max_time = 0.06
"""
BED_2D = """[bed]
engine = "lammps"
width = 0.1
particles = 4000
relax_max_time = 1.0
bottom = "standard"
[mole]
length = 0.12
initial_depth = 0.05
settle_time = 0.03
"""
BED_3D = """[bed]
engine = "lammps"
dimension = 3
width = 0.06
particles = 2000
small_radius = 2e-3
large_radius = 3e-3
relax_max_time = 0.5
bottom = "standard"
[mole]
length = 0.12
initial_depth = 0.025
settle_time = 0.02
"""
MPIRUN = ["mpirun", "--oversubscribe", "--allow-run-as-root", "-np", "2"]


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
    return out


def next_stroke(path):
    try:
        with h5py.File(path, "r") as f:
            return int(f.attrs.get("next_stroke", 0))
    except (OSError, KeyError):
        return 0


def case(name, molesim, out, toml, launcher, cache, fresh_bed=False, refuse_one_rank=False):
    d = os.path.join(out, name)
    os.makedirs(d)
    scen = os.path.join(d, "s.toml")
    with open(scen, "w") as fh:
        fh.write(toml)
    env = dict(os.environ, MOLESIM_CACHE=cache)
    ref, cut = os.path.join(d, "ref"), os.path.join(d, "cut")
    p = subprocess.run(launcher + [molesim, "hammer", scen, "--set", "run.checkpoint_every=0", "--out", ref, "-q"],
                       capture_output=True, text=True, env=env)
    if p.returncode == 2 and "built without LAMMPS" in p.stderr:
        print("skip: " + p.stderr.strip())
        sys.exit(77)
    if p.returncode != 0:
        print(f"FAIL {name}: reference run exited {p.returncode}: {p.stderr.strip()[-400:]}")
        return False
    if fresh_bed:  # the killed run builds its bed itself, as the reference did
        shutil.rmtree(cache, ignore_errors=True)
    run = subprocess.Popen(launcher + [molesim, "hammer", scen, "--set", "run.checkpoint_every=0.001", "--out", cut, "-q"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True)
    ck = os.path.join(cut, "checkpoint", "0.h5")
    t0 = time.time()
    while time.time() - t0 < 300 and run.poll() is None and next_stroke(ck) < 2:
        time.sleep(0.05)
    if run.poll() is not None:
        print(f"FAIL {name}: the checkpointed run ended (exit {run.returncode}) before its checkpoint at stroke 2")
        return False
    os.killpg(run.pid, signal.SIGKILL)  # the launcher and every rank
    run.wait()
    if os.path.exists(os.path.join(cut, "summary.json")):
        print(f"FAIL {name}: the killed run finished")
        return False
    ok = True
    if refuse_one_rank:
        p = subprocess.run([molesim, "resume", cut, "-q"], capture_output=True, text=True, env=env)
        lines = p.stderr.strip().splitlines()
        good = p.returncode == 2 and len(lines) == 1 and "2 MPI rank" in lines[0] and os.path.exists(ck)
        print(f"{name}: resume on 1 rank of a 2-rank checkpoint: exit {p.returncode}, {lines[:1]}: {'pass' if good else 'FAIL'}")
        ok &= good
    p = subprocess.run(launcher + [molesim, "resume", cut, "-q"], capture_output=True, text=True, env=env)
    if p.returncode != 0:
        print(f"FAIL {name}: resume exited {p.returncode}: {p.stderr.strip()[-400:]}")
        return False
    a, b = datasets(os.path.join(ref, "results.h5")), datasets(os.path.join(cut, "results.h5"))
    same = sum(1 for k in a if k in b and np.array_equal(a[k], b[k]))
    good = len(a) > 10 and same == len(a) == len(b) and not os.path.exists(os.path.join(cut, "checkpoint"))
    print(f"{name}: {same} of {len(a)} datasets byte-identical after kill -9 at stroke 2 and resume: {'pass' if good else 'FAIL'}")
    return ok and good


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    ok = case("2d", molesim, out, COMMON + BED_2D, [], os.path.join(out, "cache2d"))
    ok &= case("3d_bed_built_in_process", molesim, out, COMMON + BED_3D, [], os.path.join(out, "cache3d"), fresh_bed=True)
    if shutil.which("mpirun"):
        ok &= case("2d_two_ranks", molesim, out, COMMON + BED_2D, MPIRUN, os.path.join(out, "cache2d"), refuse_one_rank=True)
    else:
        print("2d_two_ranks: skipped (no mpirun)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
