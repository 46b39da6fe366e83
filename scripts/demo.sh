#!/usr/bin/env bash
# Installs what is needed, builds, and runs the main job on the built-in phantom CT.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
./build/heartmesh demo -o out/demo "$@"
