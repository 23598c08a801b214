#!/usr/bin/env bash
# Set-up for a fresh Debian 12 machine, in one command:
#   1. installs what the project needs from Debian's archive (apt-get update first),
#   2. builds liggghts-intruder and the test suite into build/,
#   3. installs the Python package (editable) into the virtual environment .venv/
#      (Debian's /usr/bin/python3 with its system packages; offline, no PyPI),
#   4. runs the main job on a small default case: the `ci` profile of the
#      parametric study (1 packing, 4 drags) and its report (runs/ci/).
# Run as root, or as a user who may use sudo.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

packages=(
  liggghts libliggghts-dev           # LIGGGHTS 3.8.0: the library, headers and stock executable
  libopenmpi-dev openmpi-bin         # MPI headers (LIGGGHTS' headers include mpi.h) and mpirun
  cmake g++ make pkg-config
  libgtest-dev                       # GoogleTest (C++ tests through CTest)
  python3 python3-numpy python3-pandas python3-matplotlib python3-scipy python3-pytest python3-tqdm
  python3-tabulate                   # DataFrame.to_markdown (the Markdown tables)
  python3-xarray python3-netcdf4     # the study file (intruder.studyfile: NetCDF-4)
  python3-vtk9                       # the tests read the VTK files with VTK's own reader
  black python3-flake8               # the formatter and the linter the tests run (pyproject.toml, setup.cfg)
  python3-venv python3-setuptools python3-wheel   # the venv and an offline pip install of the package
  slurm-wlm munge                    # a real SLURM on localhost for the test of the batch path
)

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup.sh: run as root or install sudo" >&2; exit 1; }
  sudo_cmd=(sudo)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup.sh: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -q
  "${sudo_cmd[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

echo "setup.sh: building into build/"
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo > build.cmake.log 2>&1 || { cat build.cmake.log; exit 1; }
rm -f build.cmake.log
cmake --build build -j"$(nproc)"

bash scripts/install-python.sh

# The main job on a small default case: the `ci` profile of the study (a small
# parametric bed, 1 packing, 2 drag rates x 2 stiffnesses), then its figures and claims.
echo "setup.sh: running the ci study into runs/ci/ (resumes if run before)"
.venv/bin/intruder-study run --study runs/ci --profile ci
.venv/bin/intruder-report --study runs/ci --out runs/ci/report
echo "setup.sh: done. Figures and claims.md in runs/ci/report/, one folder per run in runs/ci/."
echo "setup.sh: the commands intruder-study, intruder-report, intruder-diagnose, intruder-figure-chains"
echo "          are in .venv/bin: 'source .venv/bin/activate' puts them on PATH"
