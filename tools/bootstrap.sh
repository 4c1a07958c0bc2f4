#!/usr/bin/env bash
# Set up a fresh Debian 12 machine, build molesim (Release, build/molesim), then either run the main
# job or the whole test suite.   Usage:  bash tools/bootstrap.sh run|test|build
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-run}"

PKGS=(cmake ninja-build g++ pkg-config libeigen3-dev libsundials-dev libboost-dev libhdf5-dev hdf5-tools
      catch2 nlohmann-json3-dev libcli11-dev libtomlplusplus-dev libbenchmark-dev libopenmpi-dev openmpi-bin
      python3-numpy python3-matplotlib python3-h5py
      lammps                                 # bench/compare_lammps and ctest lammps_agreement_until_rest_short (~20 s)
      liblammps-dev                          # the LAMMPS bed engine (bed.engine = "lammps", coupling/lammps_bed.cpp)
      paraview python3-paraview ffmpeg)   # pvpython for the XDMF test (ctest -L viz); ffmpeg for the impact movie
missing=()
for p in "${PKGS[@]}"; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "== installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

echo "== building (Release) in build/"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"

case "$what" in
  run)
    # the main job: the hammering scenario (MOLESIM_MAIN=tips runs the single-impact tip study instead)
    if [ "${MOLESIM_MAIN:-hammer}" = tips ]; then
      ./build/molesim tips scenarios/tip_study.toml --out out/tip_study
    else
      ./build/molesim hammer scenarios/hammering.toml --out out/hammering
    fi ;;
  test)
    (cd build && ctest --output-on-failure -j 2 --timeout 1500)
    # The short "sanitize" subset again under AddressSanitizer + UndefinedBehaviorSanitizer
    # (docs/fuzzing.md; MOLESIM_CI_SANITIZE=0 skips it): any report fails the step.
    if [ "${MOLESIM_CI_SANITIZE:-1}" != 0 ]; then
      echo "== building with ASan + UBSan (RelWithDebInfo) in build-asan/"
      cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMOLESIM_SANITIZE=ON >/dev/null
      cmake --build build-asan -j "$(nproc)" --target molesim_sanitize_subset
      (cd build-asan && ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1 \
         UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
         ctest -L sanitize --output-on-failure -j 2 --timeout 900)
    fi ;;
  build) ;;
  *) echo "usage: bash tools/bootstrap.sh run|test|build" >&2; exit 2 ;;
esac
