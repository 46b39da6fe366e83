#!/usr/bin/env bash
# Installs what is needed, builds, checks the house style (scripts/lint.sh: clang-format and
# clang-tidy), runs the whole test suite (CTest, GoogleTest; pytest for the Python module), fuzzes the parsers for 30 s each
# (scripts/fuzz.sh) and runs reduced suites under ASan + UBSan and under ThreadSanitizer
# (scripts/sanitize.sh; docs/reliability.md says which tests).
# Tests that need ../shared/data skip with a visible message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
step() {  # runs a step and says how long it took (the suite's budget: README)
  local t0=$SECONDS
  "$@"
  echo "test.sh: '$*' took $((SECONDS - t0)) s"
}
step bash scripts/build.sh
step bash scripts/lint.sh
ctest_all() { (cd build && ctest --output-on-failure --parallel "$(nproc)" --timeout 1500); }
step ctest_all
# The Python module: importable by Debian's python3 after scripts/build.sh, then its pytest suite.
(cd / && /usr/bin/python3 -c "import heartmesh")
step env PYTHONPATH="$PWD/build/python" HEARTMESH_CLI="$PWD/build/heartmesh" \
  /usr/bin/python3 -m pytest -q -p no:cacheprovider python/tests
# Our parsers under libFuzzer with AddressSanitizer and UBSan, 30 s each (bench/fuzz.sh: 10 min).
step bash scripts/fuzz.sh 30
# Reduced suites under AddressSanitizer + UBSan and ThreadSanitizer (their own builds, -O1).
step bash scripts/sanitize.sh both
echo "test.sh: all passed in $SECONDS s"
