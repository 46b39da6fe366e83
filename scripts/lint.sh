#!/usr/bin/env bash
# The house style, checked (after scripts/build.sh, which writes build/compile_commands.json):
#  - clang-format (.clang-format): every tracked C++ file formatted, no diff;
#  - clang-tidy (.clang-tidy) on src/ and apps/: no warning, among them no function over 120 lines.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t sources < <(git ls-files '*.cpp' '*.h' 2>/dev/null || find src include apps tests bench -name '*.cpp' -o -name '*.h')
if ! clang-format --dry-run -Werror "${sources[@]}" 2>/tmp/heartmesh-format.log; then
  grep -m 20 "error:" /tmp/heartmesh-format.log || true
  echo "lint: clang-format: files above differ from .clang-format (run: clang-format -i FILE)"
  exit 1
fi
echo "lint: clang-format: ${#sources[@]} files formatted"
# Debian's ITK headers accept only the compiler they were built with (GCC), so clang-tidy cannot
# parse the three translation units that include them: the ITK adapters for volumes, DICOM and
# filters.
mapfile -t units < <(find src apps -name '*.cpp' | grep -v -e src/io/volume_io.cpp -e src/io/dicom_io.cpp \
  -e src/preprocess/preprocess.cpp | sort)
# clang-tidy reads the compile commands without the precompiled header (GCC's, which clang cannot
# read): each unit is checked with the includes it writes.
mkdir -p build/tidy
sed -E 's# -Winvalid-pch##g; s# -include [^ ]*cmake_pch\.hxx##g' build/compile_commands.json >build/tidy/compile_commands.json
if ! printf '%s\n' "${units[@]}" | xargs -P "$(nproc)" -n 2 clang-tidy -p build/tidy --quiet >/tmp/heartmesh-tidy.log 2>&1; then
  grep -E "(warning|error):" /tmp/heartmesh-tidy.log | head -40 || tail -20 /tmp/heartmesh-tidy.log
  echo "lint: clang-tidy: the warnings above are errors"
  exit 1
fi
echo "lint: clang-tidy: ${#units[@]} translation units clean"
