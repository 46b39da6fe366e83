#!/usr/bin/env bash
# CTest fixture EndToEndSetup: one run of the real CLI on the small phantom, which every
# EndToEnd test reads. Usage: e2e_setup.sh CLI DIR. Writes DIR/ct.nii.gz, DIR/out/ and
# DIR/result (the run's exit code on the first line, then its output).
set -uo pipefail
cli=$1 dir=$2
rm -rf "$dir"
mkdir -p "$dir"
"$cli" -q phantom --size small -o "$dir/ct.nii.gz" || exit 1
"$cli" run "$dir/ct.nii.gz" -o "$dir/out" --lattice 2 --combined --blood-mesh-complete --formats all >"$dir/output" 2>&1
code=$?
{ echo "$code"; cat "$dir/output"; } >"$dir/result"
exit "$code"
