"""The report: step-curve sampling, the table, and the claim tests on synthetic results
whose answers are known."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from ipp_gym.experiments.config import ExperimentConfig
from ipp_gym.experiments.harness import _write_experiment, _write_trial, plan_trials, trial_status
from ipp_gym.experiments.report import claim_lines, load_results, step_integral, step_values, write_report


def _experiment(claims, scenarios=("people_one_side",), agents=("A", "B"), trials=6, metrics=("rse",)):
    return ExperimentConfig.model_validate({
        "name": "synthetic",
        "scenarios": [{"name": "people_one_side", "label": s} for s in scenarios],
        "agents": [{"name": a, "type": "random", "params": {}} for a in agents],
        "trials": trials,
        "budget_s": 100,
        "metrics": list(metrics),
        "claims": claims,
    })


def _curve(final: float, start: float = 6.0, t_found: float | None = None):
    """A three-step curve: start at 0 s, halfway at 40 s, ``final`` from 80 s on."""
    rows = []
    for i, (t, v) in enumerate([(0.0, start), (40.0, (start + final) / 2), (80.0, final)]):
        found = 7 if t_found is not None and t >= t_found else 3
        rows.append({"step": i, "t_s": t, "rse": v, "trace": 100.0 - t, "entropy": None, "targets_found": found,
                     "targets_total": 7, "precision": 1.0, "recall": found / 7, "collisions": 0,
                     "plan_s": 0.5 if i else 0.0, "reward": 0.0})
    return rows


def _write(tmp_path, exp, finals: dict, found: dict | None = None, skip=(), error=()):
    folder = tmp_path / exp.name
    trials = plan_trials(exp)
    _write_experiment(folder, exp, trials)
    k = {}
    for t in trials:
        key = (t.scenario, t.agent)
        i = k.get(key, 0)
        k[key] = i + 1
        if (t.agent, t.seed) in skip:
            continue
        if (t.agent, t.seed) in error:
            res = {"status": "error", "error": "RuntimeError: boom", "traceback": "Traceback ...\nRuntimeError: boom"}
        else:
            tf = (found or {}).get(key, [None] * 99)[i]
            res = {"status": "ok", "curve": _curve(finals[key][i], t_found=tf), "steps": 2, "terminated": False,
                   "truncated": True, "episode_return": 0.0, "plan_s_total": 1.0}
        _write_trial(folder, t, res, {"backend": "test"})
    return folder


S = "people_one_side"


def test_step_values_hold_the_last_measurement():
    t = np.array([0.0, 10.0, 25.0])
    v = np.array([5.0, 4.0, 3.0])
    grid = np.array([0.0, 5.0, 9.999, 10.0, 24.0, 25.0, 100.0])
    assert step_values(t, v, grid).tolist() == [5.0, 5.0, 5.0, 4.0, 4.0, 3.0, 3.0]
    # 10 s at 5, 15 s at 4, then 3 held to the end (60 s): 50 + 60 + 105
    assert step_integral(t, v, 60.0) == pytest.approx(215.0)


def test_better_claim_mann_whitney_known_answer(tmp_path):
    exp = _experiment([{"better": "A", "than": "B", "metric": "rse", "at": "final"},
                       {"better": "B", "than": "A", "metric": "rse", "at": "final"}])
    a = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5]
    b = [2.0, 2.1, 2.2, 2.3, 2.4, 2.5]
    folder = _write(tmp_path, exp, {(S, "A"): a, (S, "B"): b})
    res = load_results(folder)
    first, second = claim_lines(res)
    # complete separation, 6 vs 6: U = 0 and the exact one-sided p = 1 / C(12, 6)
    assert first.status == "supported" and first.statistic == 0
    assert first.p == pytest.approx(1 / 924)
    assert first.n == (6, 6)
    assert second.status == "not supported" and second.p == pytest.approx(1.0)
    line = first.line(False)
    assert "Mann–Whitney" in line and "p = 0.00108" in line and "n = 6 vs 6" in line


def test_better_claim_with_ties_in_small_samples_uses_the_exact_permutation_p(tmp_path):
    """Ties make scipy's "auto" fall back to the normal approximation, whose p can go below
    what any arrangement of so few trials allows (2 vs 2, B tied: 0.11 < 1 / C(4, 2)); the
    report's p is the exact permutation p, tie-aware, so it never does."""
    exp = _experiment([{"better": "A", "than": "B", "metric": "rse", "at": "final"}], trials=2)
    folder = _write(tmp_path, exp, {(S, "A"): [1.0, 1.5], (S, "B"): [2.0, 2.0]})
    (c,) = claim_lines(load_results(folder))
    assert stats.mannwhitneyu([1.0, 1.5], [2.0, 2.0], alternative="less").pvalue < 1 / 6  # the fallback
    assert c.p == pytest.approx(1 / 6) and c.status == "not supported"
    # 4 vs 4 with ties on both sides: the p of enumerating all C(8, 4) = 70 relabellings
    a, b = [1.0, 1.0, 2.0, 3.0], [3.0, 4.0, 4.0, 5.0]
    exp = _experiment([{"better": "A", "than": "B", "metric": "rse", "at": "final"}], trials=4)
    folder = _write(tmp_path / "four", exp, {(S, "A"): a, (S, "B"): b})
    (c,) = claim_lines(load_results(folder))
    pooled = np.array(a + b)
    ranks = stats.rankdata(pooled)
    u_obs = ranks[:4].sum()
    import itertools
    sums = [ranks[list(ix)].sum() for ix in itertools.combinations(range(8), 4)]
    assert c.p == pytest.approx(np.mean(np.array(sums) <= u_obs + 1e-12))


def test_better_claim_respects_the_metric_direction(tmp_path):
    exp = _experiment([{"better": "A", "than": "B", "metric": "targets_found", "at": "final"}],
                      metrics=("rse", "targets_found"))
    # A finds all 7 targets at 40 s, B never: more targets found is better
    folder = _write(tmp_path, exp, {(S, "A"): [3.0] * 6, (S, "B"): [3.0] * 6},
                    found={(S, "A"): [40.0] * 6, (S, "B"): [None] * 6})
    (c,) = claim_lines(load_results(folder))
    assert c.status == "supported" and "higher targets_found" in c.line(False)


def test_spread_claim_is_one_sided_brown_forsythe(tmp_path):
    rng = np.random.default_rng(3)
    a = list(5 + 0.05 * rng.standard_normal(12))
    b = list(5 + 1.0 * rng.standard_normal(12))
    exp = _experiment([{"lower_std": "A", "than": "B", "at": "final"},
                       {"lower_std": "B", "than": "A", "at": "final"}], trials=12)
    folder = _write(tmp_path, exp, {(S, "A"): a, (S, "B"): b})
    first, second = claim_lines(load_results(folder))
    two_sided = stats.levene(a, b, center="median").pvalue
    assert first.status == "supported"
    assert first.p == pytest.approx(two_sided / 2, rel=1e-9)  # the t-test's square is Levene's W
    assert second.status == "not supported" and second.p == pytest.approx(1 - two_sided / 2, rel=1e-9)
    assert "Brown–Forsythe" in first.line(False)


def test_claims_across_scenarios_and_auc(tmp_path):
    exp = _experiment([{"better": "s1/A", "than": "s2/A", "at": "auc"}], scenarios=("s1", "s2"), agents=("A",))
    folder = _write(tmp_path, exp, {("s1", "A"): [1.0, 1.1, 1.2, 1.3, 1.4, 1.5], ("s2", "A"): [3.0] * 6})
    (c,) = claim_lines(load_results(folder))
    assert c.subject == ("s1", "A") and c.other == ("s2", "A") and c.status == "supported"
    assert "s1/A" in c.line(True) and "time-averaged" in c.line(True)


def test_report_on_partial_results_says_so(tmp_path):
    exp = _experiment([{"better": "A", "than": "B"}, {"lower_std": "A", "than": "B"}], trials=4)
    folder = _write(tmp_path, exp, {(S, "A"): [1, 2, 3, 4], (S, "B"): [5, 6, 7, 8]},
                    found={(S, "A"): [40.0, 80.0, None, None], (S, "B"): [None] * 4},
                    skip={("B", 3)}, error={("A", 0)})
    t = plan_trials(exp)[0]
    assert trial_status(folder, t) == "error"
    rep = write_report(folder)
    md = rep["markdown"]
    assert rep["partial"] and rep["complete"] == 6 and rep["expected"] == 8
    assert "Partial results" in md and "1 errored, 1 missing" in md
    assert "A/seed 0: RuntimeError: boom" in md and "B/seed 3" in md
    assert "| A | 3/4 |" in md and "| B | 3/4 |" in md
    # A: found all at 40 s and 80 s in two of its three complete trials (seeds 1, 2 -> 80 s, None)
    row_a = next(line for line in md.splitlines() if line.startswith("| A |"))
    assert "| 80 | 1/3 |" in row_a
    for p in rep["plots"]:
        assert p.is_file() and p.stat().st_size > 1000
    assert {p.suffix for p in rep["plots"]} == {".png", ".svg"}
    summary = json.loads((folder / "report" / "summary.json").read_text())
    assert summary["complete"] == 6 and len(summary["claims"]) == 2
    # 3 vs 3: the exact Mann–Whitney p cannot go below 1 / C(6, 3) = 0.05, and the report says so
    assert "p cannot go below 0.05: too few to support it" in md
    # with 3 vs 3 the spread test still runs
    assert all(c["status"] in ("supported", "not supported") for c in summary["claims"])


def test_claim_without_trials_cannot_be_tested(tmp_path):
    exp = _experiment([{"better": "A", "than": "B"}], trials=2)
    folder = _write(tmp_path, exp, {(S, "A"): [1, 2], (S, "B"): [5, 6]}, skip={("B", 0), ("B", 1)})
    (c,) = claim_lines(load_results(folder))
    assert c.status == "cannot test" and c.n == (2, 0)


def test_claims_with_one_trial_a_side_are_not_testable_and_the_report_is_written(tmp_path):
    """Issue 27: one trial a side with tied values crashed ``run`` and ``report`` inside
    scipy's permutation test (no report.md), also after a partial sweep. Now every claim kind
    says "not testable" and the report is written."""
    claims = [{"better": "A", "than": "B", "metric": "targets_found", "at": "final"},
              {"better": "A", "than": "B", "metric": "rse", "at": "auc"},
              {"faster": "A", "than": "B", "metric": "rse"},
              {"equivalent": "A", "to": "B", "metric": "rse", "margin": 1.0},
              {"lower_std": "A", "than": "B"}, {"lower_band_std": "A", "than": "B"}]
    exp = _experiment(claims, trials=1, metrics=("rse", "targets_found"))
    folder = _write(tmp_path, exp, {(S, "A"): [2.0], (S, "B"): [2.0]})  # ties everywhere
    rep = write_report(folder)
    assert (folder / "report" / "report.md").is_file()
    lines = claim_lines(load_results(folder))
    assert [c.status for c in lines] == ["cannot test"] * len(claims)
    assert "not testable (n = 1 vs 1)" in lines[0].detail and "not testable (n = 1)" in lines[2].detail
    assert rep["markdown"].count("CANNOT TEST") == len(claims)
    # the same after a partial sweep: one side has a trial, the other only an error
    exp2 = _experiment(claims[:1], trials=2, metrics=("rse", "targets_found"))
    folder2 = _write(tmp_path / "partial", exp2, {(S, "A"): [2.0, 2.0], (S, "B"): [2.0, 2.0]},
                     skip={("A", 1)}, error={("B", 0)})
    rep2 = write_report(folder2)
    assert rep2["partial"] and "not testable (n = 1 vs 1)" in rep2["markdown"]


def test_report_leaves_out_curves_that_do_not_match_their_sidecar(tmp_path):
    """Issue 27: a curve CSV cut short after the run still counted as complete and moved the
    final RSE. The report checks each curve against its sidecar's hash and row count: a cut
    or edited curve is listed as corrupt, counted in the header, and left out of every statistic."""
    exp = _experiment([{"better": "A", "than": "B"}], trials=3)
    folder = _write(tmp_path, exp, {(S, "A"): [1.0, 1.0, 1.0], (S, "B"): [5.0, 5.0, 5.0]})
    assert write_report(folder)["complete"] == 6
    cut = folder / S / "A" / "seed_0000.csv"
    cut.write_text("\n".join(cut.read_text().splitlines()[:2]) + "\n")  # header + one decision
    edited = folder / S / "B" / "seed_0001.csv"
    edited.write_text(edited.read_text().replace("5.0", "0.5"))
    rep = write_report(folder)
    assert rep["complete"] == 4 and rep["partial"]
    assert {(a, seed) for _, a, seed, _ in rep["corrupt"]} == {("A", 0), ("B", 1)}
    md = rep["markdown"]
    assert "2 corrupt" in md and "## Corrupt trials" in md and "has 1 rows, its sidecar says 3" in md
    assert "does not match its sidecar's curve_sha256" in md
    assert "| A | 2/3 |" in md and "| B | 2/3 |" in md
    summary = json.loads((folder / "report" / "summary.json").read_text())
    assert len(summary["corrupt"]) == 2 and summary["complete"] == 4


def test_every_table_has_a_prior_row_and_flags_agents_no_better_than_it(tmp_path):
    """Issue 27, point 6: a planner that lands at once scored the prior's RSE and beat the
    thesis planner, and no report said so. The table's *prior* row is each metric before any
    look; an agent whose mean final value is no better is flagged."""
    exp = _experiment([], trials=3, metrics=("rse", "targets_found"))
    folder = _write(tmp_path, exp, {(S, "A"): [3.0, 3.5, 4.0], (S, "B"): [6.0, 6.5, 6.0]},
                    found={(S, "A"): [40.0] * 3, (S, "B"): [None] * 3})
    rep = write_report(folder)
    lines = rep["table"].splitlines()
    prior = next(line for line in lines if line.startswith("| *prior* (no flight)"))
    assert prior.startswith("| *prior* (no flight) | – | 6 | 600 |")  # start 6.0, held over the 100 s budget
    row_a = next(line for line in lines if line.startswith("| A |"))
    row_b = next(line for line in lines if line.startswith("| B |"))
    assert "⚠" not in row_a and row_b.count("⚠") == 2  # B: RSE no lower than the prior, and its 3 people were there from the start
    assert "no better than the prior's" in rep["table"]
    rows = {r["agent"]: r for r in json.loads((folder / "report" / "summary.json").read_text())["rows"]}
    assert rows["B"]["no_better_than_prior_rse"] and not rows["A"]["no_better_than_prior_rse"]
    assert rows["A"]["prior_rse"] == 6.0


def test_search_facts_prior_shot_heights_and_blind_shots(tmp_path):
    """The report's "does the flight search?" table: trials ending below the prior (the
    curve's first value), shot-height quartiles over every shot, the share at or above the
    scenario detector's h_sat (20 m for the object-level detector) and people found."""
    from ipp_gym.experiments.report import search_facts

    exp = _experiment([], agents=("A", "B"), trials=4)
    folder = tmp_path / exp.name
    trials = plan_trials(exp)
    _write_experiment(folder, exp, trials)
    heights = {"A": [10.0, 10.0, 10.0, 20.0], "B": [20.0, 21.0, 25.0, 19.9]}
    finals = {"A": [5.0, 5.0, 7.0, 5.0], "B": [6.5, 6.5, 6.5, 6.5]}   # A's third trial ends above its start
    k: dict = {}
    for t in trials:
        i = k.get(t.agent, 0)
        k[t.agent] = i + 1
        res = {"status": "ok", "curve": _curve(finals[t.agent][i], start=6.0), "steps": 2, "terminated": False,
               "truncated": True, "episode_return": 0.0, "plan_s_total": 1.0, "shot_heights_m": heights[t.agent]}
        _write_trial(folder, t, res, {"backend": "test"})
    res = load_results(folder)
    table, rows = search_facts(res)
    by = {r["agent"]: r for r in rows}
    assert by["A"]["prior_rse"] == 6.0 and by["A"]["ends_below_prior"] == 3 and by["B"]["ends_below_prior"] == 0
    assert by["A"]["h_sat_m"] == 20.0
    assert by["A"]["shots"] == 16 and by["A"]["blind_share"] == pytest.approx(0.25)
    assert by["B"]["blind_share"] == pytest.approx(0.75)
    assert by["A"]["shot_height_quartiles_m"] == pytest.approx(list(np.percentile(heights["A"] * 4, [25, 50, 75])))
    assert by["A"]["targets_found"] == [3.0] * 4 and by["A"]["targets_total"] == 7
    assert "| A | 6.000 |" in table and "25 % of 16" in table
    rep = write_report(folder)
    assert "## Does the flight search?" in rep["markdown"]
    assert any(p.name == "synthetic_shot_heights.png" for p in rep["plots"])
