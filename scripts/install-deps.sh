#!/usr/bin/env bash
# Installs the Debian 12 packages heartmesh needs to build, test and benchmark.
# Idempotent: packages already present are skipped, so a second run is quick.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git time
  libinsighttoolkit5-dev libgdcm-dev libgdcm-tools  # volumes, DICOM (GDCM), image filters
  libcgal-dev libgmp-dev libmpfr-dev         # Delaunay, exact predicates, AABB, heat method
  libtbb-dev libeigen3-dev                   # threads; linear algebra (heat method, Laplace solves)
  libcli11-dev nlohmann-json3-dev            # CLI, recipe/summary JSON
  libpng-dev zlib1g-dev                      # report pictures
  libdeflate-dev                             # compressed .vtu/.vtp (io/vtk_xml.h)
  snakemake                                  # cohorts (workflow/Snakefile)
  libgtest-dev libgmock-dev libbenchmark-dev # tests and benchmarks
  libvtk9-dev                                # bench only: VTK flying edges for comparison
  gmsh python3-gmsh python3-vtk9 python3-numpy python3-meshio  # real readers that check our exports in tests
  pybind11-dev python3-dev python3-pytest     # the Python module (import heartmesh) and its tests
  clang-format clang-tidy                    # the house style, checked by scripts/lint.sh
  clang libclang-rt-14-dev                   # libFuzzer with AddressSanitizer and UBSan (scripts/fuzz.sh)
  chromium                                   # the report's 3-D view, tested in a real browser
)
# Node.js and npm (the 3-D view's bundle and its browser test): Debian's, where none is installed.
command -v npm >/dev/null || packages+=(nodejs npm)

# The view's npm packages (web/package-lock.json pins them): installed when the lock changed.
web_packages() {
  local web
  web="$(dirname "$0")/../web"
  if ! cmp -s "$web/package-lock.json" "$web/node_modules/.heartmesh-lock.json"; then
    (cd "$web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
    cp "$web/package-lock.json" "$web/node_modules/.heartmesh-lock.json"
    echo "install-deps: web/node_modules installed (npm ci)"
  fi
}

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  web_packages
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
web_packages
