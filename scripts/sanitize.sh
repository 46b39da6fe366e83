#!/usr/bin/env bash
# The library, the CLI and a reduced test suite built with sanitizers (gcc, -O1 with line tables,
# the CLI without its operator-new replacement), then run:
#  - address: AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/, CMake HEARTMESH_SANITIZE)
#    on the analytic shapes and graphs, the readers and writers, the CLI's bad inputs and faults;
#  - thread: ThreadSanitizer (build-tsan/, HEARTMESH_TSAN; parallel loops on std::thread, as
#    src/core/parallel.cpp says why) on every thread-count test and one whole in-process run of the
#    small phantom, on at least 4 threads whatever the machine.
# With both, the two suites run side by side once both are built. FILTER, a GoogleTest filter,
# replaces the kind's own (with one kind only). scripts/test.sh runs both.
# Usage: scripts/sanitize.sh [address|thread|both] [FILTER]
set -euo pipefail
cd "$(dirname "$0")/.."
kind=${1:-both}
case "$kind" in address | thread | both) ;; *) echo "usage: scripts/sanitize.sh [address|thread|both] [FILTER]"; exit 2 ;; esac
bash scripts/install-deps.sh
# -O1 and line tables only: a third of RelWithDebInfo's build time, and reports still name lines.
flags=(-G Ninja -DCMAKE_BUILD_TYPE=None "-DCMAKE_CXX_FLAGS=-O1 -g1 -fno-omit-frame-pointer")
# The whole CLI runs (a killed run and its rerun, a DICOM series' identifiers) are left to the
# plain suite: under ASan they take a minute and a half and exercise what Cli.* runs already do.
address_filter='Stuff*:Laplace.*:Fibres.*:ValvePlanes.*:Caps.*:Plausibility.*:SegmentVein*:SegmentWalls.*:SegmentBranches.*:CurateGreatVessels.*:VolumeIo.*:MeshIo*:FuzzFindings.*:ExtractBadInput.*:Cli.*:SegmentationTable.*:SegmentationPool.*'
address_filter+='-Cli.AKilledRunLeavesNoSummaryAndTheNextRunGivesACleanRunsFiles:Cli.NoPatientIdentifierOfADicomSeriesReachesAnyOutput'
thread_filter='*ThreadCount*:Extract.BloodOfTwoLevels*:EnhancementPhantom.*:PipelineStages.StagesWhoseInputsAreNotOnDisk*'
if [ $# -ge 2 ]; then address_filter=$2 thread_filter=$2; fi
build() {  # DIR OPTION (the tests' target builds the CLI too: the CLI tests run it)
  cmake -S . -B "$1" "${flags[@]}" "-D$2=ON" >/dev/null
  cmake --build "$1" --parallel "$(nproc)" --target heartmesh_tests
}
run_address() {
  # Debian's TBB and ITK are not instrumented: leaks in their static state are not ours.
  ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$PWD/scripts/ubsan.supp \
    build-asan/tests/heartmesh_tests --gtest_filter="$address_filter" --gtest_brief=1
}
run_thread() {
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp \
    build-tsan/tests/heartmesh_tests --gtest_filter="$thread_filter" --gtest_brief=1
}
if [ "$kind" = address ]; then build build-asan HEARTMESH_SANITIZE && run_address && exit 0; exit 1; fi
if [ "$kind" = thread ]; then build build-tsan HEARTMESH_TSAN && run_thread && exit 0; exit 1; fi
build build-asan HEARTMESH_SANITIZE
build build-tsan HEARTMESH_TSAN
timed() {  # runs a suite and says how long it took
  local t0=$SECONDS
  "$@"
  local rc=$?
  echo "sanitize: $* took $((SECONDS - t0)) s"
  return $rc
}
timed run_address >build-asan/sanitize.log 2>&1 &
address=$!
timed run_thread >build-tsan/sanitize.log 2>&1 &
thread=$!
status=0
wait $address || status=1
echo "sanitize: address (ASan + UBSan):"; cat build-asan/sanitize.log
wait $thread || status=1
echo "sanitize: thread (TSan):"; cat build-tsan/sanitize.log
[ $status -eq 0 ] && echo "sanitize: both suites clean" || echo "sanitize: a suite above FAILED"
exit $status
