#!/usr/bin/env bash
# The large-scan benchmark: MM-WHS test case 1 (the variant C-fine, 0.355 x 0.355 x 0.45 mm) resampled
# by VTK onto a 0.4 mm grid of 512 x 512 x 500 voxels (bench/large_scan.py), then one whole run:
# its wall seconds, peak memory (bound: 4 GB), each stage's seconds and each compartment's Dice
# against the variant's truth. Usage: bench/large.sh [OUTDIR]  (after scripts/build.sh; needs
# ../shared/data/mmwhs-labels)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/heartmesh-large}"
mkdir -p "$out"
build/heartmesh-variant C-fine "$out/c-fine" >/dev/null
/usr/bin/python3 bench/large_scan.py "$out/c-fine/ct.nii.gz" "$out/large.nii.gz"
/usr/bin/time -f "%e %M" -o "$out/time" build/heartmesh -q run "$out/large.nii.gz" -o "$out/run" || echo "run exit $?"
read -r wall kb <"$out/time"
echo "large scan (512 x 512 x 500, 0.4 mm): wall $wall s, peak memory $((kb / 1024)) MB (bound 4096 MB)"
python3 -c "
import json, sys
t = json.load(open('$out/run/summary.json'))['timings']
print('  '.join('%s %.2f s' % (k, v) for k, v in t.items() if k != 'total'))"
build/heartmesh evaluate "$out/run" "$out/c-fine/truth.nii.gz"
