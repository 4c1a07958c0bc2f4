#!/usr/bin/env bash
# A run that built its bed and one that read it from the cache give identical results.h5 (h5diff,
# exact) and summary.json apart from the named fields that say where the bed came from and the wall
# times; and a run at another thread count reuses the bed (the pair sums are the same at any thread
# count, granular/forces.cpp) and gives the same results.h5.
#   usage: cache_compare.sh MOLESIM SOURCE_DIR WORK_DIR
set -uo pipefail
bin="$1"; src="$2"; work="$3"
rm -rf "$work"; mkdir -p "$work"
export MOLESIM_CACHE="$work/cache"   # private and empty: the first run must build
fail() { echo "FAILED: $*"; exit 1; }
from_cache() { /usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["bed_from_cache"])' "$1"; }

# rotation on: the cache must keep the discs' angles and spins, not only positions
args=(impact "$src/scenarios/tip_study.toml" --set bed.particles=800 --set bed.width=0.04 --set run.duration=0.03
      --set effects.rotation.enabled=true --set run.threads=1 -q --no-plot)
"$bin" "${args[@]}" --out "$work/built" || fail "first run"
"$bin" "${args[@]}" --out "$work/cached" || fail "second run"
[ "$(from_cache "$work/built/summary.json")" = False ] || fail "the first run did not build its bed"
[ "$(from_cache "$work/cached/summary.json")" = True ] || fail "the second run did not read the cache"
h5diff "$work/built/results.h5" "$work/cached/results.h5" || fail "results.h5 differ (h5diff above)"
/usr/bin/python3 "$src/tests/app/compare_summaries.py" "$work/built/summary.json" "$work/cached/summary.json" \
  wall_s impact_wall_s bed_build_wall_s bed_from_cache || fail "summary.json differ"
n1=$(ls "$MOLESIM_CACHE/beds" | wc -l)
"$bin" "${args[@]/run.threads=1/run.threads=2}" --out "$work/t2" || fail "2-thread run"
[ "$(from_cache "$work/t2/summary.json")" = True ] || fail "the 2-thread run did not reuse the 1-thread bed"
n2=$(ls "$MOLESIM_CACHE/beds" | wc -l)
[ "$n2" -eq "$n1" ] || fail "expected no new cache entry, have $n1 then $n2"
# every dataset bit for bit (the scenario attribute records run.threads, so h5diff of the files differs there)
/usr/bin/python3 - "$work/built/results.h5" "$work/t2/results.h5" <<'PY' || fail "the 2-thread run's datasets differ"
import sys, h5py, numpy as np
a, b = (h5py.File(p, "r") for p in sys.argv[1:3])
names = []
a.visit(lambda k: names.append(k) if isinstance(a[k], h5py.Dataset) else None)
bad = [k for k in names if k not in b or a[k].shape != b[k].shape or a[k][()].tobytes() != b[k][()].tobytes()]
print(f"{len(names)} datasets, {len(bad)} differ: {bad[:5]}")
sys.exit(1 if bad or not names else 0)
PY
echo "built and cached beds give identical results; another thread count reuses the bed, same results"
