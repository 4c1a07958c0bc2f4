#!/usr/bin/env bash
# A run that built its bed and one that read it from the cache give identical results.h5 (h5diff,
# exact) and summary.json apart from the named fields that say where the bed came from and the wall
# times; and a bed built at another thread count is a different cache entry (never reused).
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
[ "$(from_cache "$work/t2/summary.json")" = False ] || fail "the 2-thread run reused the 1-thread bed"
n2=$(ls "$MOLESIM_CACHE/beds" | wc -l)
[ "$n2" -eq $((n1 + 1)) ] || fail "expected one more cache entry, have $n1 then $n2"
echo "built and cached beds give identical results; another thread count builds its own bed"
