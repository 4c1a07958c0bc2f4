#!/usr/bin/python3
"""Helper of bench/compare_lammps: writes the LAMMPS inputs (`input`, `settle`) and reports the
comparisons (`report`: throughput and the first 30 ms; `rest-report`: the whole trajectory until rest).

Contact law conversion, --law hooke (molesim's Eq. 3/4 with material.damping=always -> LAMMPS gran/hooke):
  molesim  F_n = k d + m_r eta_n v_n                 LAMMPS  F_n = kn d - m_eff gamma_n v_n (v_n < 0 approaching)
           F_t = min(mu F_n, m_r eta_t |v_t|)                F_t = min(xmu |F_n|, m_eff gamma_t |v_t|), dampflag = 1
  with m_r = m_eff = m_i m_j / (m_i + m_j) in both (the wall: m_r = m_i), hence
  kn = k [N/m], kt = 0 (gran/hooke keeps no tangential spring; kt is unused), gamma_n = eta_n [1/s],
  gamma_t = eta_t [1/s], xmu = mu, dampflag = 1.  These are 2D forces on discs in both codes: no
  thickness enters because LAMMPS's Hookean gran styles use k and gamma as given, independent of
  radius, and the masses are identical (the data file's density is chosen so that LAMMPS's
  mass = density * 4/3 pi r^3 equals our 3D-equivalent disc mass; checked below with write_dump).
  The Coulomb cap of a contact whose total normal force is tensile (the dashpot pulls at the end of
  unloading) is mu |F_n| in LAMMPS (fn = xmu*fabs(ccel*r), ccel not clamped in the 29 Sep 2021
  release; measured on two discs and a disc on the wall, docs/lammps.md), mu max(F_n, 0) in molesim
  by default: molesim's material.friction_cap = "absolute" is LAMMPS's, and the rest comparison
  runs molesim both ways.
The bottom: LAMMPS fix wall/gran hooke with the same coefficients at y = 0 == molesim's standard wall.
The projectile: one sphere atom of its own type (same pair coefficients, since the bench's
penetrator.k_factor = 1 and penetrator.mu = material.mu), x force zeroed (molesim: vertical motion;
its vx is 0 in the data file and stays 0), no rotation anywhere (fix nve, not nve/sphere: molesim's
rotation effect is off; gran/hooke computes torques, nothing integrates them, omega stays 0).

--law spring (molesim material.tangential = "spring", Cundall-Strack, once it exists in molesim ->
LAMMPS gran/hooke/history and fix wall/gran hooke/history), definitions:
  molesim  xi += v_t dt (before the force, every step while the contact is closed; xi = 0 when it opens)
           F_t = -(kt xi + m_r eta_t v_t),  |F_t| <= mu F_n, on the cap xi = -(F_t + m_r eta_t v_t)/kt
           kt = material.kt_factor * k (default 2/7), the wall the same, a body's kt = its k_factor * kt
  LAMMPS   shear += vtr dt; fs = -(kt shear + meff gammat vtr); if |fs| > xmu |F_n|:
           shear = (fn/fs)(shear + meff gammat vtr/kt) - meff gammat vtr/kt, fs *= fn/fs
  hence kn = k, kt = kt_factor * k, gamma_n = eta_n, gamma_t = eta_t, xmu = mu, dampflag = 1, and
  `newton off` (history needs it).  Differences that remain by construction: LAMMPS stores shear as a
  3-vector and projects it onto the current tangent plane each step (its length shrinks by cos of
  the contact's rotation in the step), molesim a scalar along t; and LAMMPS's cap is again
  xmu |F_n| (material.friction_cap = "absolute").  With the rotation effect on, the grains
  integrate with `fix nve/sphere disc` (I = m r^2 / 2 = molesim's inertia_factor 0.5, refused
  otherwise); the projectile keeps `fix nve` (molesim: vertical motion, no spin).
  A projectile with k_factor != 1 needs its own pair coefficients (pair_coeff 1*2 3 with kn and
  kt scaled), which the hybrid-free gran styles cannot take: refused as for hooke.

Rest comparison (bench/compare_lammps --rest): the bed is settled by LAMMPS itself (`settle`: a
square lattice of sites, half of them turned into large discs at random, jittered, dropped under
gravity with the same law and wall, run until the kinetic energy per disc is below
bed.relax_tolerance * mean(m) g mean(r), write_data), read by molesim with bed.file; molesim's
export-bed places the ball on it (the same place_body as its impact runner) and writes the data
file both codes start from.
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


# the lines every generated LAMMPS input starts with: SI units, 2D discs as spheres, periodic x, a
# floor in y, one slab of sub-domains along y (the bed is wide and shallow)
HEADER = """units           si
dimension       2
atom_style      sphere
atom_modify     map array
boundary        p m p
processors      * 1 1
"""


def law_args(sc, law):
    """(pair_style/wall style suffix, coefficient string, extra setup lines) for --law hooke|spring."""
    mat = sc["material"]
    k, en, et, mu = mat["k"], mat["eta_n"], mat["eta_t"], mat["mu"]
    if law == "hooke":
        return "hooke", f"{k!r} 0.0 {en!r} {et!r} {mu!r} 1", ""
    if mat.get("tangential", "viscous") != "spring":
        fail("--law spring: the scenario has no material.tangential = \"spring\" (this molesim has not got the "
             "Cundall-Strack law, or it was not switched on)", 2)
    if mat.get("spring_frame", "rotating") != "projected":
        fail("--law spring: gran/hooke/history projects its shear onto the new tangent each step; the scenario "
             "needs material.spring_frame = \"projected\" to be the same law", 2)
    kt = mat.get("kt_factor", 2.0 / 7.0) * k
    return "hooke/history", f"{k!r} {kt!r} {en!r} {et!r} {mu!r} 1", "newton          off\n"


def check_scenario(sc, law):
    mat, pen, run = sc["material"], sc["penetrator"], sc["run"]
    effects = sc.get("effects", {})
    # the cases gran/hooke cannot represent: refuse rather than compare unequal physics
    enabled = [k for k, v in effects.items() if isinstance(v, dict) and v.get("enabled") and k != "rotation"]
    if enabled:
        fail("effects enabled in the scenario (" + ", ".join(enabled) + "): the gran styles have none of them")
    rot = bool(effects.get("rotation", {}).get("enabled"))
    if rot and law == "hooke":
        fail("rotation on with --law hooke: the comparison's gran/hooke runs without rotation (fix nve)")
    if rot and effects["rotation"].get("inertia_factor", 0.5) != 0.5:
        fail("rotation inertia_factor != 0.5: LAMMPS's fix nve/sphere disc has I = m r^2 / 2")
    if mat.get("damping") != "always":
        fail("material.damping must be \"always\" (gran styles have no theta switch)")
    if sc["bed"].get("bottom") != "standard":
        fail("bed.bottom must be \"standard\" (fix wall/gran is an Eq. 3/4 wall)")
    if pen["shape"] != "disc" or pen["motion"] != "vertical":
        fail("the projectile must be a disc moving vertically")
    if pen["k_factor"] != 1.0 or pen["mu"] != mat["mu"]:
        fail("one set of pair coefficients: needs penetrator.k_factor = 1 and penetrator.mu = material.mu")
    if run["integrator"] != "verlet":
        fail("LAMMPS integrates with velocity Verlet: the scenario must use run.integrator = verlet")
    return rot


def cmd_input(a):
    sc = tomllib.load(open(a.scenario, "rb"))
    bed, run = sc["bed"], sc["run"]
    if a.apply_same:  # the throughput bench: bench.toml is the plain bench, molesim runs it with these --set
        sc["material"]["damping"] = "always"
        sc["bed"]["bottom"] = "standard"
    rot = check_scenario(sc, a.law)
    atoms, types = data_header(a.data)
    style, law, extra = law_args(sc, a.law)
    integ = ("fix             integ grains nve/sphere disc\nfix             integp proj nve\n" if rot else
             "fix             integ all nve\n")
    text = f"""# LAMMPS input written by bench/compare_lammps.py from {a.scenario} (--law {a.law})
# molesim (material.damping=always, bed.bottom=standard) as LAMMPS gran/{style}; conversion in the .py header
# -var dt, -var steps, -var every (print interval in steps), -var traj, -var masses on the command line
variable        dt index {run['dt']!r}
variable        steps index {a.steps}
variable        every index 10
{HEADER}{extra}read_data       {a.data}
neighbor        {bed['skin']!r} multi
comm_modify     mode multi vel yes
neigh_modify    delay 0 every 1 check yes collection/type 2 1*{types - 1} {types}
pair_style      gran/{style} {law}
pair_coeff      * *
timestep        ${{dt}}
group           proj type {types}
group           grains subtract all proj
{integ}fix             grav all gravity {bed['gravity']!r} vector 0 -1 0
fix             floor all wall/gran {style} {law} yplane 0.0 NULL
fix             vertical proj setforce 0.0 NULL 0.0
fix             twod all enforce2d
variable        py equal y[{atoms}]
variable        pvy equal vy[{atoms}]
fix             traj all print ${{every}} "$(step) ${{py}} ${{pvy}}" file ${{traj}} screen no
write_dump      all custom ${{masses}} id type mass radius modify format float %.17g
thermo          1000
run             ${{steps}}
"""
    Path(a.out, a.name).write_text(text)


def cmd_settle(a):
    """LAMMPS input that builds and settles a bed with the scenario's species and law, then write_data."""
    sc = tomllib.load(open(a.scenario, "rb"))
    bed, run = sc["bed"], sc["run"]
    if sc["material"].get("damping") != "always" or bed.get("bottom") != "standard":
        fail("settle: the scenario needs material.damping = \"always\" and bed.bottom = \"standard\"")
    style, law, extra = law_args(sc, a.law)
    rot = bool(sc.get("effects", {}).get("rotation", {}).get("enabled"))
    W, N = bed["width"], a.particles
    r1, m1, r2, m2 = bed["small_radius"], bed["small_mass"], bed["large_radius"], bed["large_mass"]
    rmax = max(r1, r2)
    ncol = int(W / (2.1 * rmax))  # lattice sites per row, spacing a >= 2.1 r_max, an integer number across the box
    spacing = W / ncol
    nrow = -(-N // ncol)
    jitter = 0.2 * (spacing - 2 * rmax)  # each site moved by up to +-jitter in x and y: no initial overlap
    top = (nrow + 1) * spacing
    g = bed["gravity"]
    dt = run["dt"]
    fall = math.sqrt(2 * top / g) + 0.1
    mean_m = (1 - bed["large_fraction"]) * m1 + bed["large_fraction"] * m2
    mean_r = (1 - bed["large_fraction"]) * r1 + bed["large_fraction"] * r2
    ke_stop = bed["relax_tolerance"] * mean_m * g * mean_r
    integ = "fix             integ all nve/sphere disc\n" if rot else "fix             integ all nve\n"
    text = f"""# LAMMPS input written by bench/compare_lammps.py settle from {a.scenario} (--law {a.law})
# a bed settled by LAMMPS itself: {ncol} x {nrow} lattice sites ({ncol * nrow} discs), spacing {spacing!r} m,
# large discs at random (number fraction {bed['large_fraction']!r}, seed {a.seed}), jittered by +-{jitter:.3g} m,
# dropped under gravity with the comparison's law and wall; done when KE per disc < {ke_stop:.3g} J
# (bed.relax_tolerance * mean(m) g mean(r)) or after {a.max_time} s; then write_data ${{out}} (-var out FILE)
{HEADER}{extra}region          box block 0 {W!r} 0 {top + 2 * spacing!r} {-rmax!r} {rmax!r} units box
create_box      2 box
lattice         sq {spacing!r}
region          sites block 0 {W - 0.5 * spacing!r} {0.5 * spacing!r} {(nrow + 0.5) * spacing!r} {-rmax!r} {rmax!r} units box
create_atoms    1 region sites
set             type 1 type/ratio 2 {bed['large_fraction']!r} {a.seed}
set             type 1 diameter {2 * r1!r}
set             type 2 diameter {2 * r2!r}
set             type 1 mass {m1!r}
set             type 2 mass {m2!r}
displace_atoms  all random {jitter!r} {jitter!r} 0.0 {a.seed + 1} units box
velocity        all set 0.0 0.0 0.0
neighbor        {bed['skin']!r} bin
comm_modify     vel yes
neigh_modify    delay 0 every 1 check yes
pair_style      gran/{style} {law}
pair_coeff      * *
timestep        {dt!r}
{integ}fix             grav all gravity {g!r} vector 0 -1 0
fix             floor all wall/gran {style} {law} yplane 0.0 NULL
fix             twod all enforce2d
compute         kec all ke
variable        kepd equal c_kec/atoms
thermo_style    custom step time atoms c_kec v_kepd
thermo          5000
run             {int(fall / dt)}
fix             calm all halt 500 v_kepd < {ke_stop!r} error continue
run             {int(a.max_time / dt)}
variable        settled_time equal time
print           "settled: t = ${{settled_time}} s, KE per disc ${{kepd}} J"
reset_timestep  0
write_data      ${{out}} nocoeff
"""
    Path(a.out, "in.settle").write_text(text)
    print(f"compare_lammps: settle input for {ncol * nrow} discs ({ncol} x {nrow} sites, spacing {1e3 * spacing:.4f} mm)")


def cmd_tiny(a):
    """A two-disc data file with the scenario's box width: lets molesim resolve a scenario without building a bed."""
    w = a.width
    Path(a.out).write_text(f"""LAMMPS data file: two discs (bench/compare_lammps.py tiny)

2 atoms
2 atom types

0 {w!r} xlo xhi
0 0.1 ylo yhi
-0.001 0.001 zlo zhi

Atoms # sphere

1 1 0.0012 1000.0 {0.25 * w!r} 0.0006 0
2 2 0.0018 1000.0 {0.75 * w!r} 0.0009 0
""")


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


def mass_check(csv, dump):
    """LAMMPS's masses (write_dump) against molesim's (CSV export): (identical, of, max rel. difference)."""
    ours = {}
    with open(csv) as f:
        rows = [l for l in f if not l.startswith("#")]
    cols = rows[0].strip().split(",")
    for l in rows[1:]:
        v = dict(zip(cols, l.strip().split(",")))
        ours[int(v["id"]) + 1] = float(v["mass_kg"])
    same = worst = 0.0
    text = Path(dump).read_text()
    if "ITEM: ATOMS id type mass radius" not in text:
        fail(f"{dump}: not a write_dump of id type mass radius")
    lam = [l.split() for l in text.split("ITEM: ATOMS id type mass radius", 1)[1].splitlines() if l.strip()]
    for t in lam:
        i, m = int(t[0]), float(t[2])
        if i in ours:
            same += m == ours[i]
            worst = max(worst, abs(m / ours[i] - 1.0))
    return int(same), len(ours), worst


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


def read_traj3(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    if not rows or len(rows[0]) < 3:
        fail(f"{path}: no trajectory (step y vy)")
    return [int(r[0]) for r in rows], [float(r[1]) for r in rows], [float(r[2]) for r in rows]


def metrics(t, depth, vel, v_stop, window, t_min=0.005):
    """Deepest point, final depth (mean over the last window), stop time (start of the first window
    of length `window` with |v| < v_stop throughout, after t_min; NaN when it never rests)."""
    import numpy as np
    t, depth, vel = map(np.asarray, (t, depth, vel))
    k = int(np.argmax(depth))
    last = t >= t[-1] - window - 1e-12
    slow = np.abs(vel) < v_stop
    stop = float("nan")
    start = None
    for i in range(len(t)):
        if not slow[i] or t[i] <= t_min:
            start = None
            continue
        if start is None:
            start = i
        if t[i] - t[start] >= window - 1e-12:
            stop = float(t[start])
            break
    return {"max_depth_mm": 1e3 * float(depth[k]), "t_max_depth_ms": 1e3 * float(t[k]),
            "final_depth_mm": 1e3 * float(depth[last].mean()), "stop_time_ms": 1e3 * stop}


def cmd_rest_report(a):
    """The whole trajectory until rest: LAMMPS (dt, 1 rank) is the reference; LAMMPS at dt/3 and on 2
    ranks give its own sensitivity, hence the tolerance; molesim is run with both friction caps."""
    import h5py
    import numpy as np
    out = Path(a.out)
    same, of, worst = mass_check(a.csv, out / f"masses_lammps_v{a.speeds.split()[0]}.txt")
    print(f"masses: {same} of {of} discs identical to the last bit in LAMMPS (max rel. difference {worst:.1e})")
    if worst > 1e-12:
        fail("LAMMPS's masses differ from molesim's (density convention)", 1)
    res = {"masses_identical": same, "speeds": {}, "factor": a.factor, "floors": {"depth_mm": a.floor_mm, "velocity_m_s": a.floor_v,
                                                        "stop_time_ms": a.floor_ms}}
    ok = True
    keys = ["traj_depth_mm", "traj_velocity_m_s", "max_depth_mm", "final_depth_mm", "stop_time_ms"]
    floors = {"traj_depth_mm": a.floor_mm, "traj_velocity_m_s": a.floor_v, "max_depth_mm": a.floor_mm,
              "final_depth_mm": a.floor_mm, "stop_time_ms": a.floor_ms}
    for v in a.speeds.split():
        tag = f"v{v}"
        runs = {}
        for name in ("ref", "dt3", "np2"):
            f = out / f"traj_lammps_{tag}_{name}.txt"
            if not f.exists():
                if name == "ref":
                    fail(f"{f}: missing")
                continue
            steps, y, vy = read_traj3(f)
            dtl = a.dt / 3 if name == "dt3" else a.dt
            runs["LAMMPS " + name] = (np.array(steps) * dtl, y[0] - np.array(y), -np.array(vy))
        for cap in ("compressive", "absolute"):
            f = out / f"molesim_{tag}_{cap}" / "results.h5"
            if not f.exists():
                continue
            g = h5py.File(f, "r")["trajectory"]
            runs["molesim " + cap] = (g["t"][:], g["depth"][:] - g["depth"][0], g["velocity"][:])
        tr, dr, vr = runs["LAMMPS ref"]
        table = {}
        for name, (tt, dd, vv) in runs.items():
            n = min(len(tt), len(tr))
            if np.max(np.abs(tt[:n] - tr[:n])) > 1e-3 * a.dt:
                fail(f"{tag} {name}: samples not at the reference's times")
            m = metrics(tt[:n], dd[:n], vv[:n], a.v_stop, a.window)
            m["traj_depth_mm"] = 1e3 * float(np.max(np.abs(dd[:n] - dr[:n])))
            m["traj_velocity_m_s"] = float(np.max(np.abs(vv[:n] - vr[:n])))
            m["duration_ms"] = 1e3 * float(tt[n - 1])
            table[name] = m
        ref = table["LAMMPS ref"]
        # identity window: while LAMMPS's own 1-vs-2-rank difference (round-off, amplified by the bed's
        # chaos) is still below --roundoff-mm, the same discrete law must agree far closer than any
        # physics change: molesim within --identity-factor x that
        ident = None
        if "LAMMPS np2" in runs:
            tn, dn, _ = runs["LAMMPS np2"]
            n = min(len(tn), len(tr))
            above = np.nonzero(np.abs(dn[:n] - dr[:n]) > 1e-3 * a.roundoff_mm)[0]
            kw = int(above[0]) if len(above) else n
            ident = {"window_ms": 1e3 * float(tr[kw - 1]), "limit_mm": a.identity_factor * a.roundoff_mm, "runs": {}}
            for name, (tt, dd, _) in runs.items():
                if name.startswith("molesim"):
                    ident["runs"][name] = 1e3 * float(np.max(np.abs(dd[:kw] - dr[:kw])))
        diff = lambda m, k: m[k] if k.startswith("traj") else abs(m[k] - ref[k])
        # the brief's tolerance: LAMMPS's own sensitivity to dt (dt/3) and to the rank count (2 ranks)
        spread = {k: max([diff(table[n], k) for n in table if n in ("LAMMPS dt3", "LAMMPS np2")] or [0.0]) for k in keys}
        tol = {k: a.factor * spread[k] + floors[k] for k in keys}
        passes = {}
        for name, m in table.items():
            if not name.startswith("molesim"):
                continue
            d = {k: diff(m, k) for k in keys}
            # a NaN stop time (never at rest) passes only if LAMMPS never rests either
            p = {k: (d[k] <= tol[k]) if not math.isnan(d[k]) else (math.isnan(m[k]) and math.isnan(ref[k])) for k in keys}
            if ident is not None:
                p["identity_window"] = ident["runs"][name] <= ident["limit_mm"]
            passes[name] = {"diff": d, "pass": p, "all": all(p.values())}
        res["speeds"][v] = {"runs": table, "spread": spread, "tolerance": tol, "identity": ident, "molesim": passes}
        print(f"\nspeed {v} m/s: depth below the release point, until {ref['duration_ms']:.0f} ms "
              f"(rest: |v| < {a.v_stop} m/s for {1e3 * a.window:.0f} ms)")
        print(f"  {'run':<22} {'deepest mm':>10} {'at ms':>7} {'final mm':>9} {'stop ms':>8} "
              f"{'max|dd| mm':>11} {'max|dv| m/s':>12}")
        for name, m in table.items():
            print(f"  {name:<22} {m['max_depth_mm']:10.3f} {m['t_max_depth_ms']:7.1f} {m['final_depth_mm']:9.3f} "
                  f"{m['stop_time_ms']:8.1f} {m['traj_depth_mm']:11.4f} {m['traj_velocity_m_s']:12.5f}")
        print(f"  {'tolerance':<22} {tol['max_depth_mm']:10.3f} {'':>7} {tol['final_depth_mm']:9.3f} "
              f"{tol['stop_time_ms']:8.1f} {tol['traj_depth_mm']:11.4f} {tol['traj_velocity_m_s']:12.5f}"
              f"   = {a.factor:g} x LAMMPS's own spread (dt/3, 2 ranks) + floor")
        if ident is not None:
            print(f"  identity window 0-{ident['window_ms']:.0f} ms (LAMMPS 1 vs 2 ranks within {a.roundoff_mm:g} mm): "
                  + ", ".join(f"{n} {x:.2e} mm" for n, x in ident["runs"].items()) + f" (limit {ident['limit_mm']:g} mm)")
        for name, pp in passes.items():
            bad = [k for k, x in pp["pass"].items() if not x]
            print(f"  {name}: {'ok' if pp['all'] else 'outside the tolerance in ' + ', '.join(bad)}")
        if a.must_pass in passes:
            ok &= passes[a.must_pass]["all"]
        elif a.must_pass:
            fail(f"no run '{a.must_pass}' for speed {v}")
    res["must_pass"] = a.must_pass
    res["pass"] = bool(ok)
    (out / "rest.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"\n{'PASS' if ok else 'FAIL'} ({a.must_pass} against LAMMPS until rest): results in {out}/rest.json")
    sys.exit(0 if ok else 1)


PROBE = """# bench/compare_lammps.py probe: {what}, LAMMPS gran/hooke, forces printed every step
units si
dimension 2
atom_style sphere
atom_modify map array
boundary p {ybc} p
region box block -0.01 0.01 {ylo} 0.01 -0.001 0.001
create_box 1 box
{atoms}
neighbor 0.001 bin
comm_modify vel yes
pair_style gran/hooke {k!r} 0.0 {en!r} {et!r} {mu!r} 1
pair_coeff * *
timestep {dt!r}
fix integ all nve
{wall}fix twod all enforce2d
variable fx equal fx[{i}]
variable fy equal fy[{i}]
variable px equal x[{i}]-x[1]*({i}-1)
variable py equal y[{i}]-y[1]*({i}-1)
variable rvx equal vx[{i}]-vx[1]*({i}-1)
variable rvy equal vy[{i}]-vy[1]*({i}-1)
fix p all print 1 "$(step) ${{px}} ${{py}} ${{rvx}} ${{rvy}} ${{fx}} ${{fy}}" file {out} screen no
run {steps}
"""


def cmd_probe(a):
    """Controlled experiments on LAMMPS's law (docs/lammps.md): two equal discs colliding obliquely, and a
    disc hitting the wall obliquely, with the paper's and a 20x damping; every step the force LAMMPS
    applied is compared with candidate laws evaluated at the half-step velocity (v - dt/2 F/m, the
    printed v being the full step) or the full-step one.  Prints the worst relative error per law."""
    import subprocess
    import numpy as np
    k, et, mu, dt, r, m = 1500.0, 8000.0, 0.674, 2e-6, 0.6e-3, 2.2e-5
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = {
        "two discs": dict(ybc="p", ylo=-0.01, i=2, wall="", atoms=(
            "create_atoms 1 single 0.0 0.0 0.0\ncreate_atoms 1 single 0.00119 0.0 0.0\n"
            "set group all diameter 0.0012\nset group all mass 2.2e-5\nvelocity all set 0 0 0\n"
            "set atom 2 vx -0.5 vy 0.3"), meff=m / 2, rel_m=m / 2),
        "disc on the wall": dict(ybc="m", ylo=0.0, i=1, atoms=(
            "create_atoms 1 single 0.0 0.000601 0.0\nset group all diameter 0.0012\nset group all mass 2.2e-5\n"
            "velocity all set 0 0 0\nset atom 1 vx 0.3 vy -0.5"), meff=m, rel_m=m),
    }
    laws = {"cap mu|F_n|, half-step v, m_eff": ("abs", 0.5, 1.0), "cap mu max(F_n,0)": ("max0", 0.5, 1.0),
            "F_n clamped at 0": ("clamp", 0.5, 1.0), "full-step v": ("abs", 0.0, 1.0), "m_eff halved": ("abs", 0.5, 0.5)}
    for en in (1e4, 2e5):
        for what, c in cases.items():
            wall = (f"fix floor all wall/gran hooke {k!r} 0.0 {en!r} {et!r} {mu!r} 1 yplane 0.0 NULL\n"
                    if c["ybc"] == "m" else "")
            f = out / f"probe_{what.replace(' ', '_')}_{en:g}.txt"
            text = PROBE.format(what=what, ybc=c["ybc"], ylo=c["ylo"], atoms=c["atoms"], k=k, en=en, et=et, mu=mu,
                                dt=dt, wall=c.get("wall", wall) or wall, i=c["i"], out=f, steps=400)
            (out / "in.probe").write_text(text)
            subprocess.run(["lmp", "-in", str(out / "in.probe"), "-log", "none", "-screen", "none"], check=True)
            d = np.loadtxt(f)[1:]
            worst = {}
            tens = 0
            for name, (cap, half, mf) in laws.items():
                w = 0.0
                for _, px, py, rvx, rvy, fx, fy in d:
                    F = np.array([fx, fy])
                    # relative velocity at the half step: both discs kicked by -+F/m (equal masses)
                    vh = np.array([rvx, rvy]) - half * dt * F / c["rel_m"]
                    if c["ybc"] == "m":
                        delta, n = r - py, np.array([0.0, 1.0])  # n: from the wall to the disc
                    else:
                        dist = math.hypot(px, py)
                        delta, n = 2 * r - dist, np.array([px, py]) / dist
                    if delta <= 0:
                        continue
                    me = mf * c["meff"]
                    vn = vh @ n  # > 0 separating
                    vt = vh - vn * n
                    vrel = float(np.linalg.norm(vt))
                    fn = k * delta - me * en * vn
                    if name.startswith("cap mu|") and fn < 0:
                        tens += 1
                    if cap == "clamp":
                        fn = max(fn, 0.0)
                    capv = mu * (abs(fn) if cap == "abs" else max(fn, 0.0))
                    ft = min(capv, me * et * vrel)
                    fexp = fn * n - (ft * vt / vrel if vrel > 0 else 0.0)
                    w = max(w, float(np.max(np.abs(fexp - F))) / float(np.max(np.abs(F))))
                worst[name] = w
            print(f"{what}, eta_n = {en:g}/s ({tens} steps with a tensile F_n): worst relative force error  "
                  + "  ".join(f"{n}: {w:.1e}" for n, w in worst.items()))


def main():
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    i = sub.add_parser("input")
    i.add_argument("--scenario", required=True)
    i.add_argument("--data", required=True)
    i.add_argument("--steps", type=int, required=True)
    i.add_argument("--out", required=True)
    i.add_argument("--name", default="in.bench")
    i.add_argument("--law", choices=["hooke", "spring"], default="hooke")
    i.add_argument("--apply-same", action="store_true",
                   help="treat the scenario as run with material.damping=always bed.bottom=standard")
    s = sub.add_parser("settle")
    s.add_argument("--scenario", required=True)
    s.add_argument("--particles", type=int, required=True)
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--max-time", type=float, default=3.0)
    s.add_argument("--law", choices=["hooke", "spring"], default="hooke")
    s.add_argument("--out", required=True)
    y = sub.add_parser("tiny")
    y.add_argument("--width", type=float, required=True)
    y.add_argument("--out", required=True)
    r = sub.add_parser("report")
    r.add_argument("--out", required=True)
    r.add_argument("--cores", required=True)
    r.add_argument("--pairs", type=int, required=True)
    r.add_argument("--steps", type=int, required=True)
    r.add_argument("--check-ms", type=float, required=True)
    r.add_argument("--tol-mm", type=float, required=True)
    r.add_argument("--csv", required=True)
    q = sub.add_parser("rest-report")
    q.add_argument("--out", required=True)
    q.add_argument("--speeds", required=True)
    q.add_argument("--dt", type=float, required=True)
    q.add_argument("--v-stop", type=float, default=0.01)
    q.add_argument("--window", type=float, default=0.05)
    q.add_argument("--factor", type=float, default=2.0)
    q.add_argument("--floor-mm", type=float, default=0.01)
    q.add_argument("--floor-v", type=float, default=0.005)
    q.add_argument("--floor-ms", type=float, default=2.0)
    q.add_argument("--must-pass", default="molesim absolute")
    q.add_argument("--csv", required=True)
    q.add_argument("--roundoff-mm", type=float, default=1e-3)
    q.add_argument("--identity-factor", type=float, default=10.0)
    pr = sub.add_parser("probe")
    pr.add_argument("--out", required=True)
    a = ap.parse_args()
    {"probe": cmd_probe, "input": cmd_input, "settle": cmd_settle, "tiny": cmd_tiny, "report": cmd_report,
     "rest-report": cmd_rest_report}[a.cmd](a)


if __name__ == "__main__":
    main()
