#!/usr/bin/env bash
# The scan variants (tools/variants.h) through the pipeline: one table of per-compartment Dice
# against the variant's truth ("absent" where the variant removed the compartment and the model
# has none; "FOUND" where it removed it and the model named one), the warnings, seconds and peak
# memory. Variants of the real CT are judged on AO and PA against the reference voxels >= 250 HU.
# Usage: bench/variants.sh [--small] [--full] [--out DIR] [NAME...]
#   --small  the quick versions the test suite runs (label maps at twice their spacing)
#   --full   the whole run (meshes, report) instead of stopping after segmentation
# After scripts/build.sh. Generated scans are written under DIR (default /tmp/heartmesh-variants)
# and removed with each run's outputs as the table is made.
set -uo pipefail
cd "$(dirname "$0")/.."
small="" cmd=segment out=/tmp/heartmesh-variants names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --small) small=--small ;;
    --full) cmd=run ;;
    --out) out=$2; shift ;;
    *) names+=("$1") ;;
  esac
  shift
done
data=../shared/data
[ -d "$data" ] || { echo "skipping: $data absent"; exit 0; }
[ ${#names[@]} -gt 0 ] || mapfile -t names < <(build/heartmesh-variant --list | awk '{print $1}')
mkdir -p "$out"
out=$(cd "$out" && pwd) bin=$(pwd)/build/heartmesh
printf '%-18s %6s %6s %6s %6s %6s %6s %6s %7s  %s\n' variant LV RV LA RA AO PA s GB warnings
for n in "${names[@]}"; do
  d="$out/$n"
  rm -rf "$d"
  if ! build/heartmesh-variant "$n" "$d/scan" $small --data "$data" 2>"$d.err"; then
    printf '%-18s %s\n' "$n" "$(head -1 "$d.err")"; continue
  fi
  input=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("input", "ct.nii.gz"))' "$d/scan/variant.json")
  /usr/bin/time -f "%e %M" -o "$d/time" "$bin" -q $cmd "$d/scan/$input" -o "$d/run" 2>"$d/run.err"
  rc=$?
  ev=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["evaluate"])' "$d/scan/variant.json")
  # shellcheck disable=SC2086  # the evaluation's arguments, relative to the scan's directory
  (cd "$d/scan" && "$bin" -q evaluate "$d/run" $ev --json "$d/eval.json" >/dev/null 2>>"$d/run.err")
  python3 scripts/variant_row.py "$n" "$d/scan/variant.json" "$d/eval.json" "$d/run/summary.json" "$d/time" "$rc" \
    "$d/run.err"
  rm -rf "$d/run" "$d/scan"
done
