"""Reports from a results folder: thesis-style plots, a Markdown table, the claims tested.

``ipp-gym report RESULTS`` calls :func:`write_report` on one experiment's folder (what
``ipp-gym run`` wrote; see :mod:`ipp_gym.experiments.harness`). Everything comes from the files;
nothing from memory of a run.

Curves. A metric is a step function of flight time: it changes when a decision's shots
are fused and is constant in between. Each trial's curve is sampled on a common time grid
(0 to the budget) by holding the last value at or before each time (a trial that ended
early, by a contact, holds its last value to the budget). The plots show, per metric, the
mean over trials with a one-standard-deviation band, one line per agent (per scenario and
agent when an experiment has several scenarios), as PNG and SVG.

Table, per scenario and agent: the trials that count (complete ones), each metric's final
value and its area under the curve (mean ± std over trials), the time until all targets
were found (mean over the trials that found all of them, and how many did), and the
agent's planning wall time per decision (mean over all decisions).

Claims (from the experiment's ``claims``). ``better: A, than: B`` — a one-sided
Mann–Whitney U test of A's per-trial values against B's, in the metric's direction (lower
RSE is better; more targets found is better). ``lower_std: A, than: B`` — the one-sided
Brown–Forsythe test: Levene's test with the median as centre, in its two-group form a pooled
t-test on the absolute deviations from each group's median (its square is Levene's W), one
sided (A's deviations smaller). A claim is *supported* when p < alpha (0.05 unless the claim
says otherwise); each line gives the test, the statistic, p and the sample sizes. The
values compared are taken ``at`` the end of the flight (``final``), as the time average
over the budget (``auc``), or at a given flight time. Partial results (missing or errored
trials) are reported and tested as they are, and the report says so.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ipp_gym.experiments.config import Claim, ExperimentConfig
from ipp_gym.experiments.harness import atomic_write, read_curve
from ipp_gym.metrics import METRICS, lower_is_better

__all__ = ["Results", "TrialData", "load_results", "step_values", "claim_lines", "ClaimResult", "write_report",
           "summary_table"]

GRID_POINTS = 601


@dataclass
class TrialData:
    scenario: str
    agent: str
    seed: int
    curve: dict[str, np.ndarray]
    meta: dict

    def metric(self, name: str) -> np.ndarray:
        return self.curve[name]


@dataclass
class Results:
    """One experiment's results, as read from its folder."""

    folder: Path
    experiment: ExperimentConfig
    budgets: dict[str, float]                            # scenario -> budget [s]
    trials: dict[tuple[str, str], list[TrialData]]       # (scenario, agent) -> complete trials
    errored: list[tuple[str, str, int, str]] = field(default_factory=list)  # scenario, agent, seed, error
    missing: list[tuple[str, str, int]] = field(default_factory=list)

    @property
    def expected(self) -> int:
        return len(self.experiment.scenarios) * len(self.experiment.agent_labels()) * len(self.experiment.trial_seeds())

    @property
    def complete(self) -> int:
        return sum(len(v) for v in self.trials.values())

    @property
    def partial(self) -> bool:
        return bool(self.errored or self.missing)

    def groups(self) -> list[tuple[str, str]]:
        return [(s.key, a) for s in self.experiment.scenarios for a in self.experiment.agent_labels()]


def load_results(folder: str | os.PathLike[str]) -> Results:
    """Read ``experiment.json`` and every trial's sidecar and curve under ``folder``."""
    folder = Path(folder)
    meta_path = folder / "experiment.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{folder} is not a results folder of one experiment (no experiment.json; "
                                "`ipp-gym run` writes it)")
    meta = json.loads(meta_path.read_text())
    cfg = dict(meta["config"])
    cfg.pop("kind", None)
    exp = ExperimentConfig.model_validate(cfg)
    budgets = {k: float(v["flight"]["budget_s"]) for k, v in meta["scenarios"].items()}
    res = Results(folder, exp, budgets, {(s.key, a): [] for s in exp.scenarios for a in exp.agent_labels()})
    for scen, agent in res.groups():
        for seed in meta["seeds"]:
            stem = folder / scen / agent / f"seed_{int(seed):04d}"
            side = stem.with_suffix(".json")
            if not side.is_file():
                res.missing.append((scen, agent, int(seed)))
                continue
            try:
                m = json.loads(side.read_text())
            except ValueError:
                res.missing.append((scen, agent, int(seed)))
                continue
            if m.get("status") != "ok":
                res.errored.append((scen, agent, int(seed), m.get("error") or "?"))
                continue
            csv = stem.with_suffix(".csv")
            if not csv.is_file():
                res.missing.append((scen, agent, int(seed)))
                continue
            curve = {k: np.asarray(v, dtype=float) for k, v in read_curve(csv).items()}
            res.trials[(scen, agent)].append(TrialData(scen, agent, int(seed), curve, m))
    return res


# --------------------------------------------------------------------------- curves


def step_values(t: np.ndarray, v: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The step function through (t, v) — v[i] from t[i] until t[i+1] — sampled at ``grid``.

    Before the first time it takes the first value; after the last, the last.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    idx = np.searchsorted(t, grid, side="right") - 1
    return v[np.clip(idx, 0, len(v) - 1)]


def step_integral(t: np.ndarray, v: np.ndarray, end: float) -> float:
    """∫_0^end of the step function (the last value held to ``end``)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    edges = np.append(np.clip(t, 0, end), end)
    return float(np.sum(v * np.diff(edges)))


def trial_value(tr: TrialData, metric: str, at: str | float, budget: float) -> float:
    t, v = tr.curve["t_s"], tr.curve[metric]
    if at == "final":
        return float(v[-1])
    if at == "auc":
        return step_integral(t, v, budget) / budget
    return float(step_values(t, v, np.array([float(at)]))[0])


def time_all_found(tr: TrialData) -> float | None:
    found, total = tr.curve["targets_found"], tr.curve["targets_total"]
    ok = np.nonzero((total > 0) & (found >= total))[0]
    return float(tr.curve["t_s"][ok[0]]) if ok.size else None


# --------------------------------------------------------------------------- claims


@dataclass
class ClaimResult:
    claim: Claim
    subject: tuple[str, str]
    other: tuple[str, str]
    metric: str
    status: str            # "supported", "not supported", "cannot test"
    test: str
    p: float | None
    statistic: float | None
    n: tuple[int, int]
    detail: str

    @property
    def supported(self) -> bool:
        return self.status == "supported"

    def line(self, multi_scenario: bool) -> str:
        c = self.claim
        same = self.subject[0] == self.other[0]
        if same:
            sa, sb = self.subject[1], self.other[1]
            where = f" on {self.subject[0]}" if multi_scenario else ""
        else:
            sa, sb = "/".join(self.subject), "/".join(self.other)
            where = ""
        at = ("at the end" if c.at == "final" else "time-averaged over the flight" if c.at == "auc"
              else f"at t = {float(c.at):g} s")
        if c.kind == "better":
            lower = (c.direction or ("lower" if lower_is_better(self.metric) else "higher")) == "lower"
            what = f"{sa} has {'lower' if lower else 'higher'} {self.metric} than {sb} {at}{where}"
        elif c.kind == "faster":
            what = (f"{sa} reaches {sb}'s final {self.metric} in less than {c.ratio:g} of {sb}'s flight time"
                    f"{where}")
        else:
            what = f"{sa} spreads less in {self.metric} than {sb} {at}{where}"
        words = f" (thesis: \"{c.text}\")" if c.text else ""
        if self.p is not None and self.statistic is not None:
            sym = {"better": "U", "faster": "W"}.get(c.kind, "t")
            stats = f"{self.test}, {sym} = {self.statistic:.4g}, p = {self.p:.3g}, "
        else:
            stats = f"{self.test}, "
        n = f"n = {self.n[0]} paired seeds" if c.kind == "faster" else f"n = {self.n[0]} vs {self.n[1]}"
        return (f"**{self.status.upper()}** — {what}{words}: {stats}{n}"
                f"{'; ' + self.detail if self.detail else ''}")


def _resolve_groups(res: Results, claim: Claim) -> list[tuple[tuple[str, str], tuple[str, str]]]:
    labels = [claim.scenario] if claim.scenario else [s.key for s in res.experiment.scenarios]
    pairs = []

    def group(ref: str, scen: str) -> tuple[str, str]:
        if "/" in ref:
            s, _, a = ref.partition("/")
            return s, a
        return scen, ref

    explicit = "/" in claim.subject and all("/" in t for t in claim.than)
    for scen in labels[:1] if explicit else labels:
        for other in claim.than:
            pairs.append((group(claim.subject, scen), group(other, scen)))
    return pairs


def _test(claim: Claim, metric: str, a: np.ndarray, b: np.ndarray) -> tuple[str, float | None, float | None, str]:
    from scipy import stats

    if claim.kind == "better":
        lower = (claim.direction or ("lower" if lower_is_better(metric) else "higher")) == "lower"
        test = "one-sided Mann–Whitney U"
        if len(a) < 1 or len(b) < 1:
            return test, None, None, "no trials"
        r = stats.mannwhitneyu(a, b, alternative="less" if lower else "greater", method="auto")
        detail = f"median {np.median(a):.4g} vs {np.median(b):.4g}, mean {a.mean():.4g} vs {b.mean():.4g}"
        floor = 1.0 / math.comb(len(a) + len(b), len(a))  # the exact test's smallest p (complete separation)
        if floor >= claim.alpha:
            detail += f"; with {len(a)} vs {len(b)} trials p cannot go below {floor:.3g}: too few to support it"
        return test, float(r.statistic), float(r.pvalue), detail
    test = "one-sided Brown–Forsythe (Levene about the median)"
    if len(a) < 2 or len(b) < 2:
        return test, None, None, "needs at least 2 trials a side"
    za, zb = np.abs(a - np.median(a)), np.abs(b - np.median(b))
    detail = f"std {a.std(ddof=1):.4g} vs {b.std(ddof=1):.4g}"
    if np.all(np.concatenate([za, zb]) == np.concatenate([za, zb])[0]):
        return test, None, None, detail + "; no spread to compare"
    with warnings.catch_warnings():  # nearly equal deviations: scipy warns of precision loss, p is still defined
        warnings.simplefilter("ignore", RuntimeWarning)
        r = stats.ttest_ind(za, zb, equal_var=True, alternative="less")
    return test, float(r.statistic), float(r.pvalue), detail


def time_to_reach(t: np.ndarray, v: np.ndarray, target: float, lower: bool = True) -> float:
    """The first flight time at which the step curve (t, v) is at least as good as
    ``target`` (at or below it when lower is better); inf if it never is."""
    ok = np.asarray(v, dtype=float) <= target if lower else np.asarray(v, dtype=float) >= target
    idx = np.nonzero(ok)[0]
    return float(np.asarray(t, dtype=float)[idx[0]]) if idx.size else float("inf")


def reach_ratios(a: list[TrialData], b: list[TrialData], metric: str, lower: bool = True) -> dict[int, float]:
    """Per seed both groups have: A's time to reach B's final value over B's flight time."""
    by_seed = {tr.seed: tr for tr in b}
    out = {}
    for tr in a:
        other = by_seed.get(tr.seed)
        if other is None:
            continue
        flight = float(other.curve["t_s"][-1])
        target = float(other.curve[metric][-1])
        if flight <= 0 or not np.isfinite(target):
            continue
        out[tr.seed] = time_to_reach(tr.curve["t_s"], tr.curve[metric], target, lower) / flight
    return out


def mean_curve_ratio(res: Results, ga: tuple[str, str], gb: tuple[str, str], metric: str, lower: bool = True) -> float:
    """The same ratio on the mean curves (what a plot of the means shows): the time A's mean
    curve reaches B's mean final value, over B's budget."""
    trs_a, trs_b = res.trials.get(ga, []), res.trials.get(gb, [])
    if not trs_a or not trs_b:
        return float("nan")
    end = max(res.budgets.get(ga[0], 1.0), res.budgets.get(gb[0], 1.0))
    grid = np.linspace(0.0, end, 4 * GRID_POINTS)
    mean_a = np.mean([step_values(tr.curve["t_s"], tr.curve[metric], grid) for tr in trs_a], axis=0)
    target = float(np.mean([tr.curve[metric][-1] for tr in trs_b]))
    flight = float(np.mean([tr.curve["t_s"][-1] for tr in trs_b]))
    return time_to_reach(grid, mean_a, target, lower) / flight


def _test_faster(claim: Claim, ratios: np.ndarray) -> tuple[str, float | None, float | None, str]:
    from scipy import stats

    test = f"one-sided Wilcoxon signed-rank of the per-seed ratios against {claim.ratio:g}"
    if ratios.size < 1:
        return test, None, None, "no seeds in common"
    capped = np.minimum(ratios, 10.0)  # never reached: a ratio above any that counts
    finite = ratios[np.isfinite(ratios)]
    detail = (f"per-seed ratio median {np.median(capped):.3g}"
              + (f", mean {finite.mean():.3g}" if finite.size else "")
              + (f"; {int((~np.isfinite(ratios)).sum())} seed(s) never reached it" if finite.size < ratios.size else ""))
    diff = capped - claim.ratio
    if np.all(diff == 0):
        return test, None, None, detail + "; every ratio equals the bound"
    r = stats.wilcoxon(diff, alternative="less", zero_method="wilcox")
    floor = 0.5 ** int(np.count_nonzero(diff))
    if floor >= claim.alpha:
        detail += f"; with {np.count_nonzero(diff)} seeds p cannot go below {floor:.3g}: too few to support it"
    return test, float(r.statistic), float(r.pvalue), detail


def claim_lines(res: Results) -> list[ClaimResult]:
    """Every claim of the experiment tested on ``res``, one result per compared pair."""
    out = []
    for claim in res.experiment.claims:
        metric = res.experiment.metric_for(claim)
        for ga, gb in _resolve_groups(res, claim):
            if claim.kind == "faster":
                lower = (claim.direction or ("lower" if lower_is_better(metric) else "higher")) == "lower"
                ratios = np.array(list(reach_ratios(res.trials.get(ga, []), res.trials.get(gb, []), metric,
                                                    lower).values()))
                test, stat, p, detail = _test_faster(claim, ratios)
                mc = mean_curve_ratio(res, ga, gb, metric, lower)
                detail = f"mean-curve ratio {mc:.3g}; " + detail
                status = "cannot test" if p is None or not math.isfinite(p) else (
                    "supported" if p < claim.alpha else "not supported")
                out.append(ClaimResult(claim, ga, gb, metric, status, test, p, stat, (len(ratios), len(ratios)),
                                       detail))
                continue
            vals = []
            for g in (ga, gb):
                budget = res.budgets.get(g[0], 1.0)
                vals.append(np.array([trial_value(tr, metric, claim.at, budget) for tr in res.trials.get(g, [])]))
            a, b = vals
            a, b = a[np.isfinite(a)], b[np.isfinite(b)]
            test, stat, p, detail = _test(claim, metric, a, b)
            if p is None or not math.isfinite(p):
                status = "cannot test"
                p = None
            else:
                status = "supported" if p < claim.alpha else "not supported"
            if p is not None and claim.alpha != 0.05:
                detail += f"; alpha {claim.alpha:g}"
            out.append(ClaimResult(claim, ga, gb, metric, status, test, p, stat, (len(a), len(b)), detail))
    return out


# --------------------------------------------------------------------------- table and plots


def _pm(x: list[float] | np.ndarray, digits: int = 4) -> str:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    if x.size == 1:
        return f"{x[0]:.{digits}g}"
    return f"{x.mean():.{digits}g} ± {x.std(ddof=1):.{digits - 1}g}"


def summary_table(res: Results) -> tuple[str, list[dict]]:
    """The Markdown table and its rows as data."""
    exp = res.experiment
    multi = len(exp.scenarios) > 1
    n_seeds = len(exp.trial_seeds())
    head = (["scenario"] if multi else []) + ["agent", "trials"]
    for m in exp.metrics:
        head += [f"final {m}", f"AUC {m}"]
    head += ["all targets found at [s]", "found all", "plan s / decision"]
    teams = any(n > 1 for _, _, n in exp.teams())
    if teams:
        head += ["UAVs", "closest UAVs [m]"]
    sizes = {label: n for label, _, n in exp.teams()}
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    rows = []
    for g in res.groups():
        trs = res.trials[g]
        budget = res.budgets[g[0]]
        cells = ([g[0]] if multi else []) + [g[1], f"{len(trs)}/{n_seeds}"]
        row: dict[str, Any] = {"scenario": g[0], "agent": g[1], "trials": len(trs), "expected": n_seeds}
        for m in exp.metrics:
            final = [tr.curve[m][-1] for tr in trs]
            auc = [step_integral(tr.curve["t_s"], tr.curve[m], budget) for tr in trs]
            cells += [_pm(final), _pm(auc)]
            row[f"final_{m}"] = final
            row[f"auc_{m}"] = auc
        found = [time_all_found(tr) for tr in trs]
        hit = [f for f in found if f is not None]
        cells += [_pm(hit, 3) if hit else "–", f"{len(hit)}/{len(trs)}"]
        plan = np.concatenate([tr.curve["plan_s"][1:] for tr in trs]) if trs else np.zeros(0)
        cells.append(f"{plan.mean():.3g}" if plan.size else "–")
        row.update(all_found_s=hit, found_all=len(hit), plan_s_per_decision=float(plan.mean()) if plan.size else None)
        if teams:
            seps = [tr.meta.get("min_separation_m") for tr in trs]
            seps = [float(x) for x in seps if x is not None]
            cells += [str(sizes.get(g[1], 1)), f"{min(seps):.3f}" if seps else "–"]
            row.update(n_uavs=sizes.get(g[1], 1), min_separation_m=min(seps) if seps else None)
        rows.append(row)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines), rows


def _label(g: tuple[str, str], exp: ExperimentConfig) -> str:
    if len(exp.scenarios) == 1:
        return g[1]
    if len(exp.agent_labels()) == 1:
        return g[0]
    return f"{g[0]} / {g[1]}"


def plot_metric(res: Results, metric: str, path_stem: Path) -> list[Path]:
    """One metric's mean ± std curves as PNG and SVG. A team experiment over several scenarios
    gets one panel per scenario (colour: the agent, line style: the team size, each panel to
    its scenario's budget); any other experiment one panel with every (scenario, agent)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    exp = res.experiment
    teams = {label: (a.name, n) for label, a, n in exp.teams()}
    sizes = sorted({n for _, n in teams.values()})
    styles = ["-", "--", ":", "-."]
    scen = [s.key for s in exp.scenarios]
    panels = scen if (len(sizes) > 1 or sizes != [1]) and len(scen) > 1 else [None]
    per_panel = len(res.groups()) // max(len(scen), 1)
    rows = math.ceil(per_panel / max(len(sizes), 1))
    height = 4.2 if panels == [None] else 3.9 + 0.22 * rows
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 if len(panels) == 1 else 5.2 * len(panels), height),
                             dpi=110, squeeze=False, sharey=True)
    base_keys: list = []
    for pi, panel in enumerate(panels):
        ax = axes[0][pi]
        groups = [g for g in res.groups() if panel is None or g[0] == panel]
        end = res.budgets.get(panel, 1.0) if panel is not None else max(res.budgets.values())
        grid = np.linspace(0.0, end, GRID_POINTS)
        for g in groups:
            trs = res.trials[g]
            base, n = teams.get(g[1], (g[1], 1))
            key = base if panel is not None else (g[0], base)
            if key not in base_keys:
                base_keys.append(key)
            if not trs:
                continue
            ys = np.array([step_values(tr.curve["t_s"], tr.curve[metric], grid) for tr in trs])
            mean = np.nanmean(ys, axis=0)
            std = np.nanstd(ys, axis=0, ddof=1) if len(trs) > 1 else np.zeros_like(mean)
            colour = f"C{base_keys.index(key) % 10}"
            style = styles[sizes.index(n) % len(styles)] if len(sizes) > 1 else "-"
            label = g[1] if panel is not None else f"{_label(g, exp)} (n = {len(trs)})"
            ax.plot(grid, mean, color=colour, lw=1.8, ls=style, label=label, drawstyle="steps-post")
            ax.fill_between(grid, mean - std, mean + std, color=colour, alpha=0.12 if panel else 0.18,
                            step="post", lw=0)
        ax.set_xlabel("Flight time (s)")
        if pi == 0:
            ax.set_ylabel(METRICS.get(metric).label if metric in METRICS else metric)
        title = exp.name + (f" — thesis {exp.thesis}" if exp.thesis else "")
        ax.set_title(title if panel is None else f"{title}: {panel}", fontsize=10)
        ax.set_xlim(0, end)
        ax.grid(alpha=0.3)
        if panel is None:
            ax.legend(fontsize=8, frameon=False)
        if res.partial and pi == len(panels) - 1:
            ax.text(0.99, 0.01, f"partial: {res.complete}/{res.expected} trials", transform=ax.transAxes,
                    ha="right", va="bottom", fontsize=7, color="0.4")
    if panels != [None]:  # one legend under the panels: a column per team size
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=max(len(sizes), 1), fontsize=8, frameon=False)
        n = max((len(v) for v in res.trials.values()), default=0)
        fig.text(0.995, 0.005, f"n = {n} trials a line", ha="right", va="bottom", fontsize=7, color="0.4")
        fig.tight_layout(rect=(0, 0.045 * rows + 0.03, 1, 1))
    else:
        fig.tight_layout()
    out = []
    for ext in (".png", ".svg"):
        p = path_stem.with_suffix(ext)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.tmp{ext}")
        fig.savefig(tmp)
        os.replace(tmp, p)
        out.append(p)
    plt.close(fig)
    return out


def separation_lines(res: Results) -> list[str]:
    """For team experiments: per scenario and team, whether any two UAVs ever came closer
    than twice the UAV radius (the env's separation), from the trials' ``min_separation_m``."""
    exp = res.experiment
    sizes = {label: n for label, _, n in exp.teams()}
    if not any(n > 1 for n in sizes.values()):
        return []
    radii = {}
    for i, ref in enumerate(exp.scenarios):
        radii[ref.key] = float(exp.scenario_config(i).flight.uav_radius_m)
    lines = ["## UAV separation", ""]
    for g in res.groups():
        if sizes.get(g[1], 1) < 2 or not res.trials[g]:
            continue
        seps = np.array([float(tr.meta["min_separation_m"]) for tr in res.trials[g]
                         if tr.meta.get("min_separation_m") is not None])
        limit = 2 * radii[g[0]]
        bad = int((seps < limit).sum())
        where = f"{g[0]}/{g[1]}" if len(exp.scenarios) > 1 else g[1]
        verdict = "**kept**" if bad == 0 else f"**violated** in {bad} trial(s)"
        lines.append(f"- {where}: separation {verdict} over {len(seps)} trials — the closest two UAVs came was "
                     f"{seps.min():.3f} m (median over trials of each trial's closest {np.median(seps):.3f} m; "
                     f"the separation is 2 × radius = {limit:g} m)")
    return lines + [""]


def write_report(folder: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Plots, ``report.md`` and ``summary.json`` under ``out`` (default ``<folder>/report``).

    Returns a dict with ``markdown`` (the report text), ``table``, ``claims`` (lines),
    ``plots`` (paths), ``report`` (the Markdown file), ``partial`` and the counts.
    """

    res = load_results(folder)
    exp = res.experiment
    out_dir = Path(out) if out is not None else res.folder / "report"
    out_dir.mkdir(parents=True, exist_ok=True)
    plots = []
    for m in exp.metrics:
        plots += plot_metric(res, m, out_dir / f"{exp.name}_{m}")
    table, rows = summary_table(res)
    claims = claim_lines(res)
    multi = len(exp.scenarios) > 1
    claim_text = [c.line(multi) for c in claims]
    md = [f"# {exp.name}" + (f" — thesis {exp.thesis}" if exp.thesis else ""), ""]
    if exp.description:
        md += [exp.description, ""]
    status = f"{res.complete} of {res.expected} trials complete"
    if res.partial:
        status = (f"**Partial results**: {status}; {len(res.errored)} errored, {len(res.missing)} missing "
                  "(the table and the tests use the complete ones).")
    md += [status, ""]
    for p in plots:
        if p.suffix == ".png":
            md += [f"![{p.stem}]({p.name})", ""]
    md += [table, ""]
    md += ["Final and AUC: mean ± one standard deviation over trials; AUC is the area under the metric's step "
           "curve from 0 to the budget (metric × seconds). \"All targets found at\": mean over the trials that found every target.", ""]
    md += separation_lines(res)
    if claim_text:
        md += ["## Claims", ""] + [f"- {c}" for c in claim_text] + [""]
    if res.errored:
        md += ["## Errored trials", ""] + [f"- {s}/{a}/seed {seed}: {err}" for s, a, seed, err in res.errored] + [""]
    if res.missing:
        shown = res.missing[:20]
        md += ["## Missing trials", ""] + [f"- {s}/{a}/seed {seed}" for s, a, seed in shown]
        if len(res.missing) > len(shown):
            md.append(f"- … and {len(res.missing) - len(shown)} more")
        md.append("")
    text = "\n".join(md)
    report = out_dir / "report.md"
    atomic_write(report, text.encode())
    summary = {"experiment": exp.name, "complete": res.complete, "expected": res.expected,
               "errored": [list(e) for e in res.errored], "missing": [list(m) for m in res.missing],
               "rows": rows,
               "claims": [{"line": line, "status": c.status, "p": c.p, "test": c.test, "n": list(c.n),
                           "subject": list(c.subject), "other": list(c.other), "metric": c.metric}
                          for c, line in zip(claims, claim_text)]}
    atomic_write(out_dir / "summary.json", (json.dumps(summary, indent=1, default=float) + "\n").encode())
    return {"markdown": text, "table": table, "claims": claim_text, "claim_results": claims, "plots": plots,
            "report": report, "partial": res.partial, "complete": res.complete, "expected": res.expected,
            "errored": res.errored, "missing": res.missing}
