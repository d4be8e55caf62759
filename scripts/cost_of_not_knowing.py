"""The cost of not knowing the obstacles (issue 30): unknown_obstacles' trials paired by seed.

    python scripts/cost_of_not_knowing.py [RESULTS_FOLDER]   (default results/unknown_obstacles)

For each world (the experiment's scenario labels ``<world>_known`` / ``<world>_unknown``) and
agent, over the seeds both runs completed: the RSE time-averaged over the budget (the report's
AUC, per second) with the world known and unknown, the people found at the end, each with the
paired difference unknown − known and its two-sided Wilcoxon signed-rank p, the flights that
find a first person and all seven, with their mean times to do it; and per world the prior's RSE (the
unknown-world prior is not pinned under any building, so it starts higher). Prints a
Markdown table. Reads the trials with ``ipp_gym.experiments.report.load_results``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from ipp_gym.experiments.report import load_results, time_all_found, trial_value


def _pm(x) -> str:
    x = np.asarray(x, dtype=float)
    return f"{x.mean():.3g} ± {x.std(ddof=1):.2g}" if x.size > 1 else (f"{x.mean():.3g}" if x.size else "–")


def _first_found(tr) -> float | None:
    """The flight time [s] at which the first person is found, or None."""
    hit = np.nonzero(np.asarray(tr.curve["targets_found"]) >= 1)[0]
    return float(tr.curve["t_s"][hit[0]]) if hit.size else None


def _p(diff: np.ndarray) -> str:
    """The two-sided Wilcoxon signed-rank p of paired differences (– where untestable)."""
    if len(diff) < 2 or not np.any(diff != 0):
        return "–"
    return f"{wilcoxon(diff).pvalue:.2g}"


def rows(folder: Path) -> list[str]:
    res = load_results(folder)
    worlds = sorted({s.key.rsplit("_", 1)[0] for s in res.experiment.scenarios if s.key.endswith("_known")})
    agents = list(dict.fromkeys(a for (_, a) in res.trials))
    out = ["| world | agent | flights (paired) | RSE AUC known | RSE AUC unknown | unknown − known, p "
           "| people found known | people found unknown | unknown − known, p | first person found [s]: known | unknown "
           "| find all: known | find all: unknown |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for w in worlds:
        kk, uu = f"{w}_known", f"{w}_unknown"
        priors = []
        for key in (kk, uu):
            trs = [tr for (scen, _), g in res.trials.items() if scen == key for tr in g]
            priors.append(np.mean([float(tr.curve["rse"][0]) for tr in trs]) if trs else float("nan"))
        out.append(f"| {w} | *prior* (no flight) | – | {priors[0]:.3g} | {priors[1]:.3g} | – | 0 | 0 | – | – | – | – | – |")
        for a in agents:
            known = {tr.seed: tr for tr in res.trials.get((kk, a), [])}
            unknown = {tr.seed: tr for tr in res.trials.get((uu, a), [])}
            seeds = sorted(set(known) & set(unknown))
            if not seeds:
                continue
            vals = {}
            for key, group, budget in (("k", known, res.budgets[kk]), ("u", unknown, res.budgets[uu])):
                trs = [group[s] for s in seeds]
                times = [time_all_found(tr) for tr in trs]
                hit = [t for t in times if t is not None]
                first = [_first_found(tr) for tr in trs]
                got = [t for t in first if t is not None]
                vals[key] = dict(first=f"{len(got)}/{len(trs)}" + (f", {np.mean(got):.0f} s" if got else ""),
                                 auc=np.array([trial_value(tr, "rse", "auc", budget) for tr in trs]),
                                 found=np.array([float(tr.curve["targets_found"][-1]) for tr in trs]),
                                 all=f"{len(hit)}/{len(trs)}" + (f", {np.mean(hit):.0f} s" if hit else ""))
            d_auc = vals["u"]["auc"] - vals["k"]["auc"]
            d_found = vals["u"]["found"] - vals["k"]["found"]
            out.append(f"| {w} | {a} | {len(seeds)} | {_pm(vals['k']['auc'])} | {_pm(vals['u']['auc'])} "
                       f"| {_pm(d_auc)}, p = {_p(d_auc)} | {_pm(vals['k']['found'])} | {_pm(vals['u']['found'])} "
                       f"| {_pm(d_found)}, p = {_p(d_found)} | {vals['k']['first']} | {vals['u']['first']} "
                       f"| {vals['k']['all']} | {vals['u']['all']} |")
    return out


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "results/unknown_obstacles")
    if not folder.is_dir():
        sys.exit(f"no results folder {folder}: run ipp-gym run unknown_obstacles first")
    print("\n".join(rows(folder)))
