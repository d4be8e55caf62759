#!/usr/bin/env bash
# Set up and run the main job: `ipp-gym run` with no experiment, the quick comparison of the
# thesis IPP planner, coverage at 10 m and random sampling on people_one_side (fig6_11
# --quick). It prints where the results, the plot and the table are. Extra arguments go to
# `ipp-gym run` (e.g. `--workers 1`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/ipp-gym run "$@"
