#!/usr/bin/python3
"""Plain LAMMPS (`lmp`, no molesim, no mole) on a 3D bed of the LAMMPS engine: the throughput and memory
against which docs/parallel.md ("One bed over many ranks") holds the engine's coupled runs.

The input is the engine's own grain set-up (coupling/lammps_bed.cpp, grain_commands) for the resolved
scenario of a molesim run directory: the same data file, processors grid (px 1 pz, lammps_grid), pair
style and coefficients (gran/hooke or gran/hooke/history: kn = k, kt = kt_factor k, gamma_n = eta_n,
gamma_t = eta_t, xmu = mu, dampflag 1), fix wall/gran at y = 0, gravity, fix nve, neighbor skin and
every-step checks, timestep run.dt.  The bed is the settled one, as the mole finds it between blows.

Usage: lammps_3d_plain.py RUN_DIR DATA_FILE [--steps S] [--ranks 1,2] [--out DIR]
Prints, per rank count: sphere-steps/s (LAMMPS's own loop time), LAMMPS's memory per rank (its
"Per MPI rank memory allocation", avg) and per sphere, and the process's peak RSS.
"""
import argparse
import os
import re
import subprocess
import sys
import tomllib


def grid(ranks):
    px = 1
    a = 1
    while a * a <= ranks:
        if ranks % a == 0:
            px = a
        a += 1
    return px, ranks // px


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("data")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--out", default="/tmp/lammps_3d_plain")
    a = ap.parse_args()
    with open(os.path.join(a.run_dir, "scenario.toml"), "rb") as fh:
        sc = tomllib.load(fh)
    m, bed, run = sc["material"], sc["bed"], sc["run"]
    if m.get("damping") != "always" or m.get("friction_cap") != "absolute":
        sys.exit("the engine's law needs material.damping = 'always' and friction_cap = 'absolute'")
    spring = m.get("tangential") == "spring"
    style = "hooke/history" if spring else "hooke"
    k = m["k"]
    law = f"{k!r} {(m['kt_factor'] * k if spring else 0.0)!r} {m['eta_n']!r} {m['eta_t']!r} {m['mu']!r} 1"
    os.makedirs(a.out, exist_ok=True)
    for ranks in [int(r) for r in a.ranks.split(",")]:
        px, pz = grid(ranks)
        inp = os.path.join(a.out, f"in.plain.np{ranks}")
        with open(inp, "w") as fh:
            fh.write(f"""units si
dimension 3
atom_style sphere
atom_modify map array
boundary p m p
newton off
comm_modify vel yes
processors {px} 1 {pz}
read_data {os.path.abspath(a.data)}
neighbor {bed['skin']!r} bin
neigh_modify delay 0 every 1 check yes
pair_style gran/{style} {law}
pair_coeff * *
timestep {run['dt']!r}
fix floor all wall/gran {style} {law} yplane 0.0 NULL
fix gravity all gravity {bed['gravity']!r} vector 0 -1 0
fix nve all nve
thermo 0
run {a.steps}
""")
        log = os.path.join(a.out, f"log.np{ranks}")
        cmd = ["/usr/bin/time", "-f", "%M", "mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks),
               "lmp", "-in", inp, "-log", log, "-screen", "none"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"lmp failed: {p.stderr.strip()[-500:]}")
        text = open(log).read()
        loop = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
        mem = re.search(r"Per MPI rank memory allocation \(min/avg/max\) = ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) Mbytes", text)
        t, steps, atoms = float(loop.group(1)), int(loop.group(3)), int(loop.group(4))
        mem_avg = float(mem.group(2)) if mem else float("nan")
        rss_kb = int(p.stderr.strip().splitlines()[-1])  # mpirun's peak: its largest child
        print(f"np {ranks} (grid {px} x 1 x {pz}): {atoms} spheres, {steps} steps in {t:.2f} s: "
              f"{atoms * steps / t / 1e6:.2f} M sphere-steps/s; LAMMPS memory {mem_avg:.1f} MB per rank "
              f"({1e6 * mem_avg * ranks / atoms:.0f} B per sphere over all ranks); peak RSS {rss_kb / 1024:.0f} MB")


if __name__ == "__main__":
    main()
