#!/usr/bin/env bash
# Behaviour unchanged (issue 13): short shipped runs on 1 thread -- an impact, a two-tip study, a
# 3-stroke hammer and a small diagnosis -- hashed dataset by dataset (checksums.py) and compared with
# the checksums recorded before the code was moved (golden.txt), bit for bit.
#   usage: run.sh MOLESIM SOURCE_DIR WORK_DIR TOOLCHAIN check|record
# The checksums hold for the toolchain that recorded them (compiler, version, build type, flags): on
# another one the test is skipped (exit 77), since another compiler may round differently.
set -uo pipefail
bin="$1"; src="$2"; work="$3"; toolchain="$4"; mode="$5"
here="$src/tests/app/checksums"; golden="$here/golden.txt"
fail() { echo "FAILED: $*"; exit 1; }
if [ "$mode" = check ]; then
  recorded="$(sed -n 's/^# toolchain: //p' "$golden")"
  [ "$recorded" = "$toolchain" ] || { echo "recorded on '$recorded', this build is '$toolchain': skipped"; exit 77; }
fi
rm -rf "$work"; mkdir -p "$work"
export MOLESIM_CACHE="$work/cache" OMP_NUM_THREADS=1
common=(--set run.threads=1 -q --no-plot)
"$bin" impact "$src/scenarios/tip_study.toml" --set bed.particles=800 --set bed.width=0.04 --set run.duration=0.03 \
  --set run.snapshots=2 "${common[@]}" --out "$work/impact" || fail "impact"
# a bed of four chunks of the pair stage (granular/forces.cpp chunk_count: one per 512 discs, a power of
# two), beside the smaller runs (one or two chunks)
"$bin" impact "$src/scenarios/tip_study.toml" --set bed.particles=2600 --set bed.width=0.07 --set run.duration=0.02 \
  --set run.snapshots=1 "${common[@]}" --out "$work/impact_chunked" || fail "impact_chunked"
"$bin" tips "$src/scenarios/tip_study.toml" --set bed.particles=1500 --set bed.width=0.05 --set "tips.angles_deg=[90,60]" \
  --set tips.ogive=false --set run.duration=0.05 "${common[@]}" --out "$work/tips" || fail "tips"
"$bin" hammer "$src/scenarios/hammering.toml" --set bed.particles=2000 --set bed.width=0.08 --set mole.initial_depth=0.02 \
  --set hammer.strokes=3 --set hammer.stroke_max_time=0.02 "${common[@]}" --out "$work/hammer" || fail "hammer"
small=(--set bed.particles=600 --set bed.width=0.04 --set run.duration=0.02)
"$bin" export-data "${small[@]}" --set effects.tether_drag.enabled=true --set effects.tether_drag.force=0.5 \
  --workers 1 --out "$work/data.h5" || fail "export-data"
"$bin" diagnose --data "$work/data.h5" "${small[@]}" --effects tether_drag --iterations 1 --ensemble 1 --workers 1 \
  -q --no-plot --out "$work/diagnosis" || fail "diagnose"
/usr/bin/python3 "$here/checksums.py" "$work/impact" "$work/impact_chunked" "$work/tips" "$work/hammer" "$work/diagnosis" > "$work/checksums.txt" \
  || fail "checksums.py"
if [ "$mode" = record ]; then
  { echo "# toolchain: $toolchain"; cat "$work/checksums.txt"; } > "$golden"
  echo "recorded $(wc -l < "$work/checksums.txt") checksums in $golden"
  exit 0
fi
# every recorded checksum must be there unchanged; a dataset that is new (a format that gained one)
# is listed, not a failure
grep -v '^#' "$golden" | sort > "$work/recorded.txt"
comm -23 "$work/recorded.txt" <(sort "$work/checksums.txt") > "$work/lost.txt"
comm -13 "$work/recorded.txt" <(sort "$work/checksums.txt") > "$work/new.txt"
[ ! -s "$work/new.txt" ] || { echo "new since the recording (not compared):"; cut -d' ' -f1 "$work/new.txt"; }
if [ -s "$work/lost.txt" ]; then
  echo "changed or missing since the recording:"; cut -d' ' -f1 "$work/lost.txt"
  fail "$(wc -l < "$work/lost.txt") of $(wc -l < "$work/recorded.txt") recorded checksums differ"
fi
echo "$(wc -l < "$work/recorded.txt") recorded checksums identical"
