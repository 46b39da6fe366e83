#!/usr/bin/env bash
# The parsers' fuzzers for 10 minutes each (scripts/fuzz.sh), keeping the corpus between runs in
# CORPUS (default ~/.cache/heartmesh-fuzz). Usage: bench/fuzz.sh [SECONDS] [CORPUS] [HARNESS...]
set -uo pipefail
cd "$(dirname "$0")/.."
exec bash scripts/fuzz.sh "${1:-600}" "${2:-$HOME/.cache/heartmesh-fuzz}" "${@:3}"
