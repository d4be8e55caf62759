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
over the budget (``auc``), or at a given flight time. ``lower_std`` is the spread of those
per-trial numbers; the thesis's "average standard deviation" is a different statistic, the
across-seed std at each time averaged over time: ``lower_band_std`` (:func:`band_std`). The
other kinds (docs/claims.md): ``equivalent`` (TOST with a stated margin), ``lower_band_std``
(a permutation test over seeds), ``equals`` / ``below`` / ``above`` (every trial checked),
``decreasing`` / ``increasing`` (every trial, and a Wilcoxon signed-rank test), ``faster``;
``at`` may also be a window (``final_half``, ``{window: [t0, t1]}``), ``max``, ``min`` or
``mean`` (over the decisions). The table also gives each agent's band std over the whole
flight per metric. Partial results (missing or errored trials) are reported and tested as
they are, and the report says so.
"""

from __future__ import annotations

import contextlib
import csv
import io
import hashlib
import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ipp_gym.experiments.config import Claim, ExperimentConfig, Window
from ipp_gym.experiments.harness import atomic_write, read_curve
from ipp_gym.metrics import METRICS, lower_is_better

__all__ = ["Results", "TrialData", "load_results", "step_values", "step_integral", "trial_value", "window_bounds",
           "window_mean", "band_grid", "band_matrix", "band_std", "band_std_permutation", "claim_lines", "ClaimResult",
           "write_report", "summary_table", "search_facts", "walking_priors", "safety_table", "plot_shot_heights", "save_plot", "tidy_rows", "write_tidy_table",
           "TIDY_TRIAL_COLUMNS"]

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
    #: trials whose curve file does not match its sidecar (hash or row count): scenario, agent, seed, why
    corrupt: list[tuple[str, str, int, str]] = field(default_factory=list)
    #: the resolved scenario configs by key (experiment.json), for the walking people's prior
    scenario_configs: dict[str, dict] = field(default_factory=dict, repr=False)
    _walk_priors: dict | None = field(default=None, repr=False)

    @property
    def expected(self) -> int:
        return len(self.experiment.scenarios) * len(self.experiment.agent_labels()) * len(self.experiment.trial_seeds())

    @property
    def complete(self) -> int:
        return sum(len(v) for v in self.trials.values())

    @property
    def partial(self) -> bool:
        return bool(self.errored or self.missing or self.corrupt)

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
    res = Results(folder, exp, budgets, {(s.key, a): [] for s in exp.scenarios for a in exp.agent_labels()},
                  scenario_configs=dict(meta["scenarios"]))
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
            why = _curve_problem(csv, m)
            if why:
                res.corrupt.append((scen, agent, int(seed), why))
                continue
            curve = {k: np.asarray(v, dtype=float) for k, v in read_curve(csv).items()}
            res.trials[(scen, agent)].append(TrialData(scen, agent, int(seed), curve, m))
    return res


def _curve_problem(csv: Path, meta: dict) -> str | None:
    """Why the curve file ``csv`` is not the one its sidecar ``meta`` recorded, or None: its
    SHA-256 (``curve_sha256``) and its number of decisions (``rows``), as the harness wrote
    them (a sidecar without them, from before they were written, is taken as it is)."""
    try:
        data = csv.read_bytes()  # read once: the row count and the hash come from the same bytes
    except OSError as exc:
        return f"{csv.name} cannot be read: {exc}"
    rows = meta.get("rows")
    if rows is not None:
        n = sum(1 for line in data.splitlines()[1:] if line.strip())
        if n != int(rows):
            return f"{csv.name} has {n} rows, its sidecar says {rows}"
    want = meta.get("curve_sha256")
    if want is not None and hashlib.sha256(data).hexdigest() != want:
        return f"{csv.name} does not match its sidecar's curve_sha256 (changed after the run)"
    return None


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


def window_bounds(at: Any, budget: float) -> tuple[float, float] | None:
    """The window of flight time [t0, t1] that ``at`` averages over (None: ``at`` is not a
    window): ``auc`` → [0, budget], ``final_half`` → [budget/2, budget], ``{window: [t0, t1]}``."""
    if isinstance(at, Window):
        return at.t0, at.t1
    if at == "auc":
        return 0.0, float(budget)
    if at == "final_half":
        return float(budget) / 2, float(budget)
    return None


def window_mean(t: np.ndarray, v: np.ndarray, t0: float, t1: float) -> float:
    """The time average of the step function through (t, v) over [t0, t1] (the last value held
    past the curve's end): (∫_0^t1 − ∫_0^t0) / (t1 − t0)."""
    return (step_integral(t, v, t1) - step_integral(t, v, t0)) / (t1 - t0)


def trial_value(tr: TrialData, metric: str, at: Any, budget: float) -> float:
    """One trial's value of ``metric`` at ``at`` (see :class:`Claim`): ``final``; ``auc`` (the time
    average over [0, budget]); ``final_half`` / ``{window: [t0, t1]}`` (the time average over
    that window); ``max`` / ``min`` (over the curve's rows); ``mean`` (over the decisions' rows,
    i.e. every row after the t = 0 one, which no decision led to); a flight time (the value then)."""
    t, v = tr.curve["t_s"], tr.curve[metric]
    if at is None or at == "final":
        return float(v[-1])
    if at == "auc":
        return step_integral(t, v, budget) / budget
    win = window_bounds(at, budget)
    if win is not None:
        return window_mean(t, v, *win)
    if at in ("max", "min"):
        finite = v[np.isfinite(v)]
        if finite.size == 0:
            return float("nan")
        return float(finite.max() if at == "max" else finite.min())
    if at == "mean":
        rows = v[1:] if v.size > 1 else v
        return float(np.mean(rows))
    return float(step_values(t, v, np.array([float(at)]))[0])


def band_grid(t0: float, t1: float) -> np.ndarray:
    """The common time grid a band is sampled on: :data:`GRID_POINTS` times from t0 to t1 (the
    plots' grid when the window is the whole flight)."""
    return np.linspace(float(t0), float(t1), GRID_POINTS)


def band_matrix(trials: list[TrialData], metric: str, t0: float, t1: float) -> np.ndarray:
    """Every trial's step curve on :func:`band_grid` (one row a trial)."""
    grid = band_grid(t0, t1)
    if not trials:
        return np.zeros((0, grid.size))
    return np.array([step_values(tr.curve["t_s"], tr.curve[metric], grid) for tr in trials])


def band_std(trials: list[TrialData], metric: str, t0: float, t1: float) -> float:
    """The thesis's "average standard deviation" of a set of flights: the across-trial (seed)
    standard deviation (ddof 1) of ``metric`` at each time of a common grid over [t0, t1]
    (:func:`band_grid`, each curve held as a step function), averaged over the grid — the mean
    half-width of the plot's ±1 std band over that window. NaN with fewer than two trials.

    This is not the spread of the trials' time averages (``lower_std`` with ``at: auc``): a
    band can be wide at every time while the trials' averages agree, and the reverse."""
    if len(trials) < 2:
        return float("nan")
    return float(np.mean(np.std(band_matrix(trials, metric, t0, t1), axis=0, ddof=1)))


def band_std_permutation(ya: np.ndarray, yb: np.ndarray, permutations: int = 9999,
                         seed: int = 0) -> tuple[float, float, int]:
    """One-sided permutation test that the band std of the trials ``ya`` (rows: trials, columns:
    grid times) is lower than that of ``yb``: the statistic is band_std(A) − band_std(B); the
    two groups' trials are pooled and relabelled at random (``permutations`` times, with
    ``numpy.random.default_rng(seed)``; group sizes kept), and p = (k + 1) / (N + 1) with k the
    relabellings whose statistic is at most the observed one. Returns (statistic, p, k)."""
    na, nb = len(ya), len(yb)
    y = np.vstack([ya, yb]).astype(float)
    y = y - y.mean(axis=0)  # centred: the sums of squares below lose nothing to cancellation
    y2 = y * y
    tot1, tot2 = y.sum(axis=0), y2.sum(axis=0)
    n = na + nb

    def stat(mask: np.ndarray) -> np.ndarray:  # mask: (batch, n) 0/1, ones for group A
        s1, s2 = mask @ y, mask @ y2
        va = np.maximum(s2 - s1 * s1 / na, 0.0) / (na - 1)
        r1, r2 = tot1 - s1, tot2 - s2
        vb = np.maximum(r2 - r1 * r1 / nb, 0.0) / (nb - 1)
        return np.sqrt(va).mean(axis=1) - np.sqrt(vb).mean(axis=1)

    ident = np.zeros((1, n))
    ident[0, :na] = 1.0
    observed = float(stat(ident)[0])
    tol = 1e-9 * max(float(np.abs(y).max(initial=0.0)), 1e-300)  # ties (e.g. the identity relabelling)
    rng = np.random.default_rng(seed)
    k, done, batch = 0, 0, 1000
    base = np.arange(n)
    while done < permutations:
        m = min(batch, permutations - done)
        idx = rng.permuted(np.tile(base, (m, 1)), axis=1)[:, :na]
        mask = np.zeros((m, n))
        np.put_along_axis(mask, idx, 1.0, axis=1)
        k += int(np.count_nonzero(stat(mask) <= observed + tol))
        done += m
    return observed, (k + 1) / (permutations + 1), k


def time_all_found(tr: TrialData) -> float | None:
    found, total = tr.curve["targets_found"], tr.curve["targets_total"]
    ok = np.nonzero((total > 0) & (found >= total))[0]
    return float(tr.curve["t_s"][ok[0]]) if ok.size else None


# --------------------------------------------------------------------------- claims


@dataclass
class ClaimResult:
    claim: Claim
    subject: tuple[str, str]
    other: tuple[str, str] | None  # None: a claim about the subject alone (equals, below, ...)
    metric: str
    status: str            # "supported", "not supported", "cannot test"
    test: str
    p: float | None
    statistic: float | None
    n: tuple[int, ...]     # trials (A, B); (A,) for a claim about A alone
    detail: str
    window: tuple[float, float] | None = None  # the window [t0, t1] s the values average over, if any
    values: dict[str, float] = field(default_factory=dict)  # the numbers a document may quote

    @property
    def supported(self) -> bool:
        return self.status == "supported"

    def _at_words(self) -> str:
        c = self.claim
        at = c.at_or_default
        if at == "final":
            return "at the end"
        if at == "auc":
            return "time-averaged over the flight"
        if at == "max":
            return "at its maximum over the flight"
        if at == "min":
            return "at its minimum over the flight"
        if at == "mean":
            return "averaged over the decisions"
        if at == "final_half" and self.window is not None:
            return f"time-averaged over the final half [{self.window[0]:g}, {self.window[1]:g}] s"
        if isinstance(at, Window):
            return f"time-averaged over [{at.t0:g}, {at.t1:g}] s"
        return f"at t = {float(at):g} s"

    def line(self, multi_scenario: bool, thesis: bool = True) -> str:
        """The claim, its verdict and its test in one sentence; its ``text`` is quoted as
        the thesis's words only when the experiment reproduces the thesis (``thesis``)."""
        c = self.claim
        if self.other is None:
            sa, sb = ("/".join(self.subject) if "/" in c.subject else self.subject[1]), ""
            where = f" on {self.subject[0]}" if multi_scenario and "/" not in c.subject else ""
        elif self.subject[0] == self.other[0]:
            sa, sb = self.subject[1], self.other[1]
            where = f" on {self.subject[0]}" if multi_scenario else ""
        else:
            sa, sb = "/".join(self.subject), "/".join(self.other)
            where = ""
        at = self._at_words()
        m = self.metric
        kind = c.kind
        if kind == "better":
            lower = (c.direction or ("lower" if lower_is_better(m) else "higher")) == "lower"
            what = f"{sa} has {'lower' if lower else 'higher'} {m} than {sb} {at}{where}"
        elif kind == "faster":
            what = f"{sa} reaches {sb}'s final {m} in less than {c.ratio:g} of {sb}'s flight time{where}"
        elif kind == "lower_std":
            what = f"{sa} spreads less in {m} than {sb} {at}{where}"
        elif kind == "lower_band_std":
            over = at.replace("time-averaged ", "")
            what = f"{sa} has a lower average standard deviation of {m} than {sb} {over}{where}"
        elif kind == "equivalent":
            what = f"{sa} and {sb} have the same {m} within ±{c.margin:g} {at}{where}"
        elif kind == "equals":
            tol = f" (± {c.tolerance:g})" if c.tolerance else ""
            what = f"{sa} has {m} = {c.value:g}{tol} {at} in every trial{where}"
        elif kind in ("below", "above"):
            what = f"{sa} has {m} {kind} {c.threshold:g} {at} in every trial{where}"
        else:
            what = f"{sa}'s {m} {'de' if kind == 'decreasing' else 'in'}creases over the flight in every trial{where}"
        words = (f" (thesis: \"{c.text}\")" if thesis else f" (\"{c.text}\")") if c.text else ""
        if self.p is not None and self.statistic is not None:
            sym = {"better": "U", "faster": "W", "decreasing": "W", "increasing": "W",
                   "lower_band_std": "Δ"}.get(kind, "t")
            stats = f"{self.test}, {sym} = {self.statistic:.4g}, p = {self.p:.3g}, "
        else:
            stats = f"{self.test}, "
        if kind == "faster":
            n = f"n = {self.n[0]} paired seeds"
        elif self.other is None:
            n = f"n = {self.n[0]} trials"
        else:
            n = f"n = {self.n[0]} vs {self.n[1]}"
        return (f"**{self.status.upper()}** — {what}{words}: {stats}{n}"
                f"{'; ' + self.detail if self.detail else ''}")


def _resolve_groups(res: Results, claim: Claim) -> list[tuple[tuple[str, str], tuple[str, str] | None]]:
    """The (A, B) groups a claim compares, per scenario; (A, None) for a claim about A alone."""
    labels = [claim.scenario] if claim.scenario else [s.key for s in res.experiment.scenarios]
    pairs: list[tuple[tuple[str, str], tuple[str, str] | None]] = []

    def group(ref: str, scen: str) -> tuple[str, str]:
        if "/" in ref:
            s, _, a = ref.partition("/")
            return s, a
        return scen, ref

    explicit = "/" in claim.subject and all("/" in t for t in claim.than)
    for scen in labels[:1] if explicit else labels:
        if not claim.than:
            pairs.append((group(claim.subject, scen), None))
        for other in claim.than:
            pairs.append((group(claim.subject, scen), group(other, scen)))
    return pairs


#: up to this many relabellings, a Mann–Whitney test with ties enumerates them all
_EXACT_PERMUTATIONS = 100_000


def _test(claim: Claim, metric: str, a: np.ndarray, b: np.ndarray) -> tuple[str, float | None, float | None, str]:
    """``better`` (one-sided Mann–Whitney U) and ``lower_std`` (one-sided Brown–Forsythe) on the
    per-trial values ``a``, ``b``. ``lower_std`` compares the spread of one number per trial
    (with ``at: auc`` the trials' time averages); the thesis's "average standard deviation"
    is the across-seed std at each time averaged over time, which is ``lower_band_std``
    (:func:`band_std`, :func:`band_std_permutation`)."""
    from scipy import stats

    if claim.kind == "better":
        lower = (claim.direction or ("lower" if lower_is_better(metric) else "higher")) == "lower"
        test = "one-sided Mann–Whitney U"
        if len(a) < 1 or len(b) < 1:
            return test, None, None, "no trials"
        if len(a) < 2 or len(b) < 2:  # scipy's exact tie-aware test refuses one observation a side
            return test, None, None, f"not testable (n = {len(a)} vs {len(b)}): needs at least 2 trials a side"
        alt = "less" if lower else "greater"
        arrangements = math.comb(len(a) + len(b), len(a))
        if np.unique(np.concatenate([a, b])).size < len(a) + len(b) and arrangements <= _EXACT_PERMUTATIONS:
            # ties: scipy's "auto" falls back to the normal approximation, whose p can go below
            # what so few trials allow; enumerate every relabelling instead (tie-aware, exact)
            r = stats.mannwhitneyu(a, b, alternative=alt,
                                   method=stats.PermutationMethod(n_resamples=_EXACT_PERMUTATIONS))
        else:
            r = stats.mannwhitneyu(a, b, alternative=alt, method="auto")
        detail = f"median {np.median(a):.4g} vs {np.median(b):.4g}, mean {a.mean():.4g} vs {b.mean():.4g}"
        floor = 1.0 / arrangements  # the exact test's smallest p (complete separation)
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


def _test_equivalent(claim: Claim, a: np.ndarray, b: np.ndarray) -> tuple[str, float | None, float | None, str, dict]:
    """TOST: H0 |mean_a − mean_b| ≥ m against |·| < m, as two one-sided Welch t-tests
    (mean_a − mean_b > −m and < +m); p is the larger of the two, t the binding side's."""
    from scipy import stats

    m = float(claim.margin)
    test = f"TOST (two one-sided Welch t-tests, margin ±{m:g})"
    if len(a) < 2 or len(b) < 2:
        return test, None, None, "needs at least 2 trials a side", {}
    d = float(a.mean() - b.mean())
    values = {"mean_a": float(a.mean()), "mean_b": float(b.mean()), "mean_difference": d, "margin": m}
    detail = f"mean difference {d:.4g} (margin ±{m:g}), mean {a.mean():.4g} vs {b.mean():.4g}"
    if a.std() == 0 and b.std() == 0:  # no spread: the t statistics are infinite; decide on d alone
        p = 0.0 if abs(d) < m else 1.0
        return test, float("inf") if p == 0 else float("-inf"), p, detail + "; no spread in either group: " \
            "decided on the difference alone", values
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lo = stats.ttest_ind(a + m, b, equal_var=False, alternative="greater")  # mean_a − mean_b > −m
        hi = stats.ttest_ind(a - m, b, equal_var=False, alternative="less")     # mean_a − mean_b < +m
    p_lo, p_hi = float(lo.pvalue), float(hi.pvalue)
    binding = lo if p_lo >= p_hi else hi
    values.update(p_lower=p_lo, p_upper=p_hi)
    detail += f"; p of the two sides {p_lo:.3g} (> −{m:g}) and {p_hi:.3g} (< +{m:g})"
    return test, float(binding.statistic), max(p_lo, p_hi), detail, values


def _check_all(claim: Claim, vals: np.ndarray, seeds: list[int]) -> tuple[str, str, str, dict]:
    """equals / below / above: (status, test, detail, values), every trial checked."""
    kind = claim.kind
    n = len(vals)
    if kind == "equals":
        tol = float(claim.tolerance or 0.0)
        test = "per-trial check" + (f" (tolerance {tol:g})" if tol else " (exact)")
        err = np.abs(vals - float(claim.value))
        bad = ~(err <= tol)  # NaN breaks it
        worst = int(np.nanargmax(np.where(np.isfinite(err), err, np.inf))) if n else -1
    else:
        x = float(claim.threshold)
        test = "per-trial check (strict)"
        bad = ~(vals < x) if kind == "below" else ~(vals > x)
        score = np.where(np.isfinite(vals), vals, np.inf if kind == "below" else -np.inf)
        worst = (int(np.argmax(score)) if kind == "below" else int(np.argmin(score))) if n else -1
    k = int(bad.sum())
    if n == 0:
        return "cannot test", test, "no trials", {}
    values = {"breaking": k, "worst": float(vals[worst]), "worst_seed": int(seeds[worst])}
    worst_text = f"{vals[worst]:.4g} (seed {seeds[worst]})"
    if k:
        detail = f"{k} of {n} trial(s) break it (worst: {worst_text})"
    else:
        detail = f"no trial breaks it ({'largest deviation' if kind == 'equals' else 'closest'}: {worst_text})"
    nonfinite = int((~np.isfinite(vals)).sum())
    if nonfinite:
        detail += f"; {nonfinite} trial(s) have no finite value"
    return ("not supported" if k else "supported"), test, detail, values


def _test_trend(claim: Claim, initial: np.ndarray, final: np.ndarray) -> tuple[str, float | None, float | None, str, dict]:
    """decreasing / increasing: every trial's final value below (above) its value at t = 0, and a
    one-sided Wilcoxon signed-rank test of final − initial. Returns (status, stat, p, detail, values);
    the test's name is :data:`TREND_TEST`."""
    from scipy import stats

    down = claim.kind == "decreasing"
    diff = final - initial
    n = len(diff)
    if n == 0:
        return "cannot test", None, None, "no trials", {}
    ok = (diff < 0) if down else (diff > 0)
    k = int(ok.sum())
    values = {"trials_ok": k, "median_change": float(np.nanmedian(diff))}
    detail = (f"{k} of {n} trial(s) {'de' if down else 'in'}crease; median change (final − initial) "
              f"{np.nanmedian(diff):.4g}")
    every = k == n
    nonzero = int(np.count_nonzero(diff[np.isfinite(diff)]))
    stat = p = None
    if n >= 2 and nonzero >= 1 and np.all(np.isfinite(diff)):
        r = stats.wilcoxon(diff, alternative="less" if down else "greater", zero_method="wilcox")
        stat, p = float(r.statistic), float(r.pvalue)
    floor = 0.5 ** nonzero  # the exact test's smallest p (every difference of one sign)
    if p is not None and floor < claim.alpha:
        status = "supported" if every and p < claim.alpha else "not supported"
    else:
        status = "supported" if every else "not supported"
        if p is not None:
            detail += (f"; with {nonzero} trial(s) p cannot go below {floor:.3g}: decided on every trial "
                       f"{'de' if down else 'in'}creasing alone")
        else:
            detail += "; too few trials for the signed-rank test: decided on every trial alone"
    return status, stat, p, detail, values


TREND_TEST = "every trial, and one-sided Wilcoxon signed-rank of final − initial"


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
    if ratios.size < 2:
        return test, None, None, f"not testable (n = {ratios.size}): needs at least 2 paired seeds"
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


def _status(p: float | None, alpha: float) -> str:
    if p is None or not math.isfinite(p):
        return "cannot test"
    return "supported" if p < alpha else "not supported"


def _band_claim(res: Results, claim: Claim, metric: str, ga: tuple[str, str], gb: tuple[str, str]) -> ClaimResult:
    """``lower_band_std``: both groups' band std over one window (the shorter budget's, when the
    scenarios differ) and the permutation test of their difference."""
    budget = min(res.budgets.get(ga[0], 1.0), res.budgets.get(gb[0], 1.0))
    t0, t1 = window_bounds(claim.at_or_default, budget)
    ta, tb = res.trials.get(ga, []), res.trials.get(gb, [])
    ya, yb = band_matrix(ta, metric, t0, t1), band_matrix(tb, metric, t0, t1)
    test = f"one-sided permutation test over seeds ({claim.permutations} relabellings, seed {claim.seed})"
    n = (len(ta), len(tb))
    if len(ta) < 2 or len(tb) < 2:
        return ClaimResult(claim, ga, gb, metric, "cannot test", test, None, None, n,
                           "needs at least 2 trials a side", (t0, t1))
    bsa, bsb = band_std(ta, metric, t0, t1), band_std(tb, metric, t0, t1)
    values = {"band_std_a": bsa, "band_std_b": bsb}
    detail = f"band std {bsa:.4g} vs {bsb:.4g} (the across-seed std averaged over [{t0:g}, {t1:g}] s)"
    if not (np.all(np.isfinite(ya)) and np.all(np.isfinite(yb))):
        return ClaimResult(claim, ga, gb, metric, "cannot test", test, None, None, n,
                           detail + "; the curves have missing values", (t0, t1), values)
    stat, p, _ = band_std_permutation(ya, yb, claim.permutations, claim.seed)
    floor = 1.0 / math.comb(n[0] + n[1], n[0])  # fewer distinct relabellings than that many p-values
    if floor >= claim.alpha:
        detail += f"; with {n[0]} vs {n[1]} trials p cannot really go below {floor:.3g}: too few to support it"
    if claim.alpha != 0.05:
        detail += f"; alpha {claim.alpha:g}"
    status = _status(p, claim.alpha)
    if floor >= claim.alpha and status == "supported":
        status = "not supported"
    return ClaimResult(claim, ga, gb, metric, status, test, p, stat, n, detail, (t0, t1), values)


def _single_claim(res: Results, claim: Claim, metric: str, ga: tuple[str, str]) -> ClaimResult:
    """A claim about one group alone: equals / below / above / decreasing / increasing."""
    trs = res.trials.get(ga, [])
    budget = res.budgets.get(ga[0], 1.0)
    seeds = [tr.seed for tr in trs]
    if claim.kind in ("decreasing", "increasing"):
        initial = np.array([float(step_values(tr.curve["t_s"], tr.curve[metric], np.array([0.0]))[0])
                            for tr in trs])
        final = np.array([float(tr.curve[metric][-1]) for tr in trs])
        status, stat, p, detail, values = _test_trend(claim, initial, final)
        return ClaimResult(claim, ga, None, metric, status, TREND_TEST, p, stat, (len(trs),), detail, None, values)
    at = claim.at_or_default
    vals = np.array([trial_value(tr, metric, at, budget) for tr in trs], dtype=float)
    status, test, detail, values = _check_all(claim, vals, seeds)
    return ClaimResult(claim, ga, None, metric, status, test, None, None, (len(trs),), detail,
                       window_bounds(at, budget), values)


def claim_lines(res: Results) -> list[ClaimResult]:
    """Every claim of the experiment tested on ``res``: one result per compared pair (per
    scenario and agent for a claim about one agent)."""
    out = []
    for claim in res.experiment.claims:
        try:
            out.extend(_claim_results(res, claim))
        except (ValueError, ArithmeticError, IndexError) as exc:  # a claim that cannot be tested on these trials
            metric = res.experiment.metric_for(claim)
            for ga, gb in _resolve_groups(res, claim):
                n = tuple(len(res.trials.get(g, [])) for g in (ga, gb) if g is not None)
                out.append(ClaimResult(claim, ga, gb, metric, "cannot test", "–", None, None, n,
                                       f"not testable on these trials ({type(exc).__name__}: {exc})"))
    return out


def _claim_results(res: Results, claim: Claim) -> list[ClaimResult]:
    """One claim tested on ``res`` (see :func:`claim_lines`)."""
    out = []
    metric = res.experiment.metric_for(claim)
    for ga, gb in _resolve_groups(res, claim):
        if gb is None:
            out.append(_single_claim(res, claim, metric, ga))
            continue
        if claim.kind == "lower_band_std":
            out.append(_band_claim(res, claim, metric, ga, gb))
            continue
        if claim.kind == "faster":
            lower = (claim.direction or ("lower" if lower_is_better(metric) else "higher")) == "lower"
            ratios = np.array(list(reach_ratios(res.trials.get(ga, []), res.trials.get(gb, []), metric,
                                                lower).values()))
            test, stat, p, detail = _test_faster(claim, ratios)
            mc = mean_curve_ratio(res, ga, gb, metric, lower)
            detail = f"mean-curve ratio {mc:.3g}; " + detail
            status = _status(p, claim.alpha)
            out.append(ClaimResult(claim, ga, gb, metric, status, test, p, stat, (len(ratios), len(ratios)),
                                   detail))
            continue
        at = claim.at_or_default
        vals = []
        for g in (ga, gb):
            budget = res.budgets.get(g[0], 1.0)
            vals.append(np.array([trial_value(tr, metric, at, budget) for tr in res.trials.get(g, [])]))
        a, b = vals
        a, b = a[np.isfinite(a)], b[np.isfinite(b)]
        values: dict[str, float] = {}
        if claim.kind == "equivalent":
            test, stat, p, detail, values = _test_equivalent(claim, a, b)
        else:
            test, stat, p, detail = _test(claim, metric, a, b)
        status = _status(p, claim.alpha)
        if status == "cannot test":
            p = None
        if p is not None and claim.alpha != 0.05:
            detail += f"; alpha {claim.alpha:g}"
        window = window_bounds(at, res.budgets.get(ga[0], 1.0))
        out.append(ClaimResult(claim, ga, gb, metric, status, test, p, stat, (len(a), len(b)), detail,
                               window, values))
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
        head += [f"final {m}", f"AUC {m}", f"band std {m}"]
    head += ["all targets found at [s]", "found all", "plan s / decision"]
    teams = any(n > 1 for _, _, n in exp.teams())
    if teams:
        head += ["UAVs", "closest UAVs [m]"]
    # actions outside the action space (the env clipped them): a column only where any was
    clipping = any(int(tr.meta.get("clipped_actions") or 0) for trs in res.trials.values() for tr in trs)
    if clipping:
        head += ["clipped actions"]
    sizes = {label: n for label, _, n in exp.teams()}
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    rows = []
    priors = _prior_values(res)
    flagged = False
    for g in res.groups():
        trs = res.trials[g]
        budget = res.budgets[g[0]]
        if g[1] == exp.agent_labels()[0]:  # the scenario's "prior" row first: the map of not flying at all
            lines.append(_prior_row(res, g[0], priors, multi, len(head)))
        cells = ([g[0]] if multi else []) + [g[1], f"{len(trs)}/{n_seeds}"]
        row: dict[str, Any] = {"scenario": g[0], "agent": g[1], "trials": len(trs), "expected": n_seeds}
        for m in exp.metrics:
            final = [tr.curve[m][-1] for tr in trs]
            auc = [step_integral(tr.curve["t_s"], tr.curve[m], budget) for tr in trs]
            bs = band_std(trs, m, 0.0, budget)
            prior = priors.get((g[0], m))
            worse = _no_better(final, prior, m)
            flagged |= worse
            cells += [_pm(final) + (" ⚠" if worse else ""), _pm(auc), f"{bs:.4g}" if math.isfinite(bs) else "–"]
            row[f"prior_{m}"] = prior
            row[f"no_better_than_prior_{m}"] = worse
            row[f"final_{m}"] = final
            row[f"auc_{m}"] = auc
            row[f"band_std_{m}"] = bs if math.isfinite(bs) else None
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
        clipped = [int(tr.meta.get("clipped_actions") or 0) for tr in trs]
        row["clipped_actions"] = clipped
        if clipping:
            cells.append(f"{sum(clipped)} in {sum(c > 0 for c in clipped)}/{len(trs)} trials")
        rows.append(row)
        lines.append("| " + " | ".join(cells) + " |")
    if flagged:
        lines += ["", "⚠ the agent's mean final value is no better than the prior's, the map of not flying at all "
                  "(the *prior* row: each trial's first decision, before any look; where people walk, the "
                  "prior map against the truth at the end of the budget, its AUC over the walk)."]
    return "\n".join(lines), rows


def walking_priors(res: Results) -> dict[str, dict[int, tuple[np.ndarray, dict[str, np.ndarray]]]]:
    """Where people walk (``target_motion``), the map of not flying changes with time: the
    prior against the truth at each time. Per such scenario and seed: a time grid (every step
    of the walk to the budget) and each metric of the prior map on it, from the trial's own
    instance (the env reset with the trial's seed, as the harness flies it). Computed once
    per :class:`Results`; static scenarios are absent (their prior is the curve's first row)."""
    if res._walk_priors is not None:
        return res._walk_priors
    from ipp_gym.config import ScenarioConfig
    from ipp_gym.envs import SearchEnv

    out: dict = {}
    for s in res.experiment.scenarios:
        raw = res.scenario_configs.get(s.key)
        if not raw or not raw.get("target_motion"):
            continue
        cfg = ScenarioConfig.model_validate(raw)
        seeds = sorted({tr.seed for (scen, _), group in res.trials.items() if scen == s.key for tr in group})
        budget = res.budgets.get(s.key, cfg.flight.budget_s)
        grid = np.arange(0.0, budget + 1e-9, cfg.target_motion.step_s)
        per_seed = {}
        env = SearchEnv(cfg)
        for seed in seeds:
            env.reset(seed=seed)
            inst = env.instance
            prior = inst.new_belief()
            rows = [inst.metrics(prior, float(t)) for t in grid]
            per_seed[seed] = (grid, {m: np.array([r[m] for r in rows], dtype=float)
                                     for m in res.experiment.metrics if m in rows[0]})
        env.close()
        out[s.key] = per_seed
    res._walk_priors = out
    return out


def _walking_prior_at(res: Results, scenario: str, seed: int, metric: str, t_s: float) -> float | None:
    """The prior map's ``metric`` at time ``t_s`` of seed ``seed``'s walk (None: static)."""
    hit = walking_priors(res).get(scenario, {}).get(seed)
    if hit is None or metric not in hit[1]:
        return None
    grid, values = hit
    return float(values[metric][max(int(np.searchsorted(grid, t_s, side="right")) - 1, 0)])


def _prior_values(res: Results) -> dict[tuple[str, str], float]:
    """Per (scenario, metric): the mean over every complete trial of the scenario of the
    metric before any look (the curve's first row): what an agent that never flies ends at.
    Where people walk, the prior map against the truth at the end of the budget
    (:func:`walking_priors`)."""
    out = {}
    walking = walking_priors(res)
    for s in res.experiment.scenarios:
        if s.key in walking:
            budget = res.budgets[s.key]
            for m in res.experiment.metrics:
                vals = [_walking_prior_at(res, s.key, seed, m, budget) for seed in walking[s.key]]
                vals = [v for v in vals if v is not None]
                if vals:
                    out[(s.key, m)] = float(np.mean(vals))
            continue
        trs = [tr for (scen, _), group in res.trials.items() if scen == s.key for tr in group]
        for m in res.experiment.metrics:
            vals = np.array([tr.curve[m][0] for tr in trs if m in tr.curve and len(tr.curve[m])], dtype=float)
            vals = vals[np.isfinite(vals)]
            if vals.size:
                out[(s.key, m)] = float(vals.mean())
    return out


def _no_better(final: list, prior: float | None, metric: str) -> bool:
    """Whether the mean of ``final`` is no better than ``prior`` on ``metric`` (by its direction)."""
    v = np.asarray(final, dtype=float)
    v = v[np.isfinite(v)]
    if prior is None or v.size == 0:
        return False
    return bool(v.mean() >= prior) if lower_is_better(metric) else bool(v.mean() <= prior)


def _prior_row(res: Results, scenario: str, priors: dict, multi: bool, width: int) -> str:
    """The table's *prior* row of ``scenario``: each metric's value before any look, its AUC
    over the budget (held constant), the rest blank."""
    budget = res.budgets.get(scenario, 1.0)
    cells = ([scenario] if multi else []) + ["*prior* (no flight)", "–"]
    walking = walking_priors(res).get(scenario)
    for m in res.experiment.metrics:
        p = priors.get((scenario, m))
        if p is not None and walking:  # people walk: the prior's area under its own curve
            auc = float(np.mean([step_integral(g, v[m], budget) for g, v in walking.values() if m in v]))
        else:
            auc = None if p is None else p * budget
        cells += ([f"{p:.4g}", f"{auc:.4g}", "–"] if p is not None else ["–", "–", "–"])
    cells += ["–"] * (width - len(cells))
    return "| " + " | ".join(cells) + " |"


#: the per-trial columns of :func:`tidy_rows`, before the curve's own
TIDY_TRIAL_COLUMNS = ("experiment", "scenario", "agent", "seed", "n_uavs", "terminated", "truncated",
                      "clipped_actions", "episode_return")


def tidy_rows(res: Results) -> tuple[list[str], list[dict]]:
    """One row per complete trial and decision (its curve's rows: ``step``, ``t_s``, every
    metric, ``collisions``, ``plan_s``, ``reward``, ...), each with the trial's
    :data:`TIDY_TRIAL_COLUMNS`: the long ("tidy") table a pandas user filters and groups."""
    curve_cols: list[str] = []
    for trs in res.trials.values():
        for tr in trs:
            curve_cols += [k for k in tr.curve if k not in curve_cols]
    cols = list(TIDY_TRIAL_COLUMNS) + curve_cols
    rows = []
    for (scen, agent), trs in res.trials.items():
        for tr in trs:
            head = {"experiment": res.experiment.name, "scenario": scen, "agent": agent, "seed": tr.seed,
                    "n_uavs": int(tr.meta.get("n_uavs", 1)), "terminated": bool(tr.meta.get("terminated")),
                    "truncated": bool(tr.meta.get("truncated")),
                    "clipped_actions": int(tr.meta.get("clipped_actions") or 0),
                    "episode_return": tr.meta.get("episode_return")}
            n = len(next(iter(tr.curve.values()))) if tr.curve else 0
            for i in range(n):
                row = dict(head)
                for k in curve_cols:
                    v = tr.curve.get(k)
                    row[k] = None if v is None or i >= len(v) or not math.isfinite(float(v[i])) else float(v[i])
                if row.get("step") is not None:
                    row["step"] = int(row["step"])
                rows.append(row)
    return cols, rows


def write_tidy_table(res: Results, out_dir: Path) -> Path:
    """:func:`tidy_rows` as ``<experiment>_trials.parquet`` when pyarrow is installed (the
    ``tables`` extra), else ``<experiment>_trials.csv``; read either with pandas
    (``pd.read_parquet`` / ``pd.read_csv``)."""
    cols, rows = tidy_rows(res)
    stem = out_dir / f"{res.experiment.name}_trials"
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pa = None
    if pa is not None:
        table = pa.table({c: [r.get(c) for r in rows] for c in cols})
        tmp = stem.with_suffix(f".parquet.{os.getpid()}.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, stem.with_suffix(".parquet"))
        with contextlib.suppress(FileNotFoundError):
            stem.with_suffix(".csv").unlink()  # not two tables that could disagree
        return stem.with_suffix(".parquet")
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    atomic_write(stem.with_suffix(".csv"), buf.getvalue().encode())
    with contextlib.suppress(FileNotFoundError):
        stem.with_suffix(".parquet").unlink()  # a stale Parquet would disagree with the CSV
    return stem.with_suffix(".csv")


def save_plot(fig, path_stem: Path) -> list[Path]:
    """Write ``fig`` as ``<path_stem>.png`` and ``.svg`` (each through a temporary file and
    ``os.replace``), close it, and return the two paths."""
    import matplotlib.pyplot as plt

    out = []
    for ext in (".png", ".svg"):
        p = Path(path_stem).with_suffix(ext)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.tmp{ext}")
        fig.savefig(tmp)
        os.replace(tmp, p)
        out.append(p)
    plt.close(fig)
    return out


def _label(g: tuple[str, str], exp: ExperimentConfig) -> str:
    if len(exp.scenarios) == 1:
        return g[1]
    if len(exp.agent_labels()) == 1:
        return g[0]
    return f"{g[0]} / {g[1]}"


def plot_metric(res: Results, metric: str, path_stem: Path) -> list[Path]:
    """One metric's mean ± std curves as PNG and SVG. A team experiment over several scenarios,
    or one whose single panel would hold more than 8 curves, gets one panel per scenario
    (colour: the agent, line style: the team size, each panel to its scenario's budget); any
    other experiment one panel with every (scenario, agent)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    exp = res.experiment
    teams = {label: (a.name, n) for label, a, n in exp.teams()}
    sizes = sorted({n for _, n in teams.values()})
    styles = ["-", "--", ":", "-."]
    scen = [s.key for s in exp.scenarios]
    per_panel = len(res.groups()) // max(len(scen), 1)
    # a panel per scenario for teams, and wherever one panel would hold more than 8 curves
    crowded = len(res.groups()) > 8
    panels = scen if ((len(sizes) > 1 or sizes != [1]) or crowded) and len(scen) > 1 else [None]
    ncol = len(sizes) if len(sizes) > 1 else min(per_panel, 5)
    rows = math.ceil(per_panel / max(ncol, 1))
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
        ax.set_xlabel("Run time (s)" if getattr(exp, "time_axis", "flight") == "run" else "Flight time (s)")
        if pi == 0:
            ax.set_ylabel(METRICS.get(metric).label if metric in METRICS else metric)
        title = exp.name + (f" — thesis {exp.thesis}" if exp.thesis else "")
        ax.set_title(title if panel is None else panel, fontsize=10)  # panels: the experiment is the figure's title
        ax.set_xlim(0, end)
        ax.grid(alpha=0.3)
        if panel is None:
            ax.legend(fontsize=8, frameon=False)
        if res.partial and pi == len(panels) - 1:
            ax.text(0.99, 0.01, f"partial: {res.complete}/{res.expected} trials", transform=ax.transAxes,
                    ha="right", va="bottom", fontsize=7, color="0.4")
    if panels != [None]:  # one legend under the panels: a column per team size (or per agent)
        fig.suptitle(exp.name + (f" — thesis {exp.thesis}" if exp.thesis else ""), fontsize=10)
        handles, labels = axes[0][0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=max(ncol, 1), fontsize=8, frameon=False)
        n = max((len(v) for v in res.trials.values()), default=0)
        fig.text(0.995, 0.005, f"n = {n} trials a line", ha="right", va="bottom", fontsize=7, color="0.4")
        fig.tight_layout(rect=(0, 0.045 * rows + 0.03, 1, 1))
    else:
        fig.tight_layout()
    return save_plot(fig, path_stem)


def _saturation_heights(res: Results) -> dict[str, float | None]:
    """Each scenario's detector saturation height (``SensorConfig.saturation_height``)."""
    from ipp_gym.config import ScenarioConfig

    meta = json.loads((res.folder / "experiment.json").read_text())
    out: dict[str, float | None] = {}
    for key, cfg in meta.get("scenarios", {}).items():
        try:
            out[key] = ScenarioConfig.model_validate(cfg, context={"base_dir": res.folder}).sensor.saturation_height
        except Exception:  # noqa: BLE001 - a scenario this build cannot read has no h_sat to report
            out[key] = None
    return out


def search_facts(res: Results) -> tuple[str, list[dict]]:
    """Per (scenario, agent): the prior's RSE, the final RSE, in how many trials the map ends
    better than the prior, the heights the shots were taken at (quartiles over every shot of
    every trial, and the share taken at or above the detector's saturation height: blind
    shots) and the people found at the end. A map that ends worse than its prior, or a
    planner whose shots are blind, is a result to explain, not to publish."""
    multi = len(res.experiment.scenarios) > 1
    h_sat = _saturation_heights(res)
    head = (["scenario"] if multi else []) + ["agent", "prior RSE", "final RSE", "ends below the prior",
                                              "shot height q1 / median / q3 [m]", "blind shots (≥ h_sat)",
                                              "people found"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    rows = []
    for g in res.groups():
        trs = res.trials[g]
        if not trs:
            continue
        walked = [_walking_prior_at(res, g[0], tr.seed, "rse", float(tr.curve["t_s"][-1])) for tr in trs]
        prior = [float(tr.curve["rse"][0]) if w is None else w for tr, w in zip(trs, walked)]  # walking: at the end
        final = [float(tr.curve["rse"][-1]) for tr in trs]
        below = sum(f < p for f, p in zip(final, prior))
        heights = np.concatenate([np.asarray(tr.meta.get("shot_heights_m") or [], dtype=float) for tr in trs])
        hs = h_sat.get(g[0])
        found = [float(tr.curve["targets_found"][-1]) for tr in trs]
        total = int(trs[0].curve["targets_total"][-1])
        q = np.percentile(heights, [25, 50, 75]) if heights.size else None
        blind = float(np.mean(heights >= hs)) if (heights.size and hs is not None) else None
        cells = ([g[0]] if multi else []) + [
            g[1], f"{np.mean(prior):.3f}", _pm(final), f"{below}/{len(trs)}",
            " / ".join(f"{v:.1f}" for v in q) if q is not None else "–",
            (f"{100 * blind:.0f} % of {heights.size}" if blind is not None else
             (f"– ({heights.size} shots)" if heights.size else "–")),
            f"{_pm(found, 3)} of {total}"]
        lines.append("| " + " | ".join(cells) + " |")
        rows.append({"scenario": g[0], "agent": g[1], "prior_rse": float(np.mean(prior)), "final_rse": final,
                     "ends_below_prior": below, "trials": len(trs),
                     "shot_height_quartiles_m": [float(v) for v in q] if q is not None else None,
                     "shots": int(heights.size), "blind_share": blind, "h_sat_m": hs,
                     "targets_found": found, "targets_total": total})
    return "\n".join(lines), rows


def plot_shot_heights(res: Results, path_stem: Path) -> list[Path]:
    """A histogram (0.5 m bins) of the heights every agent's shots were taken at, one
    panel per scenario, the detector's saturation height marked."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    exp = res.experiment
    h_sat = _saturation_heights(res)
    scen = [s.key for s in exp.scenarios]
    data = {g: np.concatenate([np.asarray(tr.meta.get("shot_heights_m") or [], dtype=float)
                               for tr in res.trials[g]] or [np.zeros(0)]) for g in res.groups()}
    if not any(v.size for v in data.values()):
        return []
    top = max(float(v.max()) for v in data.values() if v.size)
    bins = np.arange(0.0, math.ceil(top) + 1.0, 0.5)
    cols = min(len(scen), 4)
    rows_n = math.ceil(len(scen) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(4.6 * cols, 3.2 * rows_n), dpi=110, squeeze=False, sharex=True)
    for i, sk in enumerate(scen):
        ax = axes[i // cols][i % cols]
        for j, a in enumerate(exp.agent_labels()):
            v = data[(sk, a)]
            if v.size:
                ax.hist(v, bins=bins, histtype="step", lw=1.5, color=f"C{j % 10}", density=True,
                        label=f"{a} ({v.size} shots)")
        if h_sat.get(sk) is not None:
            ax.axvline(h_sat[sk], color="0.3", ls="--", lw=1, label=f"h_sat {h_sat[sk]:g} m")
        ax.set_title(f"{exp.name}: {sk}" if len(scen) > 1 else exp.name, fontsize=9)
        ax.set_xlabel("shot height (m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False)
    for k in range(len(scen), rows_n * cols):
        axes[k // cols][k % cols].axis("off")
    fig.tight_layout()
    return save_plot(fig, path_stem)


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


def safety_table(res: Results) -> tuple[list[str], list[dict]]:
    """For audited experiments (``audit: true``): per (scenario, agent), the flights, the legs
    audited, the audit's contacts and band exits (:class:`ipp_gym.envs.audit.SafetyAudit`), the
    env's own contact count, and the closest any flight came to an obstacle, the ground or a
    wall (less the UAV radius) and to the band's edges; a total row and a verdict line. From
    each complete trial's sidecar ``audit``; empty when no trial has one."""
    groups = [(g, [tr.meta["audit"] for tr in res.trials[g] if isinstance(tr.meta.get("audit"), dict)])
              for g in res.groups()]
    groups = [(g, a) for g, a in groups if a]
    if not groups:
        return [], []
    multi = len(res.experiment.scenarios) > 1
    head = (["scenario"] if multi else []) + ["agent", "flights", "legs", "contacts (audit)", "band exits (audit)",
                                              "contacts (env)", "flights touching", "min clearance [m]",
                                              "median flight's min clearance [m]", "min band margin [m]"]
    lines = ["## Safety audit", "",
             "Every leg each agent commanded, re-checked independently of the env: the plan cut at the budget, "
             "sampled every 0.01 s against the world's signed distance (obstacles, danger zones, the ground, the "
             "walls) and the flight band. Clearance is the distance less the UAV radius (negative: a contact).", "",
             "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    rows = []
    for g, audits in groups:
        contacts = sum(int(a["contacts"]) for a in audits)
        exits = sum(int(a["band_exits"]) for a in audits)
        env_contacts = sum(int(a.get("env_contacts", 0)) for a in audits)
        touching = sum(1 for a in audits if a["contacts"] or a["band_exits"])
        clear = np.array([float(a["min_clearance_m"]) for a in audits])
        band = np.array([float(a["min_band_margin_m"]) for a in audits])
        legs = sum(int(a["legs"]) for a in audits)
        row = {"scenario": g[0], "agent": g[1], "flights": len(audits), "legs": legs, "contacts": contacts,
               "band_exits": exits, "env_contacts": env_contacts, "flights_touching": touching,
               "min_clearance_m": float(clear.min()), "median_min_clearance_m": float(np.median(clear)),
               "min_band_margin_m": float(band.min())}
        rows.append(row)
        cells = ([g[0]] if multi else []) + [g[1], str(len(audits)), str(legs), str(contacts), str(exits),
                                             str(env_contacts), str(touching), f"{clear.min():.3f}",
                                             f"{np.median(clear):.3f}", f"{band.min():.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    tot = {k: sum(r[k] for r in rows) for k in ("flights", "legs", "contacts", "band_exits", "env_contacts",
                                                "flights_touching")}
    cells = ([""] if multi else []) + ["**all**"] + [str(tot[k]) for k in ("flights", "legs", "contacts", "band_exits",
                                                                          "env_contacts", "flights_touching")] + [
        f"{min(r['min_clearance_m'] for r in rows):.3f}", "–", f"{min(r['min_band_margin_m'] for r in rows):.3f}"]
    lines.append("| " + " | ".join(cells) + " |")
    clean = tot["contacts"] == 0 and tot["band_exits"] == 0 and tot["env_contacts"] == 0
    verdict = ("**0 contacts and 0 band exits**" if clean else
               f"**{tot['contacts']} contact(s) and {tot['band_exits']} band exit(s)** (the env counted "
               f"{tot['env_contacts']})")
    lines += ["", f"{verdict} over {tot['flights']} flights ({tot['legs']} legs)"
              + (f"; {len(res.errored)} errored trial(s) are not in the table" if res.errored else "") + ".", ""]
    return lines, rows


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
    facts, fact_rows = search_facts(res)
    plots += plot_shot_heights(res, out_dir / f"{exp.name}_shot_heights")
    claims = claim_lines(res)
    multi = len(exp.scenarios) > 1
    claim_text = [c.line(multi, thesis=bool(exp.thesis)) for c in claims]
    md = [f"# {exp.name}" + (f" — thesis {exp.thesis}" if exp.thesis else ""), ""]
    if exp.description:
        md += [exp.description, ""]
    status = f"{res.complete} of {res.expected} trials complete"
    if res.partial:
        status = (f"**Partial results**: {status}; {len(res.errored)} errored, {len(res.missing)} missing"
                  + (f", {len(res.corrupt)} corrupt" if res.corrupt else "")
                  + " (the table and the tests use the complete ones).")
    md += [status, ""]
    for p in plots:
        if p.suffix == ".png":
            md += [f"![{p.stem}]({p.name})", ""]
    md += [table, ""]
    md += ["Final and AUC: mean ± one standard deviation over trials; AUC is the area under the metric's step "
           "curve from 0 to the budget (metric × seconds). Band std: the thesis's \"average standard deviation\" — the "
           "across-trial standard deviation of the metric at each time of the plot's grid, averaged over the whole "
           "flight (the mean half-width of the plotted band). \"All targets found at\": mean over the trials that "
           "found every target.", ""]
    clipped = sum(int(tr.meta.get("clipped_actions") or 0) for trs in res.trials.values() for tr in trs)
    md += [f"Actions outside the action space (the env clipped them): {clipped or 'none'}"
           + (" — see the table's last column." if clipped else "."), ""]
    md += ["## Does the flight search?", "",
           "Per agent: the prior map's RSE and the final one; in how many trials the map ends better than "
           "the prior; the heights of its shots (quartiles over every shot of every trial) and the share taken "
           "at or above the detector's saturation height, where it sees nothing; the people found at the end.",
           "", facts, ""]
    md += separation_lines(res)
    safety, safety_rows = safety_table(res)
    md += safety
    tidy = write_tidy_table(res, out_dir)
    md += [f"Every trial, decision by decision (one row each, for pandas): `{tidy.name}`.", ""]
    if claim_text:
        md += ["## Claims", ""] + [f"- {c}" for c in claim_text] + [""]
    if res.errored:
        md += ["## Errored trials", ""] + [f"- {s}/{a}/seed {seed}: {err}" for s, a, seed, err in res.errored] + [""]
    if res.corrupt:
        md += (["## Corrupt trials", "", "Left out of every table, plot and test; `ipp-gym run` re-runs them.", ""]
               + [f"- {s}/{a}/seed {seed}: {why}" for s, a, seed, why in res.corrupt] + [""])
    if res.missing:
        shown = res.missing[:20]
        md += ["## Missing trials", ""] + [f"- {s}/{a}/seed {seed}" for s, a, seed in shown]
        if len(res.missing) > len(shown):
            md.append(f"- … and {len(res.missing) - len(shown)} more")
        md.append("")
    text = "\n".join(md)
    report = out_dir / "report.md"
    atomic_write(report, text.encode())
    summary = {"experiment": exp.name, "complete": res.complete, "expected": res.expected, "tidy_table": tidy.name,
               "errored": [list(e) for e in res.errored], "missing": [list(m) for m in res.missing],
               "corrupt": [list(c) for c in res.corrupt], "rows": rows, "search_facts": fact_rows, "safety": safety_rows,
               "claims": [{"line": line, "status": c.status, "p": c.p, "test": c.test, "n": list(c.n),
                           "subject": list(c.subject), "other": list(c.other) if c.other else None,
                           "metric": c.metric, "kind": c.claim.kind,
                           "window": list(c.window) if c.window else None, "values": c.values}
                          for c, line in zip(claims, claim_text)]}
    atomic_write(out_dir / "summary.json", (json.dumps(summary, indent=1, default=float) + "\n").encode())
    return {"markdown": text, "table": table, "facts": facts, "claims": claim_text, "claim_results": claims,
            "plots": plots,
            "report": report, "partial": res.partial, "complete": res.complete, "expected": res.expected,
            "errored": res.errored, "missing": res.missing, "corrupt": res.corrupt, "tidy": tidy}
