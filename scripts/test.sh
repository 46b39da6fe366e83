#!/usr/bin/env bash
# Installs what is needed, builds, checks the house style (scripts/lint.sh: clang-format and
# clang-tidy), runs the whole test suite (CTest, GoogleTest; pytest for the Python module), fuzzes the parsers for 30 s each
# (scripts/fuzz.sh) and runs reduced suites under ASan + UBSan and under ThreadSanitizer
# (scripts/sanitize.sh; docs/reliability.md says which tests).
# Tests that need ../shared/data skip with a visible message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
bash scripts/lint.sh
(cd build && ctest --output-on-failure --parallel "$(nproc)" --timeout 1500)
# The Python module: importable by Debian's python3 after scripts/build.sh, then its pytest suite.
(cd / && /usr/bin/python3 -c "import heartmesh")
PYTHONPATH=$PWD/build/python HEARTMESH_CLI=$PWD/build/heartmesh /usr/bin/python3 -m pytest -q -p no:cacheprovider python/tests
# Our parsers under libFuzzer with AddressSanitizer and UBSan, 30 s each (bench/fuzz.sh: 10 min).
bash scripts/fuzz.sh 30
# Reduced suites under AddressSanitizer + UBSan, then ThreadSanitizer (their own builds, -O1).
bash scripts/sanitize.sh both
