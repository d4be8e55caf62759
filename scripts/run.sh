#!/usr/bin/env bash
# Set up and run the main job. Extra arguments go to `ipp-gym demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/ipp-gym demo "$@"
