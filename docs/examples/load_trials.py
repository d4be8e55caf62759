"""Load an experiment's tidy trial table (written by ``ipp-gym report``) with pandas and
print each agent's final RSE.

    python docs/examples/load_trials.py results/varfrontier_vs_baselines

The table is ``report/<experiment>_trials.parquet`` with pyarrow installed (the ``tables``
extra), ``report/<experiment>_trials.csv`` otherwise: one row per trial and decision.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd


def load_trials(results: Path) -> pd.DataFrame:
    """The tidy table of the experiment whose results folder is ``results``."""
    report = Path(results) / "report"
    path = next(report.glob("*_trials.parquet"), None) or next(report.glob("*_trials.csv"), None)
    if path is None:
        raise SystemExit(f"{report}: no *_trials.parquet or *_trials.csv; run `ipp-gym report {results}` first")
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def final_rows(trials: pd.DataFrame) -> pd.DataFrame:
    """Each trial's last decision."""
    return trials.sort_values("step").groupby(["scenario", "agent", "seed"], as_index=False).tail(1)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    final = final_rows(load_trials(Path(sys.argv[1])))
    print(final.groupby(["scenario", "agent"])["rse"].agg(["mean", "std", "count"]).to_string())
