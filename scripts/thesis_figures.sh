#!/usr/bin/env bash
# Re-run every thesis figure at the thesis's trial counts (docs/fidelity.md), one after the
# other, into results/ (or $RESULTS). Trials already complete are skipped, so the script
# resumes where it stopped. Pass experiment names to run only those.
set -euo pipefail
cd "$(dirname "$0")/.."
RESULTS="${RESULTS:-results}"
EXPERIMENTS=("$@")
if [ ${#EXPERIMENTS[@]} -eq 0 ]; then
  EXPERIMENTS=(fig3_13 fig6_11 fig6_9 fig6_10 fig6_12 fig6_13 fig6_14 fig6_15 ch7_lab fig6_11_detector
               detector_sensitivity ch2_procedural fig6_1 fig6_4 fig6_5 fig6_17)
fi
for exp in "${EXPERIMENTS[@]}"; do
  echo "== $exp ($(date -u +%H:%M:%S))"
  .venv/bin/ipp-gym run "$exp" --results "$RESULTS" --no-progress
done
