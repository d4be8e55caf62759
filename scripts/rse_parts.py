"""Where a planner's RSE comes from (issue 28): its map's squared error split into the
people's cells, the empty cells within a few cells of a person (the ring where that
person's detections also raise the map) and the empty cells farther away, over the flight.

    python scripts/rse_parts.py LEADERBOARD ENTRY_LABEL AGENT [AGENT ...]
        [--seeds 0:25] [--near 3] [--json PATH] [--check RESULTS_FOLDER]

Each trial is flown again as the harness flies it (``experiments.harness.plan_trials``, the
same env options and ``agents.rollout.run_episode``), with the env's step recorded: after each
decision the squared error of the map's mean against the truth, summed over each part
(:func:`ipp_gym.metrics.squared_error_parts`). RSE² is the sum of the three parts, so the
trial's RSE AUC is ∫√(person + near + far) dt, the same step integral as the board's. With
``--check`` the recomputed RSE AUC of every trial must match the board's stored curve
(1e-6 relative), or the script stops: it reads the same flights, not new ones.

Printed per agent, means over the seeds: the RSE AUC; the AUC with the people's cells
perfect (√(near + far)) and with the empty cells perfect (√person); the time-mean of each
part; each part at a quarter, half, three quarters and the end of the budget; the people
found; the shots' median height and the share at or under 11 m; cells per shot. Then, for
the first two agents, one-sided Mann–Whitney p of "lower" and "higher" for each figure.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.stats import mannwhitneyu

from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode  # the harness's rollout
from ipp_gym.config import ConfigError, ScenarioConfig
from ipp_gym.envs import SearchEnv
from ipp_gym.experiments.harness import plan_trials, read_curve
from ipp_gym.experiments.leaderboard import entry_experiments, load_leaderboard
from ipp_gym.experiments.report import step_integral
from ipp_gym.metrics import squared_error_parts

PARTS = ("person", "near", "far")


def near_mask(truth: np.ndarray, shape: tuple[int, int], cells: int) -> np.ndarray:
    """(n,) bool: the empty cells within ``cells`` (Chebyshev distance, in cells) of a cell
    whose truth is positive."""
    person = (np.asarray(truth) > 0).reshape(shape)
    if not person.any():
        return np.zeros(person.size, dtype=bool)
    dist = ndimage.distance_transform_cdt(~person, metric="chessboard")
    return ((dist <= cells) & ~person).ravel()


def fly(trial, near_cells: int) -> dict:
    """Fly ``trial`` as the harness does, recording the error's parts after every decision."""
    cfg = ScenarioConfig.model_validate(trial.scenario_config, context={"base_dir": Path.cwd()})
    env = SearchEnv(cfg, n_waypoints=trial.n_waypoints, trace_info=True, **trial.env_options)
    acfg = trial.agent_config
    agent = make_agent(acfg["type"], name=acfg["name"], **acfg.get("params", {}))
    rows: list[tuple[float, dict]] = []
    base_reset, base_step = env.reset, env.step
    state: dict = {}
    cells: list[int] = []

    def record(info):
        rows.append((float(info["elapsed_s"]), squared_error_parts(env._belief.mean, state["truth"], state["near"])))

    def reset(*a, **k):
        obs, info = base_reset(*a, **k)
        inst = env.instance  # the episode's world exists from here on
        state["truth"] = np.asarray(inst.truth, dtype=float)
        state["near"] = near_mask(state["truth"], inst.grid.shape, near_cells)
        record(info)
        return obs, info

    def step(action):
        out = base_step(action)
        record(out[-1])
        flight = env.last_flight
        if flight is not None:
            cells.extend(len(np.asarray(s.cells)) for s in flight.shots)
        return out

    env.reset, env.step = reset, step
    res = run_episode(env, agent, seed=int(trial.seed), time_axis="flight")
    budget = float(env.instance.budget_s)
    t = np.array([r[0] for r in rows])
    parts = {k: np.array([r[1][k] for r in rows]) for k in PARTS}
    heights = np.asarray(env.shot_poses[:, 2], dtype=float)
    total = parts["person"] + parts["near"] + parts["far"]
    out = {"agent": trial.agent, "seed": int(trial.seed), "budget_s": budget,
           "rse_auc": step_integral(t, np.sqrt(total), budget),
           "auc_people_perfect": step_integral(t, np.sqrt(parts["near"] + parts["far"]), budget),
           "auc_empty_perfect": step_integral(t, np.sqrt(parts["person"]), budget),
           "found": float(res["curve"][-1]["targets_found"]),
           "shot_median_m": float(np.median(heights)) if heights.size else float("nan"),
           "shots_low_share": float(np.mean(heights <= 11.0)) if heights.size else float("nan"),
           "cells_per_shot": float(np.mean(cells)) if cells else float("nan")}
    for k in PARTS:
        out[f"{k}_mean"] = step_integral(t, parts[k], budget) / budget
        for q in (0.25, 0.5, 0.75, 1.0):
            i = max(int(np.searchsorted(t, q * budget, side="right")) - 1, 0)
            out[f"{k}_at_{q:g}"] = float(parts[k][i])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("leaderboard")
    ap.add_argument("entry")
    ap.add_argument("agents", nargs="+")
    ap.add_argument("--seeds", default="0:25", help="a range lo:hi of trial seeds (default 0:25)")
    ap.add_argument("--near", type=int, default=3, help="the ring's width in cells (default 3)")
    ap.add_argument("--json", type=Path, help="write every trial's figures here")
    ap.add_argument("--check", type=Path, help="a results folder of the same leaderboard: the flights must match")
    a = ap.parse_args(argv)
    try:
        lo, hi = (int(x) for x in a.seeds.split(":"))
    except ValueError:
        ap.error(f"--seeds must be lo:hi, got {a.seeds!r}")
    if a.near < 0:
        ap.error(f"--near must be >= 0, got {a.near}")
    try:
        lb = load_leaderboard(a.leaderboard)
    except ConfigError as exc:
        ap.error(str(exc))
    exps = {e.label: exp for e, exp in entry_experiments(lb)}
    if a.entry not in exps:
        ap.error(f"{a.leaderboard} has no entry {a.entry!r} (its entries: {', '.join(exps)})")
    exp = exps[a.entry]
    trials = [t for t in plan_trials(exp) if t.agent in a.agents and lo <= t.seed < hi]
    missing = sorted(set(a.agents) - {t.agent for t in trials})
    if missing:
        ap.error(f"entry {a.entry!r} has no agent(s) {missing}")
    recs = []
    for tr in trials:
        r = fly(tr, a.near)
        if a.check is not None:
            found = list(a.check.glob(f"{a.entry}/*/{tr.agent}/seed_{tr.seed:04d}.csv"))
            if not found:
                print(f"--check: no stored curve for {tr.agent} seed {tr.seed} under {a.check}/{a.entry}", file=sys.stderr)
                return 2
            c = read_curve(found[0])
            ref = step_integral(c["t_s"], c["rse"], r["budget_s"])
            if abs(ref - r["rse_auc"]) > 1e-6 * abs(ref):
                print(f"--check: {tr.agent} seed {tr.seed} flew differently (RSE AUC {r['rse_auc']:.6f} "
                      f"against the board's {ref:.6f})", file=sys.stderr)
                return 2
        recs.append(r)
        print(f"  {tr.agent} seed {tr.seed}: RSE AUC {r['rse_auc']:.1f}", file=sys.stderr, flush=True)
    if a.json:
        a.json.write_text(json.dumps(recs, indent=1))
    keys = ["rse_auc", "auc_people_perfect", "auc_empty_perfect"] + [f"{k}_mean" for k in PARTS] + \
        [f"{k}_at_{q:g}" for k in PARTS for q in (0.25, 0.5, 0.75, 1.0)] + \
        ["found", "shot_median_m", "shots_low_share", "cells_per_shot"]
    by = {ag: [r for r in recs if r["agent"] == ag] for ag in a.agents}
    print(f"| figure ({a.entry}, seeds {lo}-{hi - 1}, ring {a.near} cells) | " + " | ".join(a.agents) +
          (f" | {a.agents[0]} lower / higher than {a.agents[1]} (p) |" if len(a.agents) > 1 else " |"))
    print("|---" * (len(a.agents) + 1 + (len(a.agents) > 1)) + "|")
    for k in keys:
        vals = [np.array([r[k] for r in by[ag]]) for ag in a.agents]
        cells = [f"{v.mean():.4g}" for v in vals]
        if len(vals) > 1:
            x, y = vals[0], vals[1]
            cells.append(f"{mannwhitneyu(x, y, alternative='less').pvalue:.2g} / "
                         f"{mannwhitneyu(x, y, alternative='greater').pvalue:.2g}")
        print(f"| {k} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
