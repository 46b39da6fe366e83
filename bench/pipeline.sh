#!/usr/bin/env bash
# Runs the whole pipeline on the standard workloads and prints one table of seconds and peak
# memory per stage, next to the seed's figures (2008, 4 x 2.4 GHz Opteron):
#   - the seed-sized phantom (512 x 512 x 368, 0.439 x 0.439 x 0.5 mm)
#   - a CT made from ../shared/data/mmwhs-labels (real anatomy, 0.49 x 0.49 x 0.625 mm)
#   - the real CT angiogram in ../shared/data/cta-chest
# Usage: bench/pipeline.sh [OUTDIR]   (after scripts/build.sh; OUTDIR default /tmp/heartmesh-bench)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/heartmesh-bench}"
bin=./build/heartmesh
mkdir -p "$out"
data=../shared/data
workloads=()
$bin phantom --size seed -o "$out/seed_ct.nii.gz" >/dev/null && workloads+=("seed-phantom:$out/seed_ct.nii.gz")
if [ -f "$data/mmwhs-labels/mmwhs.nii.gz" ]; then
  $bin phantom --from-labels "$data/mmwhs-labels/mmwhs.nii.gz" -o "$out/mmwhs_ct.nii.gz" >/dev/null && workloads+=("mmwhs-ct:$out/mmwhs_ct.nii.gz")
else echo "skipping mmwhs-labels: $data/mmwhs-labels absent"; fi
if [ -f "$data/cta-chest/ct.nii.gz" ]; then workloads+=("real-ct:$data/cta-chest/ct.nii.gz"); else echo "skipping real CT: absent"; fi
for w in "${workloads[@]}"; do
  name="${w%%:*}"; ct="${w#*:}"
  /usr/bin/time -f "%e %M" -o "$out/$name.time" $bin -q run "$ct" -o "$out/$name" || echo "$name: run failed"
done
python3 - "$out" "${workloads[@]}" <<'PY'
import json, sys
out = sys.argv[1]
names = [w.split(":")[0] for w in sys.argv[2:]]
stages = ["surface", "flow", "curate", "segment", "offset", "mesh", "fibres", "report"]
seed = {"flow": "80 + 15", "curate": "< 2", "offset": "~120", "mesh": "~60"}
print("\n%-10s" % "stage" + "".join("%16s" % n for n in names) + "%16s" % "seed (2008)")
rows = {}
for n in names:
    try: rows[n] = json.load(open("%s/%s/summary.json" % (out, n)))
    except Exception: rows[n] = {}
for s in stages:
    print("%-10s" % s + "".join("%16s" % ("%.2f s" % rows[n]["timings"][s] if s in rows[n].get("timings", {}) else "-") for n in names) + "%16s" % seed.get(s, ""))
print("%-10s" % "total" + "".join("%16s" % ("%.1f s" % rows[n]["timings"]["total"] if "total" in rows[n].get("timings", {}) else "-") for n in names))
for n in names:
    try:
        e, m = open("%s/%s.time" % (out, n)).read().split()
        print("%-12s wall %.1f s, peak memory %.0f MB" % (n, float(e), float(m) / 1024))
    except Exception: pass
PY
