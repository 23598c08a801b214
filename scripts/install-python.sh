#!/usr/bin/env bash
# Installs the Python package (postproc/intruder, pyproject.toml) into the virtual
# environment .venv/ of the checkout, offline: a venv on Debian's /usr/bin/python3 that
# sees Debian's numpy, pandas, scipy, matplotlib, tabulate and pytest, and an editable
# install (the checkout's sources are what runs). Called by setup.sh and test.sh;
# quick when already done. Another environment: VENV=DIR bash scripts/install-python.sh
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${VENV:-$root/.venv}
if [ ! -x "$venv/bin/python" ]; then
  echo "install-python.sh: creating $venv"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
# --no-index: the dependencies must already be there (Debian's, scripts/setup.sh); pip
# names a missing one
"$venv/bin/python" -m pip install -q --no-index --no-build-isolation -e "$root"
"$venv/bin/intruder-study" --help >/dev/null
echo "install-python.sh: installed into $venv (source $venv/bin/activate)"
