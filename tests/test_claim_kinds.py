"""The claim kinds beyond better/lower_std/faster (docs/claims.md): windows, equivalence
(TOST), the thesis's average standard deviation (band std, permutation test), equals,
thresholds, trends, per-decision means — each on synthetic results whose verdict is known —
and their validation errors, which name the field."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from ipp_gym.configio import ConfigError
from ipp_gym.experiments.config import Claim, ExperimentConfig, Window, list_experiments, load_experiment
from ipp_gym.experiments.harness import _write_experiment, _write_trial, plan_trials
from ipp_gym.experiments.report import (GRID_POINTS, Results, TrialData, band_std, band_std_permutation,
                                        claim_lines, load_results, step_integral, summary_table, trial_value,
                                        window_bounds, window_mean, write_report)
from ipp_gym.metrics import METRICS, register_metric

S = "people_one_side"
BUDGET = 100.0


def _experiment(claims, agents=("A", "B"), trials=6, metrics=("rse",)):
    return ExperimentConfig.model_validate({
        "name": "synthetic",
        "scenarios": [{"name": "people_one_side", "label": S}],
        "agents": [{"name": a, "type": "random", "params": {}} for a in agents],
        "trials": trials,
        "budget_s": BUDGET,
        "metrics": list(metrics),
        "claims": claims,
    })


def _trial(agent, seed, t, **cols):
    curve = {"t_s": np.asarray(t, dtype=float)}
    curve.update({k: np.asarray(v, dtype=float) for k, v in cols.items()})
    return TrialData(S, agent, seed, curve, {})


def _results(exp, groups: dict[str, list[TrialData]]) -> Results:
    """In-memory results: ``groups`` maps an agent to its trials."""
    trials = {(S, a): [] for a in exp.agent_labels()}
    trials.update({(S, a): list(v) for a, v in groups.items()})
    return Results(Path("."), exp, {S: BUDGET}, trials)


def _flat(agent, values, metric="rse"):
    """One trial per value: a curve constant at that value over the whole flight."""
    return [_trial(agent, i, [0.0, 50.0], **{metric: [v, v]}) for i, v in enumerate(values)]


# --------------------------------------------------------------------------- windows and at


def test_window_values_against_a_hand_integral():
    # 6 from 0 s, 4 from 40 s, 2 from 80 s (held to the end)
    tr = _trial("A", 0, [0.0, 40.0, 80.0], rse=[6.0, 4.0, 2.0])
    # [20, 60]: 20 s at 6 + 20 s at 4 = 200 over 40 s
    assert window_mean(tr.curve["t_s"], tr.curve["rse"], 20.0, 60.0) == pytest.approx(5.0)
    assert trial_value(tr, "rse", Window(window=(20.0, 60.0)), BUDGET) == pytest.approx(5.0)
    # final half [50, 100]: 30 s at 4 + 20 s at 2 = 160 over 50 s
    assert window_bounds("final_half", BUDGET) == (50.0, 100.0)
    assert trial_value(tr, "rse", "final_half", BUDGET) == pytest.approx(3.2)
    # auc is the window [0, budget]: 240 + 160 + 40 = 440 over 100 s
    assert trial_value(tr, "rse", "auc", BUDGET) == pytest.approx(4.4)
    assert trial_value(tr, "rse", Window(window=(0.0, BUDGET)), BUDGET) == pytest.approx(
        step_integral(tr.curve["t_s"], tr.curve["rse"], BUDGET) / BUDGET)
    # past the curve's end the last value is held
    assert trial_value(tr, "rse", Window(window=(90.0, 120.0)), BUDGET) == pytest.approx(2.0)
    # a window inside one step is that step's value
    assert trial_value(tr, "rse", Window(window=(41.0, 42.0)), BUDGET) == pytest.approx(4.0)


def test_at_max_min_and_mean_over_the_decisions():
    tr = _trial("A", 0, [0.0, 10.0, 20.0, 30.0], rse=[0.0, 0.9, 1.3, 0.2])
    assert trial_value(tr, "rse", "max", BUDGET) == 1.3
    assert trial_value(tr, "rse", "min", BUDGET) == 0.0
    # the mean skips the t = 0 row, which no decision led to
    assert trial_value(tr, "rse", "mean", BUDGET) == pytest.approx((0.9 + 1.3 + 0.2) / 3)


def test_a_windowed_better_claim_says_which_window():
    exp = _experiment([{"better": "A", "than": "B", "at": {"window": [20, 60]}},
                       {"better": "A", "than": "B", "at": "final_half"}])
    # A is 0.5 (+ 0.01 per seed) until 40 s and 9 after; B is 5 (+ 0.01 per seed) throughout
    a = [_trial("A", i, [0.0, 40.0], rse=[0.5 + 0.01 * i, 9.0]) for i in range(6)]
    b = [_trial("B", i, [0.0, 40.0], rse=[5.0 + 0.01 * i, 5.0 + 0.01 * i]) for i in range(6)]
    early, late = claim_lines(_results(exp, {"A": a, "B": b}))
    # over [20, 60]: A = (20 (0.5 + 0.01 i) + 20 · 9) / 40 = 4.75 + 0.005 i, below every B
    assert early.status == "supported" and early.p == pytest.approx(1 / 924)
    assert early.window == (20.0, 60.0) and "time-averaged over [20, 60] s" in early.line(False)
    assert late.window == (50.0, 100.0) and "final half [50, 100] s" in late.line(False)
    assert late.status == "not supported"  # A is 9 over the whole final half, B 5


# --------------------------------------------------------------------------- equivalence


def _tost_p(a, b, m):
    lo = stats.ttest_ind(np.asarray(a) + m, b, equal_var=False, alternative="greater").pvalue
    hi = stats.ttest_ind(np.asarray(a) - m, b, equal_var=False, alternative="less").pvalue
    return max(lo, hi)


def test_equivalent_within_the_margin_and_not_three_margins_apart():
    rng = np.random.default_rng(0)
    base = 2.0 + 0.1 * rng.standard_normal(25)
    same = rng.permutation(base)  # the same distribution (the same values, other seeds)
    shifted = base + 3 * 0.2
    exp = _experiment([{"equivalent": "A", "to": "B", "margin": 0.2, "at": "final"},
                       {"equivalent": "A", "than": "C", "margin": 0.2, "at": "final"}],
                      agents=("A", "B", "C"), trials=25)
    res = _results(exp, {"A": _flat("A", base), "B": _flat("B", same), "C": _flat("C", shifted)})
    eq, far = claim_lines(res)
    assert eq.claim.than == ("B",)  # `to` is `than`
    assert eq.status == "supported" and eq.p == pytest.approx(_tost_p(base, same, 0.2))
    assert eq.p < 1e-10
    assert far.status == "not supported" and far.p == pytest.approx(_tost_p(base, shifted, 0.2))
    assert far.p > 0.99
    line = eq.line(False)
    assert "TOST" in line and "within ±0.2" in line and "mean difference" in line and "margin ±0.2" in line
    assert far.values["mean_difference"] == pytest.approx(-0.6)


def test_equivalent_without_spread_decides_on_the_difference():
    exp = _experiment([{"equivalent": "A", "than": "B", "margin": 0.5}])
    res = _results(exp, {"A": _flat("A", [1.0] * 6), "B": _flat("B", [1.2] * 6)})
    (c,) = claim_lines(res)
    assert c.status == "supported" and "no spread" in c.detail


# --------------------------------------------------------------------------- band std


def _banded(agent, z1, z2):
    """Trial i: 10 + z1[i] on [0, 50), 5 + z2[i] from 50 s."""
    return [_trial(agent, i, [0.0, 50.0], rse=[10.0 + u, 5.0 + w]) for i, (u, w) in enumerate(zip(z1, z2))]


def test_band_std_is_the_across_seed_std_averaged_over_the_grid():
    z1, z2 = np.array([0.0, 1.0, 3.0, 4.0]), np.array([-2.0, 0.0, 0.0, 2.0])
    trs = _banded("A", z1, z2)
    s1, s2 = z1.std(ddof=1), z2.std(ddof=1)
    # the grid over [0, 100] has 601 points: 300 before 50 s, 301 from it on
    n_before = int(np.sum(np.linspace(0, 100, GRID_POINTS) < 50))
    assert band_std(trs, "rse", 0.0, 100.0) == pytest.approx((n_before * s1 + (GRID_POINTS - n_before) * s2)
                                                             / GRID_POINTS)
    assert band_std(trs, "rse", 50.0, 100.0) == pytest.approx(s2)  # the final half
    assert band_std(trs, "rse", 0.0, 40.0) == pytest.approx(s1)
    assert np.isnan(band_std(trs[:1], "rse", 0.0, 100.0))
    # not the spread of the time averages: there the two halves' offsets partly cancel
    auc = [trial_value(tr, "rse", "auc", BUDGET) for tr in trs]
    assert np.std(auc, ddof=1) != pytest.approx(band_std(trs, "rse", 0.0, 100.0))


def test_lower_band_std_three_times_the_spread_is_supported_equal_spreads_not():
    rng = np.random.default_rng(1)
    za1, za2 = rng.standard_normal(25), rng.standard_normal(25)
    zb1, zb2 = 3 * rng.standard_normal(25), 3 * rng.standard_normal(25)
    exp = _experiment([{"lower_band_std": "A", "than": "B"},
                       {"lower_band_std": "A", "than": "C", "at": "final_half", "seed": 3},
                       {"lower_band_std": "B", "than": "A"}], agents=("A", "B", "C"), trials=25)
    res = _results(exp, {"A": _banded("A", za1, za2), "B": _banded("B", zb1, zb2),
                         "C": _banded("C", rng.permutation(za1), rng.permutation(za2))})
    wide, equal, reverse = claim_lines(res)
    assert wide.status == "supported" and wide.p < 0.05
    assert wide.p == pytest.approx(1 / 10000)  # no relabelling beats the observed split
    assert wide.window == (0.0, 100.0)
    bsa, bsb = band_std(res.trials[(S, "A")], "rse", 0, 100), band_std(res.trials[(S, "B")], "rse", 0, 100)
    assert wide.values == pytest.approx({"band_std_a": bsa, "band_std_b": bsb})
    assert wide.statistic == pytest.approx(bsa - bsb)
    line = wide.line(False)
    assert f"band std {bsa:.4g} vs {bsb:.4g}" in line and "permutation" in line and "over the flight" in line
    # the same values on other seeds: the same band, the observed difference 0, p far from alpha
    assert equal.statistic == pytest.approx(0.0, abs=1e-12)
    assert equal.status == "not supported" and equal.p > 0.3
    assert equal.window == (50.0, 100.0) and "final half [50, 100] s" in equal.line(False)
    assert reverse.status == "not supported" and reverse.p > 0.99
    # seeded: the same p again
    assert claim_lines(res)[1].p == equal.p


def test_band_permutation_p_converges_to_the_exact_enumeration():
    rng = np.random.default_rng(5)
    ya = rng.standard_normal((4, 7))
    yb = 1.5 * rng.standard_normal((4, 7))
    y = np.vstack([ya, yb])

    def stat(ia):
        ib = [i for i in range(8) if i not in ia]
        return y[list(ia)].std(axis=0, ddof=1).mean() - y[ib].std(axis=0, ddof=1).mean()

    observed = stat((0, 1, 2, 3))
    splits = [stat(ia) for ia in itertools.combinations(range(8), 4)]
    exact = np.mean(np.array(splits) <= observed + 1e-12)
    d, p, _ = band_std_permutation(ya, yb, permutations=40000, seed=0)
    assert d == pytest.approx(observed)
    assert p == pytest.approx(exact, abs=0.01)


def test_summary_table_has_the_band_std_of_every_metric():
    exp = _experiment([], metrics=("rse", "trace"))
    z = np.array([0.0, 1.0, 3.0, 4.0, 1.0, 2.0])
    trs = [_trial("A", i, [0.0, 10.0], rse=[1 + v] * 2, trace=[2 * v] * 2, targets_found=[0, 1], targets_total=[7, 7],
                  plan_s=[0.0, 0.5]) for i, v in enumerate(z)]
    table, rows = summary_table(_results(exp, {"A": trs, "B": trs}))
    assert "band std rse" in table and "band std trace" in table
    assert rows[0]["band_std_rse"] == pytest.approx(z.std(ddof=1))
    assert rows[0]["band_std_trace"] == pytest.approx(2 * z.std(ddof=1))


# --------------------------------------------------------------------------- equals, thresholds


def test_equals_zero_collisions_fails_when_one_trial_collides():
    exp = _experiment([{"equals": "A", "value": 0, "metric": "collisions", "text": "collision free paths"},
                       {"equals": "B", "value": 0, "metric": "collisions"},
                       {"equals": "B", "value": 0, "metric": "collisions", "tolerance": 1}])
    ok = _flat("A", [0] * 6, "collisions")
    bad = _flat("B", [0, 0, 1, 0, 0, 0], "collisions")
    a, b, tolerant = claim_lines(_results(exp, {"A": ok, "B": bad}))
    assert a.status == "supported" and a.p is None and a.other is None and a.n == (6,)
    assert "no trial breaks it" in a.detail and "collisions = 0 at the end in every trial" in a.line(False)
    assert 'thesis: "collision free paths"' in a.line(False) and "n = 6 trials" in a.line(False)
    assert b.status == "not supported" and "1 of 6 trial(s) break it (worst: 1 (seed 2))" in b.line(False)
    assert tolerant.status == "supported"


def test_threshold_with_at_max_is_the_curves_maximum():
    register = "max_height_m" not in METRICS
    if register:
        register_metric("max_height_m", None, "Maximum height (m)", True)
    try:
        exp = _experiment([{"below": "A", "threshold": 1.0, "metric": "max_height_m", "at": "max"},
                           {"below": "A", "threshold": 1.0, "metric": "max_height_m", "at": "final"},
                           {"above": "A", "threshold": 0.1, "metric": "max_height_m", "at": "min"},
                           {"below": "A", "threshold": 2.0, "metric": "max_height_m", "at": "max"}])
        trs = [_trial("A", i, [0.0, 10.0, 20.0], max_height_m=[0.5, 0.8 if i else 1.4, 0.6]) for i in range(6)]
        peak, final, floor, loose = claim_lines(_results(exp, {"A": trs}))
        # seed 0 peaks at 1.4 m in the middle of its flight: only `at: max` sees it
        assert peak.status == "not supported"
        assert "1 of 6 trial(s) break it (worst: 1.4 (seed 0))" in peak.line(False)
        assert "below 1 at its maximum over the flight" in peak.line(False)
        assert final.status == "supported"
        assert floor.status == "supported" and "above 0.1 at its minimum" in floor.line(False)
        assert loose.status == "supported"
        # strictly below: a trial at the threshold breaks it
        exp2 = _experiment([{"below": "A", "threshold": 0.6, "metric": "max_height_m"}])
        (eq,) = claim_lines(_results(exp2, {"A": trs}))
        assert eq.status == "not supported" and "6 of 6" in eq.detail
    finally:
        if register:
            METRICS.unregister("max_height_m")


# --------------------------------------------------------------------------- trends


def test_decreasing_every_trial_and_wilcoxon():
    exp = _experiment([{"decreasing": "A", "metric": "entropy"}, {"increasing": "A", "metric": "entropy"},
                       {"decreasing": "B", "metric": "entropy"}], metrics=("entropy",))
    down = [_trial("A", i, [0.0, 30.0, 60.0], entropy=[100.0, 80.0 - i, 50.0 - i]) for i in range(6)]
    mixed = [_trial("B", i, [0.0, 60.0], entropy=[100.0, 90.0 if i else 120.0]) for i in range(6)]
    dec, inc, one_up = claim_lines(_results(exp, {"A": down, "B": mixed}))
    assert dec.status == "supported" and dec.p == pytest.approx(1 / 64)  # every difference negative, n = 6
    assert "6 of 6 trial(s) decrease" in dec.line(False) and "Wilcoxon" in dec.line(False)
    assert "entropy decreases over the flight in every trial" in dec.line(False)
    assert inc.status == "not supported"
    assert one_up.status == "not supported" and "5 of 6" in one_up.detail


def test_decreasing_with_too_few_trials_rests_on_every_trial():
    exp = _experiment([{"decreasing": "A"}], trials=3)
    trs = [_trial("A", i, [0.0, 60.0], rse=[5.0, 1.0 + i]) for i in range(3)]
    (c,) = claim_lines(_results(exp, {"A": trs}))
    # 3 trials: the exact one-sided p is at least 1/8 > 0.05, so the all-trials criterion decides
    assert c.status == "supported" and c.p == pytest.approx(1 / 8)
    assert "p cannot go below 0.125: decided on every trial decreasing alone" in c.line(False)
    (one,) = claim_lines(_results(_experiment([{"decreasing": "A"}], trials=1), {"A": trs[:1]}))
    assert one.status == "supported" and one.p is None and "decided on every trial alone" in one.detail


# --------------------------------------------------------------------------- planning time


@pytest.fixture
def plan_metric():
    """``plan_s`` as a claimable metric (the lead registers it; until then, here)."""
    added = "plan_s" not in METRICS
    if added:
        register_metric("plan_s", None, "Planning time per decision (s)", True)
    yield "plan_s"
    if added:
        METRICS.unregister("plan_s")


def test_planning_time_claim_with_at_mean(plan_metric):
    exp = _experiment([{"better": "A", "than": "B", "metric": plan_metric, "at": "mean"}])
    # row 0 (t = 0) has no decision: plan_s 0 there, which the mean must skip
    a = [_trial("A", i, [0, 10, 20, 30], plan_s=[0.0, 0.1, 0.1 + 0.01 * i, 0.1]) for i in range(6)]
    b = [_trial("B", i, [0, 10, 20, 30], plan_s=[0.0, 0.5, 0.5 + 0.01 * i, 0.5]) for i in range(6)]
    assert trial_value(a[0], plan_metric, "mean", BUDGET) == pytest.approx(0.1)
    (c,) = claim_lines(_results(exp, {"A": a, "B": b}))
    assert c.status == "supported" and "averaged over the decisions" in c.line(False)


# --------------------------------------------------------------------------- the report, end to end


def _curve_rows(rse_values, t=(0.0, 40.0, 80.0), collisions=0):
    return [{"step": i, "t_s": ti, "rse": v, "trace": 100.0 - ti, "entropy": None, "targets_found": 3,
             "targets_total": 7, "precision": 1.0, "recall": 3 / 7, "collisions": collisions,
             "plan_s": 0.5 if i else 0.0, "reward": 0.0} for i, (ti, v) in enumerate(zip(t, rse_values))]


def test_report_with_the_new_kinds(tmp_path):
    exp = _experiment([{"equals": "A", "value": 0, "metric": "collisions"},
                       {"lower_band_std": "A", "than": "B", "permutations": 999},
                       {"equivalent": "A", "than": "B", "margin": 10, "at": "final_half"},
                       {"decreasing": "A"}], trials=6)
    folder = tmp_path / exp.name
    trials = plan_trials(exp)
    _write_experiment(folder, exp, trials)
    for t in trials:
        s = 1.0 if t.agent == "A" else 3.0
        rows = _curve_rows([6.0 + s * (t.seed % 3), 4.0 + s * (t.seed % 2), 2.0 + s * ((t.seed * 7) % 5) / 4])
        _write_trial(folder, t, {"status": "ok", "curve": rows, "steps": 2, "terminated": False, "truncated": True,
                                 "episode_return": 0.0, "plan_s_total": 1.0}, {"backend": "test"})
    rep = write_report(folder)
    md = rep["markdown"]
    assert "band std rse" in md
    res = load_results(folder)
    assert [c.status for c in claim_lines(res)][0] == "supported"
    summary = json.loads((folder / "report" / "summary.json").read_text())
    kinds = [c["kind"] for c in summary["claims"]]
    assert kinds == ["equals", "lower_band_std", "equivalent", "decreasing"]
    assert summary["claims"][0]["other"] is None
    band = summary["claims"][1]
    assert band["values"]["band_std_a"] < band["values"]["band_std_b"] and band["window"] == [0.0, 100.0]
    assert summary["claims"][2]["window"] == [50.0, 100.0]
    assert summary["rows"][0]["band_std_rse"] == pytest.approx(band["values"]["band_std_a"])
    assert "average standard deviation of rse" in md and "TOST" in md


# --------------------------------------------------------------------------- validation


BASE = "kind: experiment\nname: bad\nscenarios: [people_one_side]\nagents: [random, coverage]\ntrials: 2\n"


@pytest.mark.parametrize("claim, message", [
    ("{equivalent: random, than: coverage_10m}", r"claims\.0\.margin: an 'equivalent' claim needs 'margin'"),
    ("{equivalent: random, than: coverage_10m, margin: 0}", r"claims\.0\.margin: must be > 0"),
    ("{equivalent: random, than: coverage_10m, to: random, margin: 1}", r"claims\.0\.to: give 'than' or"),
    ("{better: random, than: coverage_10m, margin: 1}", r"claims\.0\.margin: applies to 'equivalent'"),
    ("{better: random, than: coverage_10m, at: {window: [60, 30]}}", r"claims\.0\.at: window: t0 must be < t1"),
    ("{better: random, than: coverage_10m, at: {window: [30, 30]}}", r"claims\.0\.at: window: t0 must be < t1"),
    ("{better: random, than: coverage_10m, at: {window: [-5, 30]}}", r"claims\.0\.at: window: t0 must be >= 0"),
    ("{better: random, than: coverage_10m, at: {window: [5]}}", r"claims\.0\.at: window: must be two"),
    ("{better: random, than: coverage_10m, at: {from: 5}}", r"claims\.0\.at: a window is"),
    ("{better: random, than: coverage_10m, at: halfway}", r"claims\.0\.at: unknown 'at' 'halfway'"),
    ("{better: random, equals: random, than: coverage_10m}",
     r"claims\.0: a claim needs exactly one of .*'lower_band_std'.*'increasing'.* \(got better, equals\)"),
    ("{than: coverage_10m}", r"claims\.0: a claim needs exactly one of 'better', 'lower_std' or 'faster'"),
    ("{lower_band_std: random, than: coverage_10m, at: final}",
     r"claims\.0\.at: a 'lower_band_std' claim averages the band over a window"),
    ("{lower_band_std: random}", r"claims\.0\.than: a 'lower_band_std' claim needs 'than'"),
    ("{equals: random, value: 0, than: coverage_10m}", r"claims\.0\.than: an 'equals' claim is about"),
    ("{equals: random, metric: collisions}", r"claims\.0\.value: an 'equals' claim needs 'value'"),
    ("{equals: random, value: 0, tolerance: -1}", r"claims\.0\.tolerance"),
    ("{below: random, at: max}", r"claims\.0\.threshold: a 'below' claim needs 'threshold'"),
    ("{above: random, value: 3}", r"claims\.0\.value: applies to 'equals'"),
    ("{decreasing: random, at: final}", r"claims\.0\.at: a 'decreasing' claim compares"),
    ("{increasing: nobody}", r"claims\.0\.increasing: unknown agent 'nobody'"),
    ("{lower_band_std: random, than: coverage_10m, permutations: 5}", r"claims\.0\.permutations"),
])
def test_malformed_claims_name_the_field(tmp_path, claim, message):
    path = tmp_path / "bad.yaml"
    path.write_text(BASE + f"claims: [{claim}]\n")
    with pytest.raises(ConfigError, match=message):
        load_experiment(path)


def test_new_kinds_validate_and_survive_a_round_trip(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(BASE + "claims:\n"
                    "  - {equivalent: random, to: coverage_10m, margin: 0.2, at: {window: [0, 60]}}\n"
                    "  - {lower_band_std: random, than: coverage_10m, at: final_half}\n"
                    "  - {lower_band_std: random, than: coverage_10m}\n"
                    "  - {equals: random, value: 0, metric: collisions}\n"
                    "  - {below: random, threshold: 1, at: max}\n"
                    "  - {above: random, threshold: 0, at: min}\n"
                    "  - {decreasing: random, metric: entropy}\n"
                    "  - {increasing: random, metric: targets_found}\n"
                    "  - {better: random, than: coverage_10m, at: mean}\n")
    exp = load_experiment(path)
    assert [c.kind for c in exp.claims] == ["equivalent", "lower_band_std", "lower_band_std", "equals", "below",
                                            "above", "decreasing", "increasing", "better"]
    assert exp.claims[0].at == Window(window=(0.0, 60.0)) and exp.claims[0].than == ("coverage_10m",)
    assert exp.claims[2].at is None and exp.claims[2].at_or_default == "auc"
    assert exp.claims[3].at_or_default == "final" and exp.claims[3].subject == "random"
    again = ExperimentConfig.model_validate({k: v for k, v in exp.model_dump(mode="json").items() if k != "kind"})
    assert again.claims == exp.claims
    assert exp.quick_variant().claims == exp.claims


def test_shipped_experiments_still_validate():
    for name in list_experiments():
        exp = load_experiment(name)
        assert all(isinstance(c, Claim) for c in exp.claims)
        assert exp.quick_variant().name == f"{name}_quick"
