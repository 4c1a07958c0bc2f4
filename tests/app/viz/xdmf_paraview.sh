#!/usr/bin/env bash
# CTest: a tiny impact, a two-tip study, a hammer stroke and (with the LAMMPS engine) a 3D impact of spheres written by molesim, opened with each of ParaView's
# XDMF readers: the default one (File > Open / OpenDataFile), the legacy XDMF Reader and the Xdmf3 readers
# (pv_check_xdmf.py; pvpython, readers only: no rendering, so no X display is needed).  All three runs (impact,
# tips, hammer) are checked, then the test fails if any failed.  Skips (code 77) without pvpython.
set -euo pipefail
molesim="$1"; here="$(cd "$(dirname "$0")" && pwd)"
command -v pvpython >/dev/null || { echo "pvpython not found (Debian: apt-get install paraview python3-paraview): skipped"; exit 77; }
d="$(mktemp -d)"; trap 'rm -rf "$d"' EXIT
cat > "$d/tiny.toml" <<'TOML'
[run]
dt = 3e-5
duration = 0.012
snapshots = 3
sample_every = 1e-3
threads = 1
plot = false
[bed]
particles = 600
width = 0.04
[penetrator]
shape = "cone"
angle_deg = 60.0
speed = 1.0
base_width = 0.01
base_height = 0.005
[tips]
angles_deg = [90.0, 45.0]
ogive = false
TOML
"$molesim" impact "$d/tiny.toml" --quiet --out "$d/impact"
"$molesim" tips "$d/tiny.toml" --quiet --set run.snapshots=2 --out "$d/tips"
"$molesim" hammer "$d/tiny.toml" --quiet --set bed.particles=1500 --set mole.initial_depth=0.02 --set mole.diameter=0.02 --set hammer.strokes=1 \
  --set hammer.stroke_max_time=0.03 --out "$d/hammer"
runs="impact:1 tips:2 hammer:1"
# 3D spheres (bed.dimension = 3, the LAMMPS engine), when this molesim has it: a small bed, a ball
if "$molesim" check "$d/tiny.toml" --set bed.engine=lammps --set bed.dimension=3 --set material.damping=always \
     --set material.friction_cap=absolute --set bed.bottom=standard --set run.integrator=verlet --set run.dt=2e-5 >/dev/null 2>&1; then
  "$molesim" impact "$d/tiny.toml" --quiet --set bed.engine=lammps --set bed.dimension=3 --set material.damping=always \
    --set material.friction_cap=absolute --set bed.bottom=standard --set run.integrator=verlet --set run.dt=2e-5 --set bed.particles=400 \
    --set bed.width=0.05 --set bed.small_radius=2e-3 --set bed.large_radius=3e-3 --set bed.relax_max_time=0.5 \
    --set penetrator.shape=disc --set penetrator.radius=0.0122 --set penetrator.mass=0.0112 --out "$d/impact3d"
  runs="$runs impact3d:1"
fi
export OMPI_MCA_plm=isolated OMPI_MCA_btl_vader_single_copy_mechanism=none
failed=()
for run in $runs; do
  echo "== ${run%%:*}"
  pvpython "$here/pv_check_xdmf.py" "$d/${run%%:*}" "${run##*:}" || failed+=("${run%%:*}")
done
[ ${#failed[@]} -eq 0 ] || { echo "FAILED: ParaView does not read the snapshots of: ${failed[*]}"; exit 1; }
