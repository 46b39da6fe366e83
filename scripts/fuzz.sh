#!/usr/bin/env bash
# Fuzzes our own parsers with libFuzzer under AddressSanitizer and UndefinedBehaviorSanitizer
# (Debian's clang): the recipe's JSON, .rawiv, the NIfTI checks on a file's own bytes, the PLY /
# OFF / OBJ / STL readers, the .vtu reader and our handling of a DICOM series' slice geometry
# (harnesses in tests/fuzz/). Each harness is built from the sources it needs alone (no ITK),
# runs for SECONDS (default 30) from the seeds in tests/fuzz/corpus/<harness>/ and the corpus
# kept in CORPUS (default build/fuzz/corpus), and prints its executions; harnesses run side by
# side, one per core. A crash, a sanitizer report or a leak fails the script; the input is kept
# as build/fuzz/crash-<harness>-* (turn it into a regression test: tests/mesh_io_test.cpp,
# tests/volume_io_test.cpp, FuzzFindings.*).
# Usage: scripts/fuzz.sh [SECONDS] [CORPUS] [HARNESS...]; bench/fuzz.sh runs it for 10 minutes per
# harness. HARNESS names the ones to run (default all).
set -uo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
out=build/fuzz
corpus=${2:-$out/corpus}
mkdir -p "$out" "$corpus"
cxx=clang++
command -v "$cxx" >/dev/null || { echo "fuzz: clang++ absent (scripts/install-deps.sh installs it)"; exit 1; }
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -Iinclude -Isrc -I/usr/include/eigen3)
declare -A sources=(
  [recipe]="src/pipeline/recipe.cpp src/surface/surface_params.cpp src/curate/curate_params.cpp
            src/offset/offset_params.cpp src/stuff/stuff_params.cpp src/segment/assignments.cpp
            src/segment/enhanced_sides.cpp src/surface/smooth_surface_params.cpp"
  [rawiv]="src/io/rawiv.cpp src/core/atomic_file.cpp"
  [nifti_check]="src/io/completeness.cpp"
  [surface]="src/io/surface_io.cpp src/io/vtk_xml.cpp src/core/parallel.cpp src/core/atomic_file.cpp
             src/core/geometry.cpp"
  [vtu]="src/io/mesh_io.cpp src/io/vtk_xml.cpp src/core/parallel.cpp src/mesh/valves.cpp src/core/atomic_file.cpp
         src/core/geometry.cpp"
  [dicom_stack]="src/io/slice_stack.cpp src/core/parallel.cpp src/core/geometry.cpp"
)
harnesses=(recipe rawiv nifti_check surface vtu dicom_stack)
if [ $# -ge 3 ]; then harnesses=("${@:3}"); fi
# One harness per core at a time (each fuzzer is one process): its build, then its run.
fuzz_one() {
  local h=$1 bin=$out/fuzz_$1
  # shellcheck disable=SC2086  # the source list splits into files
  if ! "$cxx" "${flags[@]}" tests/fuzz/fuzz_$h.cpp ${sources[$h]} -lz -ldeflate -ltbb -o "$bin" 2>"$out/build_$h.log"; then
    echo "fuzz: $h does not build (see $out/build_$h.log)" >"$out/result_$h"
    return 1
  fi
  mkdir -p "$corpus/$h"
  cp -n tests/fuzz/corpus/$h/* "$corpus/$h/" 2>/dev/null
  "$bin" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$out/crash-$h-" \
    "$corpus/$h" >"$out/run_$h.log" 2>&1
  local rc=$?
  local runs
  runs=$(grep -Eo 'Done [0-9]+ runs' "$out/run_$h.log" | grep -Eo '[0-9]+' || echo 0)
  if [ $rc -ne 0 ]; then
    echo "fuzz: $h FAILED after $(grep -Eo '^#[0-9]+' "$out/run_$h.log" | tail -1) executions:" \
         "$(grep -E 'SUMMARY|ERROR' "$out/run_$h.log" | head -1)" >"$out/result_$h"
    return 1
  fi
  echo "fuzz: $h clean, $runs executions in $seconds s, corpus $(ls "$corpus/$h" | wc -l) inputs" >"$out/result_$h"
}
failed=0
jobs=$(nproc)
for ((i = 0; i < ${#harnesses[@]}; i += jobs)); do
  pids=()
  for h in "${harnesses[@]:i:jobs}"; do
    fuzz_one "$h" &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p" || failed=1; done
done
for h in "${harnesses[@]}"; do cat "$out/result_$h"; done
exit $failed
