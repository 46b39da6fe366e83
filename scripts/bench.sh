#!/usr/bin/env bash
# Builds the benchmarks and runs them: scripts/bench.sh [extract|flow|offset|mesh|pipeline|robustness|all]
# Set HEARTMESH_BENCH_SIZE=small for a quick run (default: the seed's 512 x 512 x 368).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DHEARTMESH_BUILD_BENCH=ON
which="${1:-all}"
if [ "$which" = extract ] || [ "$which" = all ]; then ./build/bench/bench_extract; fi
if [ "$which" = flow ] || [ "$which" = all ]; then ./build/bench/bench_flow; fi
if [ "$which" = offset ] || [ "$which" = all ]; then ./build/bench/bench_offset; fi
if [ "$which" = mesh ] || [ "$which" = all ]; then ./build/bench/bench_mesh; fi
if [ "$which" = pipeline ] || [ "$which" = all ]; then bash bench/pipeline.sh; fi
if [ "$which" = robustness ] || [ "$which" = all ]; then bash bench/robustness.sh; fi
