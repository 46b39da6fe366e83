#!/usr/bin/env bash
# Robustness of the segmentation on the real CT (docs/segmentation.md, "Figures"):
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
build/bench/inspect_atoms "${refs[@]}" --pipeline "$out/scan" | sed 's/^pipeline:/scan (1.5 mm):/'
for v in "--noise 10" "--noise 20" "--noise 40" "--resample 0.75" "--resample 1.0" "--resample 1.25" "--resample 1.75" \
  "--resample 2.0" "--resample 1.25 --noise 20"; do
  name=$(echo "$v" | tr -d '-' | tr '. ' '__')
  echo "== $v"
  # shellcheck disable=SC2086  # $v is two or four words
  build/bench/inspect_atoms "${refs[@]}" $v --pipeline "$out/$name" --baseline "$out/scan/labels.nii.gz" |
    sed "s|$out/scan/labels.nii.gz|the scan|"
done
