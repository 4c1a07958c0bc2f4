#!/usr/bin/python3
"""Polydisperse 3D beds (issue 16, item 3; bed.size_distribution, docs/lammps.md "3D").

`molesim export-bed` builds (LAMMPS deposits and settles) a 1,200-sphere 3D bed for each distribution and
copies its data file; the test reads the spheres' diameters and densities back from it:
  * every radius lies in [bed.small_radius, bed.large_radius], every density is material.grain_density
    (so the mass is rho 4/3 pi r^3), and no sphere was lost in the settling;
  * bidisperse: exactly round(large_fraction n) spheres of large_radius, the rest small_radius;
  * uniform: the Kolmogorov-Smirnov distance to U(r_small, r_large) below 1.63 / sqrt(n) (the 1 % level);
  * lognormal (median sqrt(r_small r_large), bed.size_log_sigma, truncated to the range): the KS distance
    of ln r to the truncated normal below 1.63 / sqrt(n), and the distribution is not the uniform one
    (KS distance to it above 1.63 / sqrt(n): the two are told apart at this n).
Exit 0 pass, 1 fail, 77 skip (this molesim was built without LAMMPS).
Usage: engine3d_sizes.py MOLESIM OUTDIR
"""
import math
import os
import shutil
import subprocess
import sys

import numpy as np

BASE = """[run]
dt = 2e-5
integrator = "verlet"
[bed]
engine = "lammps"
dimension = 3
width = 0.05
particles = 1200
small_radius = 1.5e-3
large_radius = 3e-3
large_fraction = 0.3
relax_max_time = 0.3
bottom = "standard"
size_log_sigma = 0.3
[material]
damping = "always"
friction_cap = "absolute"
grain_density = 2650.0
"""
RS, RL, N, SIGMA, RHO = 1.5e-3, 3e-3, 1200, 0.3, 2650.0


def radii(path):
    """(radius, density) of every sphere of a LAMMPS data file (atom_style sphere: id type diameter density x y z)."""
    with open(path) as fh:
        lines = fh.read().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("Atoms"))
    r, rho = [], []
    for ln in lines[start + 1:]:
        if not ln.strip():
            if r:
                break
            continue
        w = ln.split()
        if not w[0].lstrip("-").isdigit():
            break
        r.append(0.5 * float(w[2]))
        rho.append(float(w[3]))
    return np.array(r), np.array(rho)


def ks(sample, cdf):
    x = np.sort(sample)
    n = len(x)
    f = cdf(x)
    return float(max(np.max(np.arange(1, n + 1) / n - f), np.max(f - np.arange(0, n) / n)))


def phi(z):
    return 0.5 * (1.0 + np.vectorize(math.erf)(z / math.sqrt(2.0)))


def main():
    molesim, out = sys.argv[1], sys.argv[2]
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    os.environ["MOLESIM_CACHE"] = os.path.join(out, "cache")
    scen = os.path.join(out, "sizes.toml")
    with open(scen, "w") as fh:
        fh.write(BASE)
    lim = 1.63 / math.sqrt(N)
    ok = True
    uniform_cdf = lambda x: (x - RS) / (RL - RS)
    mu = 0.5 * (math.log(RS) + math.log(RL))
    a, b = (math.log(RS) - mu) / SIGMA, (math.log(RL) - mu) / SIGMA
    lognormal_cdf = lambda x: (phi((np.log(x) - mu) / SIGMA) - phi(a)) / (phi(b) - phi(a))
    for dist in ("bidisperse", "uniform", "lognormal"):
        data = os.path.join(out, dist + ".data")
        p = subprocess.run([molesim, "export-bed", scen, "--set", f"bed.size_distribution={dist}", "--format", "lammps",
                            "--out", data, "-q"], capture_output=True, text=True)
        if p.returncode == 2 and "built without LAMMPS" in p.stderr:
            print("skip: " + p.stderr.strip())
            return 77
        if p.returncode != 0:
            print(f"FAIL {dist}: export-bed exited {p.returncode}: {p.stderr.strip()}")
            return 1
        r, rho = radii(data)
        good = len(r) == N and r.min() >= RS * (1 - 1e-12) and r.max() <= RL * (1 + 1e-12) and np.allclose(rho, RHO, rtol=1e-12)
        extra = ""
        if dist == "bidisperse":
            nl = int(np.sum(np.isclose(r, RL, rtol=1e-12)))
            good &= nl == round(0.3 * N) and int(np.sum(np.isclose(r, RS, rtol=1e-12))) == N - nl
            extra = f"{nl} large of {len(r)}"
        elif dist == "uniform":
            d = ks(r, uniform_cdf)
            good &= d < lim
            extra = f"KS distance to U(r_s, r_l) {d:.4f} (limit {lim:.4f})"
        else:
            d, du = ks(r, lognormal_cdf), ks(r, uniform_cdf)
            good &= d < lim and du > lim
            extra = f"KS distance to the truncated log-normal {d:.4f} (limit {lim:.4f}), to the uniform {du:.4f} (must exceed it)"
        print(f"{dist}: {len(r)} spheres, r in [{1e3 * r.min():.4f}, {1e3 * r.max():.4f}] mm, density {rho.min():.1f}-{rho.max():.1f}; "
              f"{extra}: {'pass' if good else 'FAIL'}")
        ok &= bool(good)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
