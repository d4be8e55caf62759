#!/usr/bin/env bash
# Set up and run the whole test suite (slow-marked tests included). Extra arguments go to pytest.
# The distributed extra (Ray) is installed so that the local-versus-Ray harness test runs.
set -uo pipefail
cd "$(dirname "$0")/.."
IPP_GYM_EXTRAS=${IPP_GYM_EXTRAS:-dev,rl,sim,distributed,multi,video,tables} bash scripts/setup.sh || exit 1
export MPLBACKEND=Agg
.venv/bin/python -m pytest -q "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests (exit 5): the suite is missing or mis-configured" >&2
  exit 1
fi
exit "$rc"
