#!/usr/bin/env bash
# Installs the Debian packages (idempotent) and builds heartmesh into build/ (Release).
# Extra CMake options may be passed as arguments, e.g. -DHEARTMESH_BUILD_BENCH=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build --parallel "$(nproc)"
