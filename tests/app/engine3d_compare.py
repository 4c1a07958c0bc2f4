#!/usr/bin/python3
"""The 3D LAMMPS engine's body contact against LAMMPS's own sphere-sphere contact (issue 16, item 3;
docs/lammps.md "3D").

molesim builds a small 3D bed of spheres (LAMMPS settles it), then drops a ball (12.2 mm, 11.2 g, the
paper's) on it at 3.6 m/s: the ball is molesim's body of revolution, its contacts with the spheres are
evaluated by molesim's 3D body contact (coupling/lammps_bed.cpp, body_forces_3d) in the fix external
callback.  Plain `lmp` then runs the same bed file with the ball as one more LAMMPS atom (pair gran/hooke
for every pair, its lateral force set to 0, as molesim's vertical body), for the viscous law (gran/hooke)
and the spring law (gran/hooke/history; molesim's 3D body spring follows its rule).  With penetrator.k_factor = 1 and
penetrator.mu = material.mu the two are the same discrete model (Eq. 3 damping always, the viscous Eq. 4
as a vector, cap mu |F_n|, m_r, half-step velocities), so the ball's height must agree to round-off:
  * over the first 10 ms (the ball enters the bed and decelerates) to 1e-9 m;
  * over the whole 40 ms within 1e-6 m (the chaos of the bed amplifies round-off; measured below).
A wrong normal, tangent, mass, sign or step order is off by far more at once.
Exit 0 pass, 1 fail, 77 skip (no LAMMPS engine or no lmp).
Usage: engine3d_compare.py MOLESIM OUTDIR
"""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

DT = 2e-5
SCENARIO = f"""[run]
dt = {DT!r}
integrator = "verlet"
duration = 0.04
sample_every = {5 * DT!r}
plot = false
threads = 1
stop_speed = 0.0
[bed]
engine = "lammps"
dimension = 3
width = 0.05
particles = 1200
small_radius = 2e-3
large_radius = 3e-3
bottom = "standard"
relax_max_time = 1.5
[material]
damping = "always"
friction_cap = "absolute"
[penetrator]
shape = "disc"
radius = 0.0122
mass = 0.0112
speed = 3.6
k_factor = 1.0
mu = 0.674
"""


LAWS = {  # molesim --set ..., LAMMPS pair/wall style and its coefficients (bench/compare_lammps.py's conversion)
    "viscous": ([], "hooke", "1000.0 0.0 10000.0 1060.0 0.674 1"),
    "spring": (["--set", "material.tangential=spring", "--set", "material.spring_frame=projected"], "hooke/history",
               f"1000.0 {1000.0 * 2.0 / 7.0!r} 10000.0 1060.0 0.674 1"),
}


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    lmp = shutil.which("lmp")
    if not lmp:
        print("skip: no lmp")
        sys.exit(77)
    os.makedirs(out, exist_ok=True)
    scen = os.path.join(out, "ball3d.toml")
    with open(scen, "w") as fh:
        fh.write(SCENARIO)
    ok = True
    for law, (sets, style, coeffs) in LAWS.items():
        ok &= compare(molesim, lmp, scen, os.path.join(out, law), law, sets, style, coeffs)
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


def compare(molesim, lmp, scen, out, law, sets, style, coeffs):
    os.makedirs(out, exist_ok=True)
    mo = os.path.join(out, "molesim")
    p = subprocess.run([molesim, "impact", scen, "--out", mo, "-q"] + sets, capture_output=True, text=True)
    if p.returncode == 2 and "built without LAMMPS" in p.stderr:
        print("skip: " + p.stderr.strip())
        sys.exit(77)
    if p.returncode != 0:
        print(f"FAIL {law}: molesim exited {p.returncode}: {p.stderr.strip()}")
        return False
    with open(os.path.join(mo, "summary.json")) as fh:
        s = json.load(fh)
    with h5py.File(os.path.join(mo, "results.h5"), "r") as f:
        t, depth = f["trajectory/t"][:], f["trajectory/depth"][:]
    R, M, W = 0.0122, 0.0112, 0.05
    surf = s["surface_y_m"]
    y = surf - depth + R  # the ball's centre (depth is of its lowest point below the surface)
    data = s["bed_cache"] or s["bed_file"]
    natoms = s["particles"]
    steps = int(round(0.04 / DT))
    lin = f"""units si
dimension 3
atom_style sphere
atom_modify map array
boundary p m p
newton off
comm_modify vel yes
read_data {data} extra/atom/types 1
create_atoms 2 single {W / 2!r} {y[0]!r} {W / 2!r} units box
group ball type 2
set group ball diameter {2 * R!r}
set group ball mass {M!r}
velocity ball set 0.0 -3.6 0.0 units box
neighbor 0.0005 bin
neigh_modify delay 0 every 1 check yes
pair_style gran/{style} {coeffs}
pair_coeff * *
timestep {DT!r}
fix floor all wall/gran {style} {coeffs} yplane 0.0 NULL
fix grav all gravity 9.81 vector 0 -1 0
fix integ all nve
fix lateral ball setforce 0.0 NULL 0.0
variable by equal y[{natoms + 1}]
variable tt equal time
fix out all print 5 "${{tt}} ${{by}}" file {out}/ball.txt screen no
thermo 0
run {steps}
"""
    with open(os.path.join(out, "in.ball3d"), "w") as fh:
        fh.write(lin)
    q = subprocess.run([lmp, "-in", "in.ball3d", "-screen", "none", "-log", "log.lammps"], cwd=out,
                       capture_output=True, text=True)
    if q.returncode != 0:
        print(f"FAIL {law}: lmp exited {q.returncode}; see {out}/log.lammps")
        return False
    lt, ly = np.loadtxt(os.path.join(out, "ball.txt"), comments="#", unpack=True)
    yl = np.interp(t, lt, ly)
    d = np.abs(y - yl)
    early = t <= 0.010
    e, whole = float(np.max(d[early])), float(np.max(d))
    p1, p2 = e <= 1e-9, whole <= 1e-6
    print(f"{law}: 3D ball on {natoms} spheres: deepest {s['max_depth_m'] * 1e3:.4f} mm (molesim); max |ball height "
          f"molesim - LAMMPS atom| 0-10 ms {e:.2e} m (limit 1e-9) {'pass' if p1 else 'FAIL'}, 0-40 ms "
          f"{whole:.2e} m (limit 1e-6) {'pass' if p2 else 'FAIL'}; molesim {s['impact_wall_s']:.2f} s")
    return p1 and p2


if __name__ == "__main__":
    main()
