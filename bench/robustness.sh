#!/usr/bin/env bash
# Robustness of the segmentation on the real CT (docs/DESIGN.md, "Segmentation", robustness):
# the scan with Gaussian noise and resampled to other voxel sizes, each run through the pipeline
# to its segmentation. Prints issue 4's figures for each variant and each compartment's agreement
# (Dice) with the scan's own result.
# Usage: bench/robustness.sh [OUTDIR]   (after the bench build: cmake -DHEARTMESH_BUILD_BENCH=ON)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/tmp/heartmesh-robustness}"
d=../shared/data/cta-chest
if [ ! -f "$d/ct.nii.gz" ]; then echo "skipping: $d/ct.nii.gz absent"; exit 0; fi
refs=("$d/ct.nii.gz" "$d/ref_heart.nii.gz" "$d/ref_aorta.nii.gz" "$d/ref_pulmonary_artery.nii.gz")
mkdir -p "$out"
PIPELINE="$out/scan" build/bench/inspect_atoms "${refs[@]}" | sed 's/^pipeline:/scan (1.5 mm):/'
for v in "NOISE=10" "NOISE=20" "NOISE=40" "RESAMPLE=0.75" "RESAMPLE=1.0" "RESAMPLE=1.25" "RESAMPLE=1.75" "RESAMPLE=2.0" "RESAMPLE=1.25 NOISE=20"; do
  name=$(echo "$v" | tr '=. ' '___')
  echo "== $v"
  env $v PIPELINE="$out/$name" BASELINE="$out/scan/labels.nii.gz" build/bench/inspect_atoms "${refs[@]}" | sed "s|$out/scan/labels.nii.gz|the scan|"
done
