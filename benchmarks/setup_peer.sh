#!/usr/bin/env bash
# Creates benchmarks/.peer-venv (git-ignored) with PyPI's xcsf 1.5.x (a C
# library with Python bindings) for benchmarks/peer_xcsf.py.  PyPI's package
# imports as `xcsf`, which clashes with this project's `xcsf/` package, so it
# lives in its own venv and is only ever run in a subprocess.
#
#   bash benchmarks/setup_peer.sh            # create (or top up) the venv
#   PYTHON=python3.12 bash benchmarks/setup_peer.sh
#   bash benchmarks/setup_peer.sh --recreate # delete and rebuild it
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.peer-venv"
python="${PYTHON:-python3}"

if [[ "${1:-}" == "--recreate" ]]; then
    rm -rf "$venv"
fi
if [[ ! -x "$venv/bin/python" ]]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    'xcsf==1.5.*' numpy
# import check from inside benchmarks/ (never from the repo root, where our
# own xcsf/ package would shadow PyPI's)
cd "$here"
"$venv/bin/python" - <<'PY'
import xcsf
m = xcsf.XCS(x_dim=1, y_dim=1, n_actions=1, pop_init=False, omp_num_threads=1)
print("peer venv ready: PyPI xcsf", m.get_params()["version"], "at", xcsf.__file__)
PY
