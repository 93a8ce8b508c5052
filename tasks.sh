#!/usr/bin/env bash
# The project's two entry points, each doing all set-up on a fresh machine:
#   ./tasks.sh demo   - create .venv if missing, install, run the main job on the shipped demo town
#   ./tasks.sh test   - create .venv if missing, install (with the synth, dev and dist extras), run the test suite
# Extra arguments go to the command (e.g. ./tasks.sh test -m slow, ./tasks.sh demo --out /tmp/demo).
set -euo pipefail
cd "$(dirname "$0")"
VENV=${XHGP_VENV:-.venv}
PY="$VENV/bin/python"

setup() {
  local extras=$1
  if [ ! -x "$PY" ]; then
    python3 -m venv "$VENV"
  fi
  # torch first and pinned: a bare `torch` would pull a multi-GB CUDA build here.
  if ! "$PY" -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '2.13.0')" 2>/dev/null; then
    "$PY" -m pip install --quiet --disable-pip-version-check "torch==2.13.0"
  fi
  local stamp="$VENV/.xhgp-installed-$extras"
  if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    "$PY" -m pip install --quiet --disable-pip-version-check -e ".[$extras]"
    touch "$stamp"
  fi
}

cmd=${1:-}
shift || true
case "$cmd" in
  demo)
    setup synth,dev,dist
    exec "$VENV/bin/xhgp" demo "$@"
    ;;
  test)
    setup synth,dev,dist
    "$VENV/bin/ruff" check .
    exec "$PY" -m pytest "$@"
    ;;
  *)
    echo "usage: ./tasks.sh demo|test [args...]" >&2
    exit 2
    ;;
esac
