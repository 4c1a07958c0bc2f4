#!/usr/bin/env bash
# `mpirun -np 2 molesim tips|hammer` gives the serial run's results bit for bit (same run.threads),
# and bad input exits 2 on every rank with one line on stderr, without a hang.
# With "spread", MOLESIM is tests/spread_check (the spread() API itself, run on 2 ranks).
#   usage: mpi_compare.sh MOLESIM SOURCE_DIR WORK_DIR tips|hammer|input|spread
# Exit 77 (ctest SKIP_RETURN_CODE) only when mpirun is not installed.
set -uo pipefail
bin="$1"; src="$2"; work="$3"; what="$4"
command -v mpirun >/dev/null 2>&1 || { echo "mpirun not found: skipped"; exit 77; }
# root in CI needs --allow-run-as-root; --oversubscribe lets 2 ranks start on a 1-core machine
MPIRUN=(mpirun -np 2 --oversubscribe --allow-run-as-root)
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
declare -a WALL_FIELDS  # the wall-clock fields of the command's summary.json

compare() {  # serial vs MPI: HDF5 bit for bit (h5diff without tolerance compares exactly), summary
  local kind="$1"; shift
  case "$kind" in
    tips) WALL_FIELDS=(wall_s bed_build_wall_s) ;;
    hammer) WALL_FIELDS=(wall_s run_wall_s bed_build_wall_s time_split) ;;  # time_split: wall times, of this process's runs only
  esac
  "$bin" "$kind" "$@" --out "$work/serial" -q --no-plot || fail "serial $kind run"
  "${MPIRUN[@]}" "$bin" "$kind" "$@" --out "$work/mpi" -q --no-plot || fail "mpirun $kind run"
  h5diff "$work/serial/results.h5" "$work/mpi/results.h5" || fail "results.h5 differ (h5diff above)"
  # the fields that may differ: wall-clock times, the rank count, and where the bed came from (the
  # serial run may have built it, the MPI run then reads it from the cache)
  /usr/bin/python3 -c 'import json, sys; a, b = (json.load(open(p))["mpi_ranks"] for p in sys.argv[1:3]); assert (a, b) == (1, 2), (a, b)' \
    "$work/serial/summary.json" "$work/mpi/summary.json" || fail "mpi_ranks"
  /usr/bin/python3 "$src/tests/app/compare_summaries.py" "$work/serial/summary.json" "$work/mpi/summary.json" \
    mpi_ranks "${WALL_FIELDS[@]}" bed_from_cache || fail "summary.json differ"
  # only rank 0 writes: the same files as the serial run, no stray temporaries from other ranks
  [ "$(ls "$work/mpi")" = "$(ls "$work/serial")" ] || fail "files differ: $(ls "$work/mpi") vs $(ls "$work/serial")"
  for f in scenario.toml results.xmf; do
    [ ! -e "$work/serial/$f" ] || cmp "$work/serial/$f" "$work/mpi/$f" || fail "$f differs"
  done
  echo "serial and mpirun -np 2 $kind runs identical"
}

case "$what" in
  tips)  # 2 cones + the wall contrast's 2 bottoms (probes): 4 runs, 2 per rank
    compare tips "$src/scenarios/tip_study.toml" --set bed.particles=1500 --set bed.width=0.05 \
      --set "tips.angles_deg=[90,60]" --set tips.ogive=false --set run.duration=0.05 --set run.threads=1 ;;
  hammer)  # hammer.compare_tips: one run per tip
    compare hammer "$src/scenarios/hammer_tips.toml" --set bed.particles=2000 --set bed.width=0.08 \
      --set mole.initial_depth=0.02 --set hammer.strokes=1 --set hammer.stroke_max_time=0.02 \
      --set "tips.angles_deg=[90,60]" --set tips.ogive=false --set run.threads=1 ;;
  spread)
    "${MPIRUN[@]}" "$bin" || fail "spread_check on 2 ranks" ;;
  input)
    "${MPIRUN[@]}" "$bin" tips "$src/scenarios/tip_study.toml" --set bed.width=100 --out "$work/bad" \
      >"$work/stdout" 2>"$work/stderr"
    rc=$?
    [ "$rc" -eq 2 ] || fail "exit code $rc, expected 2"
    n=$(grep -c "^molesim: error: " "$work/stderr")
    [ "$n" -eq 1 ] || fail "$n error lines (one expected): $(cat "$work/stderr")"
    grep -q "bed.width" "$work/stderr" || fail "the message does not name the key"
    [ ! -e "$work/bad/results.h5" ] || fail "a result file was written"
    echo "bad input under mpirun: exit 2, one line: $(grep '^molesim: error' "$work/stderr")" ;;
  *) echo "usage: $0 MOLESIM SOURCE_DIR WORK_DIR tips|hammer|input|spread"; exit 2 ;;
esac
