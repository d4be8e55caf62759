#!/usr/bin/env bash
# Create (or reuse) .venv and install ipp-gym into it, editable, with the extras named in
# $IPP_GYM_EXTRAS (default: dev). On these machines torch must come from
# `pip install torch==2.13.0` (a CPU build on local disk) *before* anything that depends
# on it; any other torch request downloads a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
EXTRAS=${IPP_GYM_EXTRAS:-dev}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip
fi
if [[ ",$EXTRAS," == *",rl,"* ]] && ! .venv/bin/python -c "import torch" 2>/dev/null; then
  .venv/bin/python -m pip install -q torch==2.13.0
fi
stamp=".venv/.ipp-gym-installed-$(echo "$EXTRAS" | tr ',' '-')"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  .venv/bin/python -m pip install -q -e ".[${EXTRAS}]"
  touch "$stamp"
fi
