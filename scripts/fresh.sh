#!/usr/bin/env bash
# Set up a fresh machine and run the main job or the tests:
#   bash scripts/fresh.sh main   # install, train XCSF on the arm, run the 78 reaching tests
#   bash scripts/fresh.sh test   # install, lint (ruff check .), run the test suite
# Installs: Debian's software EGL (for off-screen MuJoCo renders; skipped where apt-get is not
# available to us), a virtual environment in .venv, and this project with its dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
job="${1:-test}"
shift || true

if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  pkgs="libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri"
  if ! dpkg -s $pkgs >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $pkgs >/dev/null) \
      || echo "fresh.sh: could not install $pkgs; renders will not work (everything else will)" >&2
  fi
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e '.[dev]'

case "$job" in
  main) exec .venv/bin/xcsf-arm demo "$@" ;;
  test) .venv/bin/ruff check --quiet . || { echo "fresh.sh: ruff check . found the problems above" >&2; exit 1; }
        MUJOCO_GL=disable exec .venv/bin/python -m pytest "$@" ;;
  *) echo "usage: bash scripts/fresh.sh main|test [args...]" >&2; exit 2 ;;
esac
