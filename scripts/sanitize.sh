#!/usr/bin/env bash
# The library, the CLI and the test suite built with AddressSanitizer and UndefinedBehaviorSanitizer
# (gcc, build-asan/, the CLI without its operator-new replacement), then a reduced suite run:
# the analytic shapes and graphs, the readers and writers, the CLI's bad inputs and faults
# (FILTER, a GoogleTest filter, replaces it). Not yet part of scripts/test.sh: a second full
# build takes about as long as the first (docs/reliability.md, "Not yet").
# Usage: scripts/sanitize.sh [FILTER]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
filter=${1:-'Stuff*:Laplace.*:Fibres.*:ValvePlanes.*:Caps.*:Plausibility.*:SegmentVein*:SegmentWalls.*:SegmentBranches.*:CurateGreatVessels.*:VolumeIo.*:MeshIo*:FuzzFindings.*:ExtractBadInput.*:Cli.*'}
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHEARTMESH_SANITIZE=ON >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target heartmesh_tests heartmesh_cli
# Debian's TBB and ITK are not instrumented: leaks in their static state are not ours.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$PWD/scripts/ubsan.supp
build-asan/tests/heartmesh_tests --gtest_filter="$filter"
