#!/usr/bin/env bash
# Runs the whole test suite: (re)builds build/, runs the GoogleTest suites
# through CTest and the Python tests with pytest, against the package installed
# in .venv/ (Debian's /usr/bin/python3 with its numpy/pandas/matplotlib; made by
# scripts/install-python.sh). Needs the packages that scripts/setup.sh installs.
# Arguments go to pytest, e.g. `bash scripts/test.sh -m "not slow"`.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j"$(nproc)"
status=0
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600 || status=$?
bash scripts/install-python.sh   # quick when installed; picks up a changed pyproject.toml
.venv/bin/python -m pytest -q -p no:cacheprovider tests/python benchmarks/rig/test_rig.py "$@" || status=$?
exit $status
