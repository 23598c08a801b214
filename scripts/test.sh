#!/usr/bin/env bash
# Runs the whole test suite: (re)builds build/, runs the GoogleTest suites
# through CTest and the Python tests with pytest (Debian's interpreter,
# /usr/bin/python3, which has Debian's numpy/pandas/matplotlib). Needs the
# packages that scripts/setup.sh installs.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build build -j"$(nproc)"
status=0
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 600 || status=$?
/usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python || status=$?
exit $status
