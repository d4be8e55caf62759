"""The leaderboard (issue 28): a fixed suite of scenarios × every shipped planner and policy.

A leaderboard config (``kind: leaderboard``, ``configs/experiments/leaderboard.yaml``) lists
the agents (the forms an experiment's ``agents`` takes) and the suite's entries, each a
scenario with its trial count, budget, env options and the agents that cannot fly it
(``skip``: a learned policy whose observation is another field's shape). One entry is one
experiment (:func:`entry_experiments`), run by the harness into
``results/<leaderboard>/<label>/`` — resumable, isolated, audited like any other — and
:func:`write_leaderboard` reads them back into one table per metric (rows agents, columns
scenarios, each cell's rank among the agents), the *prior* row (not flying), the mean rank,
the tests of the reference planner against the baselines, and a rank plot.

The special agent name ``coverage_best`` is the lawnmower at the best height for the
entry's detector (:func:`coverage_best_height`): the height that maximises the look quality
times the swath width, q(h)·2h·tan(θx/2) (:func:`ipp_gym.agents.lookahead.look_quality`:
the recall over one plus the false boxes per picture, for the object-level detector), the
rate at which a sweep at that height detects people per metre flown. It is chosen from the
detector model, not from any flight of the suite.

A third party puts a planner on the board with the same command:
``ipp-gym run leaderboard --agent mypkg_planner`` (an entry-point name, an import path or
an agent YAML) adds its row to every entry.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from ipp_gym import configio
from ipp_gym.config import ConfigError, StrictModel, load_scenario, raise_errors, with_overrides
from ipp_gym.configio import format_validation_error, name_problem
from ipp_gym.experiments.config import ExperimentConfig

__all__ = ["LeaderboardConfig", "LeaderboardEntry", "coverage_best_height", "entry_experiments", "is_leaderboard",
           "load_leaderboard", "run_leaderboard", "write_leaderboard", "LEADERBOARD_METRICS", "REFERENCE"]

#: the board's columns: (key, label, lower is better)
LEADERBOARD_METRICS = (
    ("rse_auc", "RSE AUC [RSE·s]", True),
    ("rse_final", "final RSE", True),
    ("found", "people found", False),
    ("all_found_s", "time until all found [s] (budget if never)", True),
    ("plan_s", "plan time per decision [s]", True),
    ("plan_ratio", "median plan time / flight time of the leg", True),
    ("collisions", "collisions (sum over trials)", True),
)
#: the reference planner the board tests against the baselines (issue 28, point 3)
REFERENCE = "lookahead"
#: the baselines it must beat
BASELINES = ("coverage_best", "ipp")


class LeaderboardEntry(StrictModel):
    """One scenario of the suite."""

    scenario: str = Field(min_length=1, description="a scenario name or YAML path")
    label: str = Field(min_length=1, description="the column's name and the results folder (a safe slug)")
    trials: int = Field(ge=1, le=1000)
    seed: int = Field(0, ge=0)
    budget_s: float | None = Field(None, gt=0, le=86_400, description="null: the scenario's")
    env: dict[str, Any] = Field(default_factory=dict, description="env options (as an experiment's env)")
    overrides: dict[str, Any] = Field(default_factory=dict, description="merged onto the scenario")
    skip: tuple[str, ...] = Field((), description="agent names that do not fly this entry (and why, in a comment)")
    quick_trials: int = Field(1, ge=1, le=100, description="trials of the --quick board")
    quick_budget_s: float | None = Field(None, gt=0, le=86_400, description="the --quick board's budget")
    quick_skip: tuple[str, ...] = Field((), description="agents the --quick board leaves out here (their set-up "
                                                       "alone takes minutes)")

    @field_validator("label")
    @classmethod
    def _slug(cls, v: str) -> str:
        problem = name_problem(v)
        if problem:
            raise ValueError(problem)
        return v


class LeaderboardConfig(StrictModel):
    """The suite and its agents (``kind: leaderboard``)."""

    kind: Literal["leaderboard"] = "leaderboard"
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    agents: tuple[Any, ...] = Field(min_length=1, description="as an experiment's agents; coverage_best is special")
    entries: tuple[LeaderboardEntry, ...] = Field(min_length=1)
    metrics: tuple[str, ...] = ("rse", "targets_found")

    @model_validator(mode="wrap")
    @classmethod
    def _every_problem_at_once(cls, data: Any, handler):
        """A field error (``trials: 0``) stops pydantic before the checks that need the whole
        board: an unknown agent or scenario would surface only once that is fixed. On a field
        error, the agents named by string and the entries' scenarios are checked too, and every
        problem is reported at once."""
        try:
            return handler(data)
        except ValidationError as exc:
            extra = _reference_problems(data)
            if not extra:
                raise
            found = exc.errors(include_url=False)
            details = [InitErrorDetails(type=e["type"], loc=e["loc"], input=e.get("input"),
                                        **({"ctx": e["ctx"]} if e.get("ctx") else {})) for e in found]
            have = {tuple(e["loc"]) for e in found}
            details += [InitErrorDetails(type=PydanticCustomError("config", "{message}", {"message": msg}),
                                         loc=loc, input=inp) for loc, msg, inp in extra if tuple(loc) not in have]
            raise ValidationError.from_exception_data(cls.__name__, details) from None

    @model_validator(mode="after")
    def _entries_are_experiments(self) -> "LeaderboardConfig":
        """Each entry must make a valid experiment (its agents, scenario, env): checked at load."""
        labels = [e.label for e in self.entries]
        errors = [(("entries", i, "label"), f"label {lab!r} is used twice", lab)
                  for i, lab in enumerate(labels) if lab in labels[:i]]
        for i, e in enumerate(self.entries):
            try:
                entry_experiments(self.model_copy(update={"entries": (e,)}))
            except ConfigError as exc:
                errors.append((("entries", i), "; ".join(getattr(exc, "errors", None) or [str(exc)]), e.label))
        raise_errors(errors)
        return self

    def with_agents(self, extra: list[str]) -> "LeaderboardConfig":
        """The board with ``extra`` agents (names, paths, entry points) added to every entry;
        ConfigError naming each one that is no agent (once, not once per entry)."""
        from ipp_gym.agents.config import resolve_agent_ref

        problems = []
        for a in extra:  # each named once, not once per entry
            try:
                resolve_agent_ref(a)
            except ConfigError as exc:
                problems += [f"--agent {a!r}: {line}" for line in exc.errors]
        if problems:
            raise ConfigError(problems)
        data = self.model_dump()
        data["agents"] = list(self.agents) + list(extra)
        try:
            return LeaderboardConfig.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, LeaderboardConfig)) from None


def _reference_problems(data: Any) -> list[tuple[tuple[str | int, ...], str, Any]]:
    """(loc, message, input) for each agent named by a string that is no agent and each
    entry's scenario that does not load, read from the raw config (nothing else checked)."""
    if not isinstance(data, dict):
        return []
    from ipp_gym.agents.config import resolve_agent_ref

    out: list = []
    agents = data.get("agents")
    for i, a in enumerate(agents if isinstance(agents, (list, tuple)) else ()):
        if isinstance(a, str) and a != "coverage_best":
            try:
                resolve_agent_ref(a)
            except ConfigError as exc:
                out.append((("agents", i), "; ".join(exc.errors), a))
            except Exception:  # noqa: BLE001  (best effort: the board's own check names it once the fields pass)
                continue
    entries = data.get("entries")
    for i, e in enumerate(entries if isinstance(entries, (list, tuple)) else ()):
        scen = e.get("scenario") if isinstance(e, dict) else None
        if isinstance(scen, str) and scen:
            try:
                load_scenario(scen)
            except ConfigError as exc:
                out.append((("entries", i, "scenario"), "; ".join(getattr(exc, "errors", None) or [str(exc)]), scen))
            except Exception:  # noqa: BLE001  (as above)
                continue
    return out


def is_leaderboard(name_or_path: str | os.PathLike[str]) -> bool:
    """Whether ``name_or_path`` names a ``kind: leaderboard`` config (without validating it)."""
    return configio.names_kind("experiment", name_or_path, "leaderboard")


def load_leaderboard(name_or_path: str | os.PathLike[str]) -> LeaderboardConfig:
    """A leaderboard by name (``configs/experiments/<name>.yaml``) or path; ConfigError otherwise."""
    return configio.load_config(configio.find_config("experiment", name_or_path),  # type: ignore[return-value]
                                kind="leaderboard")


def coverage_best_height(scenario) -> float:
    """The lawnmower's height for the scenario's detector (see the module docstring): over the
    flight band every 0.5 m, the argmax of q(h) · 2h·tan(θx/2)."""
    from ipp_gym.agents.lookahead import look_quality
    from ipp_gym.scenario import make_sensor

    cfg = load_scenario(scenario) if isinstance(scenario, str) else scenario
    sensor = make_sensor(cfg)
    lo, hi = cfg.flight.min_height_m + 0.05, cfg.flight.max_height_m - 0.05
    hs = np.arange(math.ceil(lo * 2) / 2, hi + 1e-9, 0.5)
    tx, _ = sensor.camera._tan_half
    rate = look_quality(sensor, hs) * 2 * hs * tx
    return float(hs[int(np.argmax(rate))])


def _agent_name(a: Any) -> str:
    if isinstance(a, str):
        return Path(a).stem if a.endswith((".yaml", ".yml")) else a
    if isinstance(a, dict):
        return str(a.get("name") or a.get("config") or "?")
    return str(a)


def entry_experiments(lb: LeaderboardConfig, quick: bool = False) -> list[tuple[LeaderboardEntry, ExperimentConfig]]:
    """One experiment per entry (named by its label), coverage_best resolved; validated."""
    out = []
    for e in lb.entries:
        cfg = load_scenario(e.scenario)
        if e.overrides:
            cfg = with_overrides(cfg, e.overrides)
        agents = []
        for a in lb.agents:
            name = _agent_name(a)
            if name in e.skip or (quick and name in e.quick_skip):
                continue
            if a == "coverage_best":
                h = coverage_best_height(cfg)
                a = {"config": "coverage", "name": "coverage_best", "params": {"altitude_m": h},
                     "description": f"coverage at {h:g} m, the best height for this scenario's detector"}
            agents.append(a)
        data = {"name": e.label, "description": f"{lb.name}: {e.scenario}", "scenarios": [e.scenario],
                "agents": agents, "trials": e.quick_trials if quick else e.trials, "seed": e.seed,
                "metrics": list(lb.metrics), "env": dict(e.env), "overrides": dict(e.overrides)}
        budget = e.quick_budget_s if quick and e.quick_budget_s else e.budget_s
        if budget is not None:
            data["budget_s"] = budget
        try:
            exp = ExperimentConfig.model_validate(data)
        except (ValidationError, ConfigError) as exc:
            where = f"leaderboard {lb.name!r}, entry {e.label!r}"
            lines = (format_validation_error(exc, ExperimentConfig) if isinstance(exc, ValidationError)
                     else exc.errors)
            raise ConfigError([f"{where}, {line}" for line in lines]) from None
        out.append((e, exp))
    return out


def run_leaderboard(lb: LeaderboardConfig, results: str | os.PathLike[str] = "results", *, quick: bool = False,
                    workers: int | None = None, progress: bool = True, force: bool = False,
                    trial_timeout_s: float | None = None, log=None) -> dict:
    """Run every entry (resuming what is complete), then :func:`write_leaderboard`."""
    from ipp_gym.experiments.harness import run_experiment

    name = f"{lb.name}_quick" if quick else lb.name
    root = Path(results) / name
    failed = []
    for e, exp in entry_experiments(lb, quick):
        summary = run_experiment(exp, root, workers=workers, progress=progress, force=force,
                                 trial_timeout_s=trial_timeout_s, log=log)
        failed += [(e.label, str(t), err) for t, err, _ in summary.failed]
        if summary.interrupted:
            break
    out = write_leaderboard(lb, root)
    out["failed"] = failed
    return out


# --------------------------------------------------------------------------- the table
def _cell_values(res, agent: str, budget: float) -> dict[str, list[float]]:
    from ipp_gym.experiments.report import step_integral, time_all_found

    trs = res.trials[(res.experiment.scenarios[0].key, agent)]
    out: dict[str, list[float]] = {k: [] for k, _, _ in LEADERBOARD_METRICS}
    for tr in trs:
        c = tr.curve
        out["rse_auc"].append(step_integral(c["t_s"], c["rse"], budget))
        out["rse_final"].append(float(c["rse"][-1]))
        out["found"].append(float(c["targets_found"][-1]))
        t_all = time_all_found(tr)
        out["all_found_s"].append(budget if t_all is None else t_all)   # censored at the budget
        plan = np.asarray(c["plan_s"][1:], dtype=float)
        legs = np.diff(np.asarray(c["t_s"], dtype=float))
        out["plan_s"].append(float(plan.mean()) if plan.size else 0.0)
        ok = legs > 1e-9
        out["plan_ratio"].append(float(np.median(plan[ok] / legs[ok])) if ok.any() else 0.0)
        out["collisions"].append(float(c["collisions"][-1]))
    return out


def _prior(res, budget: float) -> dict[str, float]:
    trs = [tr for g in res.trials.values() for tr in g]
    if not trs:
        return {}
    rse0 = float(np.mean([tr.curve["rse"][0] for tr in trs]))
    return {"rse_auc": rse0 * budget, "rse_final": rse0, "found": 0.0, "all_found_s": budget,
            "plan_s": 0.0, "plan_ratio": 0.0, "collisions": 0.0}


def _ranks(means: dict[str, float], lower: bool) -> dict[str, int]:
    """Competition ranks ("1224"): equal means share the best rank of their block."""
    order = sorted((v if lower else -v, a) for a, v in means.items() if math.isfinite(v))
    out: dict[str, int] = {}
    for i, (v, a) in enumerate(order):
        out[a] = out[order[i - 1][1]] if i and v == order[i - 1][0] else i + 1
    return out


def write_leaderboard(lb: LeaderboardConfig, root: str | os.PathLike[str]) -> dict:
    """``leaderboard.md``, ``leaderboard.json`` and ``leaderboard_ranks.png`` under ``root``
    from the entries' results (partial results included, and said so)."""
    from scipy import stats

    from ipp_gym.experiments.harness import atomic_write
    from ipp_gym.experiments.report import load_results

    root = Path(root)
    cols, data, priors, status, heights = [], {}, {}, [], {}
    for e in lb.entries:
        folder = root / e.label
        if not (folder / "experiment.json").is_file():
            status.append(f"{e.label}: not run")
            continue
        res = load_results(folder)
        budget = res.budgets[res.experiment.scenarios[0].key]
        cols.append(e.label)
        priors[e.label] = _prior(res, budget)
        for label in res.experiment.agent_labels():
            data.setdefault(label, {})[e.label] = _cell_values(res, label, budget)
        for a in res.experiment.agents:
            if a.name == "coverage_best":
                heights[e.label] = a.params.get("altitude_m")
        status.append(f"{e.label}: {res.complete} of {res.expected} trials"
                      + (f" ({len(res.errored)} errored, {len(res.missing)} missing)" if res.partial else ""))
    agents = list(data)
    md = [f"# {lb.name}", "", lb.description, "", "Trials: " + "; ".join(status) + ".", ""]
    if heights:
        md += ["coverage_best flies at " + ", ".join(f"{h:g} m on {c}" for c, h in heights.items())
               + " (the detector's best sweep height: argmax of look quality × swath width).", ""]
    summary: dict[str, Any] = {"leaderboard": lb.name, "entries": cols, "status": status, "tables": {}, "tests": []}
    mean_rank: dict[str, list[int]] = {a: [] for a in agents}
    for key, label, lower in LEADERBOARD_METRICS:
        head = ["agent"] + cols + (["mean rank"] if key == "rse_auc" else [])
        lines = [f"## {label}", "", "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        cells: dict[str, list[str]] = {a: [] for a in agents}
        table: dict[str, dict[str, Any]] = {a: {} for a in agents}
        for c in cols:
            means = {a: float(np.mean(data[a][c][key])) for a in agents if c in data[a] and data[a][c][key]}
            ranks = _ranks(means, lower)
            for a in agents:
                if a not in means:
                    cells[a].append("–")
                    continue
                v = means[a]
                sd = float(np.std(data[a][c][key], ddof=1)) if len(data[a][c][key]) > 1 else 0.0
                cells[a].append(f"{v:.4g} ± {sd:.2g} ({ranks[a]})" if key not in ("collisions",)
                                else f"{v * len(data[a][c][key]):g} ({ranks[a]})")
                table[a][c] = {"mean": v, "sd": sd, "rank": ranks[a], "n": len(data[a][c][key])}
                if key == "rse_auc":
                    mean_rank[a].append(ranks[a])
        prior_cells = [f"{priors[c].get(key, float('nan')):.4g}" if c in priors else "–" for c in cols]
        lines.append("| *prior* (no flight) | " + " | ".join(prior_cells) + (" | – |" if key == "rse_auc" else " |"))
        order = sorted(agents, key=lambda a: np.mean(mean_rank[a]) if mean_rank[a] else 1e9) if key == "rse_auc" else agents
        for a in order:
            extra = [f"{np.mean(mean_rank[a]):.2f}" if mean_rank[a] else "–"] if key == "rse_auc" else []
            lines.append("| " + " | ".join([a] + cells[a] + extra) + " |")
        md += lines + [""]
        summary["tables"][key] = table
    md += ["Each cell: mean ± standard deviation over the entry's trials (rank among the agents). "
           "Time until all found counts a trial that never found everyone at the budget. "
           "Collisions: contacts summed over the trials.", ""]
    # the reference planner against the baselines (issue 28, point 3)
    if REFERENCE in data:
        md += ["## The reference planner against the baselines", "",
               f"One-sided Mann–Whitney U, {REFERENCE} lower than the baseline, per entry (α = 0.05).", "",
               "| entry | metric | baseline | p | verdict |", "|---|---|---|---|---|"]
        wins: dict[str, int] = {}
        for c in cols:
            beats_all = True
            for key in ("rse_auc", "all_found_s"):
                for b in BASELINES:
                    a_vals = data[REFERENCE].get(c, {}).get(key, [])
                    b_vals = data.get(b, {}).get(c, {}).get(key, [])
                    if len(a_vals) < 2 or len(b_vals) < 2:
                        p, verdict = None, f"not testable (n = {len(a_vals)}, {len(b_vals)})"
                        beats_all = False
                    elif np.allclose(a_vals, a_vals[0]) and np.allclose(b_vals, a_vals[0]):
                        p, verdict = 1.0, "not supported (identical)"
                        beats_all = False
                    else:
                        p = float(stats.mannwhitneyu(a_vals, b_vals, alternative="less").pvalue)
                        verdict = "supported" if p < 0.05 else "not supported"
                        beats_all &= p < 0.05
                    md.append(f"| {c} | {key} | {b} | {'–' if p is None else f'{p:.3g}'} | {verdict} |")
                    summary["tests"].append({"entry": c, "metric": key, "baseline": b, "p": p, "verdict": verdict})
            wins[c] = int(beats_all)
        n_win = sum(wins.values())
        md += ["", f"**{REFERENCE} beats every baseline on RSE AUC and time until all found on {n_win} of "
               f"{len(cols)} entries** ({', '.join(c for c, w in wins.items() if w) or 'none'}).", ""]
        summary["reference_wins"] = wins
    plot = _plot_ranks(summary["tables"].get("rse_auc", {}), cols, root / "leaderboard_ranks")
    if plot:
        md += [f"![ranks]({plot.name})", ""]
    text = "\n".join(md)
    atomic_write(root / "leaderboard.md", text.encode())
    atomic_write(root / "leaderboard.json", (json.dumps(summary, indent=1, default=float) + "\n").encode())
    return {"markdown": text, "summary": summary, "report": root / "leaderboard.md", "plot": plot}


def _plot_ranks(table: dict, cols: list[str], stem: Path) -> Path | None:
    if not table or not cols:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ipp_gym.experiments.report import save_plot

    agents = sorted(table, key=lambda a: np.mean([table[a][c]["rank"] for c in cols if c in table[a]] or [1e9]))
    ranks = np.array([[table[a][c]["rank"] if c in table[a] else np.nan for c in cols] for a in agents], dtype=float)
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(cols), 0.9 + 0.42 * len(agents)))
    im = ax.imshow(ranks, cmap="viridis_r", aspect="auto")
    for i, a in enumerate(agents):
        for j, c in enumerate(cols):
            if c in table[a]:
                ax.text(j, i, f"{int(ranks[i, j])}\n{table[a][c]['mean']:.0f}", ha="center", va="center",
                        fontsize=7, color="white" if ranks[i, j] > np.nanmax(ranks) / 2 else "black")
    ax.set_xticks(range(len(cols)), cols, rotation=20)
    ax.set_yticks(range(len(agents)), agents)
    ax.set_title("RSE AUC: rank (and mean) per entry, lower is better")
    fig.colorbar(im, ax=ax, label="rank")
    fig.tight_layout()
    paths = save_plot(fig, stem)
    plt.close(fig)
    return next((p for p in paths if p.suffix == ".png"), None)
