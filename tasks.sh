#!/usr/bin/env bash
# The project's two entry points, each doing all set-up on a fresh machine:
#   ./tasks.sh demo   - create .venv if missing, install, run the main job on the shipped demo town
#   ./tasks.sh test   - create .venv if missing, install (with the synth, dev and dist extras), run the test suite
#   ./tasks.sh reproduce NAME - make the data and train the shipped checkpoint NAME again (MODEL.md's cards)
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

TOWN=(--out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 --val-scenes 24
      --mini-train-scenes 0 --mini-val-scenes 0)
GRID=(--out data/town-grid3x4 --layout grid-3x4 --seed 21 --train-scenes 60 --train-val-scenes 0
      --val-scenes 0 --mini-train-scenes 0 --mini-val-scenes 0)

synth_once() {  # a town is made once; the counterfactual data below resume by themselves
  local dir=$2
  [ -d "$dir/v1.0-trainval" ] || "$VENV/bin/xhgp" synth "$@"
}

reproduce() {
  local X="$VENV/bin/xhgp" name=${1:-} config
  case "$name" in
    xhgp-town)
      synth_once "${TOWN[@]}"
      config=configs/town.yaml
      ;;
    xhgp-town-counterfactual)
      synth_once "${TOWN[@]}"
      "$X" cf training-data scenarios/training/counterfactuals.yaml --variants-per-sample 2 --workers 2 \
        --out data/town-train-counterfactuals
      config=configs/town-counterfactual.yaml
      ;;
    xhgp-layouts-counterfactual)
      synth_once "${TOWN[@]}"
      synth_once "${GRID[@]}"
      "$X" cf training-data scenarios/training/counterfactuals-dense.yaml --variants-per-sample 2 --workers 2 \
        --out data/town-train-counterfactuals-dense
      config=configs/ablation/fine-tune-counterfactual-frame-dropout-layouts.yaml
      ;;
    *)
      echo "usage: ./tasks.sh reproduce xhgp-town|xhgp-town-counterfactual|xhgp-layouts-counterfactual" >&2
      exit 2
      ;;
  esac
  shift
  "$X" train --config "$config" --out "outputs/reproduce/$name" "$@"
  echo "compare with the card (MODEL.md; it says which epoch shipped): $X eval --checkpoint outputs/reproduce/$name/last.pt --dataroot data/town-train --split val"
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
  reproduce)
    setup synth,dev,dist
    reproduce "$@"
    ;;
  *)
    echo "usage: ./tasks.sh demo|test|reproduce [args...]" >&2
    exit 2
    ;;
esac
