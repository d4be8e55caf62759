"""Team experiments (issue 7): n_uavs in experiment configs, team trials in the harness, the
"faster" claim and the separation lines of the report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("pettingzoo")

from ipp_gym.experiments.config import ExperimentConfig, load_experiment  # noqa: E402
from ipp_gym.experiments.harness import COLUMNS, _write_experiment, _write_trial, plan_trials, run_trial  # noqa: E402
from ipp_gym.experiments.report import claim_lines, load_results, time_to_reach, write_report  # noqa: E402
from ipp_gym.config import ConfigError  # noqa: E402


def _exp(claims=(), n_uavs=(1, 4), trials=6, agents=("A", "B"), **extra):
    return ExperimentConfig.model_validate({
        "name": "teams", "scenarios": ["scattered_people"],
        "agents": [{"name": a, "type": "random", "params": {}} for a in agents],
        "n_uavs": list(n_uavs), "trials": trials, "budget_s": 100, "metrics": ["rse"], "claims": list(claims),
        **extra})


def test_team_labels_and_validation():
    exp = _exp()
    assert exp.agent_labels() == ["A_x1", "B_x1", "A_x4", "B_x4"]
    assert [t.agent for t in plan_trials(exp)[:4]] == exp.agent_labels()
    assert {t.n_uavs for t in plan_trials(exp)} == {1, 4}
    # single-UAV experiments keep their names (and their trials' fingerprints)
    single = _exp(n_uavs=(1,))
    assert single.agent_labels() == ["A", "B"]
    t1 = plan_trials(single)[0]
    assert t1.n_uavs == 1 and t1.fingerprint != plan_trials(exp)[2 * 2].fingerprint


@pytest.mark.parametrize("extra, message", [
    ("n_uavs: [2, 2]", r"n_uavs\.1: repeats a team size"),
    ("n_uavs: [0]", r"n_uavs\.0: a team has 1 to 16 UAVs"),
    ("n_uavs: [1, 4]\nclaims: [{faster: random_x4, than: random, ratio: 0.5}]", r"claims\.0\.than: unknown agent 'random'"),
    ("n_uavs: [1, 4]\nclaims: [{faster: random_x4, better: random_x4, than: random_x1}]",
     r"exactly one of 'better', 'lower_std' or 'faster'"),
    ("n_uavs: [1, 4]\nclaims: [{faster: random_x4, than: random_x1, ratio: 1.5}]", r"claims\.0\.ratio"),
])
def test_team_config_errors_name_the_field(tmp_path, extra, message):
    path = tmp_path / "bad.yaml"
    path.write_text("kind: experiment\nname: bad\nscenarios: [scattered_people]\nagents: [random]\ntrials: 2\n"
                    + extra + "\n")
    with pytest.raises(ConfigError, match=message):
        load_experiment(path)


def test_quick_variant_drops_claims_about_team_sizes_it_does_not_fly():
    exp = load_experiment("multi_uav")
    q = exp.quick_variant()
    assert set(q.n_uavs) < set(exp.n_uavs)
    assert all(c.subject in q.agent_labels() and all(t in q.agent_labels() for t in c.than) for c in q.claims)
    assert len(q.claims) < len(exp.claims) and q.claims  # the 4-vs-1 claim stays


def test_time_to_reach_is_the_first_time_at_or_below():
    t = np.array([0.0, 10.0, 20.0, 30.0])
    v = np.array([6.0, 5.0, 4.0, 3.0])
    assert time_to_reach(t, v, 4.0) == 20.0
    assert time_to_reach(t, v, 4.5) == 20.0
    assert time_to_reach(t, v, 2.0) == float("inf")
    assert time_to_reach(t, np.array([1.0, 2.0, 3.0, 4.0]), 3.0, lower=False) == 20.0


def _team_curve(t_reach: float, final_single: float = 4.0, budget: float = 100.0, team: bool = True):
    """A team curve that falls to ``final_single`` at ``t_reach`` (then lower); or the single
    UAV's, which reaches ``final_single`` only at the budget."""
    if team:
        pts = [(0.0, 6.0), (t_reach, final_single), (budget, final_single - 0.5)]
    else:
        pts = [(0.0, 6.0), (budget / 2, 5.0), (budget, final_single)]
    return [{"step": i, "t_s": t, "rse": v, "trace": 1.0, "entropy": None, "targets_found": 1, "targets_total": 7,
             "precision": 1.0, "recall": 0.1, "collisions": 0, "plan_s": 0.1, "reward": 0.0}
            for i, (t, v) in enumerate(pts)]


def _write_team_results(tmp_path, exp, reach: list[float], seps: list[float]):
    folder = tmp_path / exp.name
    trials = plan_trials(exp)
    _write_experiment(folder, exp, trials)
    seeds = list(exp.trial_seeds())
    for t in trials:
        i = seeds.index(t.seed)
        team = t.n_uavs > 1
        res = {"status": "ok", "curve": _team_curve(reach[i], team=team), "steps": 2, "terminated": False,
               "truncated": True, "episode_return": 0.0, "plan_s_total": 0.2}
        if team:
            res.update(n_uavs=t.n_uavs, min_separation_m=seps[i])
        _write_trial(folder, t, res, {"backend": "test"})
    return folder


def test_faster_claim_is_a_wilcoxon_test_of_the_per_seed_ratios(tmp_path):
    exp = _exp(claims=[{"faster": "A_x4", "than": "A_x1", "ratio": 0.5, "metric": "rse"},
                       {"faster": "B_x4", "than": "B_x1", "ratio": 0.2, "metric": "rse"}])
    reach = [20.0, 25.0, 30.0, 35.0, 40.0, 45.0]  # ratios 0.2 .. 0.45: all below 0.5
    folder = _write_team_results(tmp_path, exp, reach, seps=[1.5, 2.0, 1.2, 3.0, 1.1, 2.2])
    first, second = claim_lines(load_results(folder))
    ratios = np.array(reach) / 100.0
    expect = stats.wilcoxon(ratios - 0.5, alternative="less")
    assert first.status == "supported" and first.p == pytest.approx(expect.pvalue)
    assert "mean-curve ratio" in first.detail
    # against 0.2 they are not faster (all but one above, one equal and dropped)
    assert second.status == "not supported"
    assert second.p == pytest.approx(stats.wilcoxon(ratios - 0.2, alternative="less").pvalue)
    rep = write_report(folder)
    text = rep["markdown"]
    assert "## UAV separation" in text and "**kept** over 6 trials" in text and "1.100 m" in text
    assert "| UAVs | closest UAVs [m] |" in rep["table"]


def test_separation_lines_report_a_violation(tmp_path):
    exp = _exp(trials=3)
    folder = _write_team_results(tmp_path, exp, [20.0, 30.0, 40.0], seps=[1.5, 0.8, 2.0])
    text = write_report(folder)["markdown"]
    assert "**violated** in 1 trial(s)" in text and "0.800 m" in text


def test_a_team_trial_runs_in_the_harness_and_is_reproducible():
    exp = ExperimentConfig.model_validate({
        "name": "team_trial", "scenarios": ["people_one_side"], "agents": ["random", "coverage"],
        "n_uavs": [2], "trials": 1, "budget_s": 20, "metrics": ["rse"]})
    trials = plan_trials(exp)
    assert [t.agent for t in trials] == ["random_x2", "coverage_10m_x2"]
    out = run_trial(trials[0].payload())
    assert out["status"] == "ok", out.get("traceback")
    assert out["n_uavs"] == 2 and out["min_separation_m"] >= 1.0
    rows = out["curve"]
    assert rows[0]["t_s"] == 0.0 and rows[-1]["t_s"] == pytest.approx(20.0)
    assert set(COLUMNS) <= set(rows[-1]) and rows[-1]["rse"] is not None and rows[-1]["trace"] is not None
    again = run_trial(trials[0].payload())
    assert [r["rse"] for r in again["curve"]] == [r["rse"] for r in rows]


def test_team_trial_sidecar_keeps_the_separation(tmp_path):
    exp = ExperimentConfig.model_validate({
        "name": "team_side", "scenarios": ["people_one_side"], "agents": ["coverage"],
        "n_uavs": [2], "trials": 1, "budget_s": 15, "metrics": ["rse"]})
    t = plan_trials(exp)[0]
    folder = tmp_path / exp.name
    _write_experiment(folder, exp, [t])
    _write_trial(folder, t, run_trial(t.payload()), {"backend": "test"})
    meta = json.loads((folder / t.stem.with_suffix(".json")).read_text())
    assert meta["n_uavs"] == 2 and meta["min_separation_m"] >= 1.0
    assert json.loads((folder / "experiment.json").read_text())["teams"] == {"coverage_10m_x2": 2}
