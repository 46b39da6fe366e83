#!/usr/bin/env bash
# Checks that a change leaves every output as it was: runs two heartmesh binaries (say, one built
# from main in a git worktree and one from the change) on the seed-sized-scan workloads' smaller
# siblings (the small phantom, the MM-WHS CT, the real CT) with 1 and 2 threads, every optional
# output, the stopping subcommands and each --from, and compares every output directory with
# scripts/compare_runs.py (summaries and report without timings; a run started at a later stage
# against the base's full run). Prints one line per run.
# Usage: bench/identity.sh BASE_BIN NEW_BIN [OUTDIR]   (the directories are removed as it goes)
set -uo pipefail
cd "$(dirname "$0")/.."
base=$1 new=$2 out=${3:-/tmp/heartmesh-identity}
data=${HEARTMESH_DATA:-../shared/data}
mkdir -p "$out"
"$new" -q phantom --size small -o "$out/phantom_ct.nii.gz"
scans=("phantom:$out/phantom_ct.nii.gz")
if [ -f "$data/mmwhs-labels/mmwhs.nii.gz" ]; then
  "$new" -q phantom --from-labels "$data/mmwhs-labels/mmwhs.nii.gz" -o "$out/mmwhs_ct.nii.gz"
  scans+=("mmwhs:$out/mmwhs_ct.nii.gz")
else echo "skipping the MM-WHS CT: $data/mmwhs-labels absent"; fi
if [ -f "$data/cta-chest/ct.nii.gz" ]; then scans+=("real:$data/cta-chest/ct.nii.gz"); else echo "skipping the real CT: absent"; fi
bad=0
compare() {  # NAME [BASE_NAME]: compares out/new-NAME with out/base-BASE_NAME (default NAME)
  local r
  r=$(python3 scripts/compare_runs.py "$out/base-${2:-$1}" "$out/new-$1" | tail -1)
  echo "$1: $r"
  case "$r" in *" 0 differences") ;; *) bad=$((bad + 1)) ;; esac
}
for s in "${scans[@]}"; do
  n=${s%%:*} ct=${s#*:}
  for who in base new; do
    bin=$base; [ $who = new ] && bin=$new
    "$bin" -q --threads 1 run "$ct" -o "$out/$who-$n-t1"
    "$bin" -q --threads 2 run "$ct" -o "$out/$who-$n-t2"
    "$bin" -q run "$ct" -o "$out/$who-$n-all" --combined --totalsegmentator-labels
    for st in segment offset mesh; do "$bin" -q $st "$ct" -o "$out/$who-$n-$st"; done
    for st in offset mesh report; do
      cp -r "$out/$who-$n-t2" "$out/$who-$n-from-$st"
      "$bin" -q run "$ct" -o "$out/$who-$n-from-$st" --from $st
    done
  done
  for v in t1 t2 all segment offset mesh; do compare "$n-$v"; done
  # A run started at a later stage must give the full run's files.
  for v in from-offset from-mesh from-report; do compare "$n-$v" "$n-t2"; done
  rm -rf "$out"/base-"$n"-* "$out"/new-"$n"-*
done
echo "identity: $bad runs differ"
exit $((bad > 0))
