#!/usr/bin/env bash
# Installs the Debian packages (idempotent), builds heartmesh into build/ (Release) and puts the
# Python module (build/python/heartmesh) on the path of Debian's python3 (a .pth file).
# Extra CMake options may be passed as arguments, e.g. -DHEARTMESH_BUILD_BENCH=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build --parallel "$(nproc)"
# import heartmesh: Debian's python3 reads .pth files in its site-packages (idempotent).
if [ -d build/python/heartmesh ]; then
  site=$(/usr/bin/python3 -c 'import site; print(site.getsitepackages()[0])')
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO mkdir -p "$site"
  echo "$PWD/build/python" | $SUDO tee "$site/heartmesh.pth" >/dev/null
fi
