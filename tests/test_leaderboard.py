"""The leaderboard (issue 28): its config, the coverage height rule, the board's table, ranks
and tests recomputed from the trial files, and the command line's --agent row."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy import stats

from ipp_gym.config import ConfigError, load_scenario
from ipp_gym.experiments.leaderboard import (
    LeaderboardConfig,
    coverage_best_height,
    entry_experiments,
    load_leaderboard,
)
from ipp_gym.experiments.harness import plan_trials
from ipp_gym.experiments.report import load_results, step_integral
from ipp_gym.scenario import make_sensor

TINY = textwrap.dedent("""\
    kind: leaderboard
    name: tiny
    description: "two entries, three agents"
    agents: [lookahead, coverage_best, random]
    entries:
      - {scenario: people_one_side, label: default, trials: 3, budget_s: 12}
      - scenario: procedural_search
        label: procedural
        trials: 2
        budget_s: 12
        env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
        overrides: {flight: {control_points: 2}}
        skip: [random]
""")


def test_the_shipped_leaderboard_is_the_suite_of_the_issue():
    lb = load_leaderboard("leaderboard")
    plans = dict((e.label, exp) for e, exp in entry_experiments(lb))
    assert list(plans) == ["default", "scattered", "random_tall", "procedural", "large_field"]
    assert all(exp.trials == 25 for k, exp in plans.items() if k != "large_field") and plans["large_field"].trials == 10
    names = {k: [a.name for a in exp.agents] for k, exp in plans.items()}
    assert {"lookahead", "ipp", "ipp_bo", "coverage_best", "greedy", "random", "ppo_search"} <= set(names["default"])
    assert "ppo_search" not in names["large_field"] and "lookahead" in names["large_field"]
    quick = dict((e.label, exp) for e, exp in entry_experiments(lb, quick=True))
    assert all(exp.trials == 1 for exp in quick.values())
    assert "coverage_best" not in [a.name for a in quick["large_field"].agents]


def test_the_small_board_is_the_suite_s_small_entries_without_bo():
    """configs/experiments/leaderboard_small.yaml (the README's board) copies the suite's rows
    and entries: the same trials, so the same flights, but for ipp_bo and large_field."""
    suite = dict((e.label, exp) for e, exp in entry_experiments(load_leaderboard("leaderboard")))
    small = dict((e.label, exp) for e, exp in entry_experiments(load_leaderboard("leaderboard_small")))
    assert list(small) == [k for k in suite if k != "large_field"]
    for label, exp in small.items():
        theirs = {(t.agent, t.seed, t.fingerprint) for t in plan_trials(suite[label]) if t.agent != "ipp_bo"}
        ours = {(t.agent, t.seed, t.fingerprint) for t in plan_trials(exp)}
        assert ours == theirs, label
        assert len(ours) == 12 * 25


def test_coverage_flies_at_the_detector_s_best_sweep_height():
    cfg = load_scenario("people_one_side")
    det = make_sensor(cfg).objects
    hs = np.arange(2.5, 25.95, 0.5)
    tx = np.tan(np.deg2rad(make_sensor(cfg).camera.fov_deg[0]) / 2)
    rate = [float(det.recall(h)) / (1 + float(det.false_rate(h))) * 2 * h * tx for h in hs]
    h = coverage_best_height(cfg)
    assert h == pytest.approx(hs[int(np.argmax(rate))]) and h < det.h_sat_m
    lb = LeaderboardConfig.model_validate({"name": "x", "agents": ["coverage_best"],
                                           "entries": [{"scenario": "people_one_side", "label": "d", "trials": 1}]})
    (_, exp), = entry_experiments(lb)
    assert exp.agents[0].name == "coverage_best" and exp.agents[0].params["altitude_m"] == h


def test_a_bad_entry_or_agent_is_named_at_load(tmp_path):
    with pytest.raises(Exception, match="entries"):
        LeaderboardConfig.model_validate({"name": "x", "agents": ["no_such_agent_xyz"],
                                          "entries": [{"scenario": "people_one_side", "label": "d", "trials": 1}]})
    with pytest.raises(Exception, match="used twice"):
        LeaderboardConfig.model_validate({"name": "x", "agents": ["random"], "entries": [
            {"scenario": "people_one_side", "label": "d", "trials": 1},
            {"scenario": "people_one_side", "label": "d", "trials": 1}]})
    bad = tmp_path / "lb.yaml"
    bad.write_text("kind: leaderboard\nname: x\nagents: [random]\nentries: [{scenario: people_one_side, label: '../up', trials: 1}]\n")
    with pytest.raises(ConfigError):
        load_leaderboard(str(bad))


def test_a_bad_agent_s_message_reads_as_written(tmp_path):
    """The entry's experiment error reaches the user as its own lines (it was once printed one
    character at a time, each joined by '; ')."""
    bad = tmp_path / "lb.yaml"
    bad.write_text("kind: leaderboard\nname: x\nagents: [random, no_such_agent_xyz]\n"
                   "entries: [{scenario: people_one_side, label: d, trials: 1}]\n")
    with pytest.raises(ConfigError) as info:
        load_leaderboard(str(bad))
    text = str(info.value)
    assert "unknown agent 'no_such_agent_xyz'" in text and "entries.0" in text, text
    assert "entry 'd'" in text and "agents.1" in text, text
    assert "; ;" not in text and len(info.value.errors) == 1, text
    one = ConfigError("a single problem")
    assert one.errors == ["a single problem"]


def test_an_unknown_agent_row_is_named_once_as_a_config_error(tmp_path):
    lb = LeaderboardConfig.model_validate({"name": "x", "agents": ["random"], "entries": [
        {"scenario": "people_one_side", "label": "a", "trials": 1},
        {"scenario": "people_scattered", "label": "b", "trials": 1}]})
    with pytest.raises(ConfigError) as info:
        lb.with_agents(["greedy", "no_such_agent_xyz"])
    assert len(info.value.errors) == 1 and info.value.errors[0].startswith("--agent 'no_such_agent_xyz': unknown agent")
    assert [a for a in lb.with_agents(["greedy"]).agents] == ["random", "greedy"]


def test_the_board_s_cells_ranks_and_tests_are_the_trials(tmp_path):
    (tmp_path / "tiny.yaml").write_text(TINY)
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "run", "tiny.yaml", "--results", "res", "--workers", "2",
                          "--no-progress", "--agent", "greedy"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=900, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    root = tmp_path / "res" / "tiny"
    board = json.loads((root / "leaderboard.json").read_text())
    md = (root / "leaderboard.md").read_text()
    assert board["entries"] == ["default", "procedural"]
    assert "| greedy |" in md and "*prior* (no flight)" in md and (root / "leaderboard_ranks.png").is_file()
    auc = board["tables"]["rse_auc"]
    assert "random" not in [a for a in auc if "procedural" in auc[a]]           # skipped there
    for entry in board["entries"]:
        res = load_results(root / entry)
        budget = res.budgets[res.experiment.scenarios[0].key]
        means = {}
        for (scen, agent), trs in res.trials.items():
            vals = [step_integral(tr.curve["t_s"], tr.curve["rse"], budget) for tr in trs]
            means[agent] = np.mean(vals)
            assert auc[agent][entry]["mean"] == pytest.approx(means[agent])
        order = sorted(means, key=lambda a: means[a])
        assert [auc[a][entry]["rank"] for a in order] == list(range(1, len(order) + 1))
        a_vals = [step_integral(tr.curve["t_s"], tr.curve["rse"], budget) for tr in res.trials[(scen, "lookahead")]]
        b_vals = [step_integral(tr.curve["t_s"], tr.curve["rse"], budget) for tr in res.trials[(scen, "coverage_best")]]
        test = next(t for t in board["tests"] if t["entry"] == entry and t["metric"] == "rse_auc"
                    and t["baseline"] == "coverage_best")
        assert test["p"] == pytest.approx(stats.mannwhitneyu(a_vals, b_vals, alternative="less").pvalue)
    # scripts/rse_parts.py flies the same trials again as the harness did (--check: the same RSE AUC)
    script = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts", "rse_parts.py")
    parts = subprocess.run([sys.executable, script, "tiny.yaml", "default", "lookahead", "coverage_best",
                            "--check", "res/tiny", "--json", "parts.json"], cwd=tmp_path, capture_output=True,
                           text=True, timeout=600, env=env)
    assert parts.returncode == 0, parts.stdout + parts.stderr
    recs = json.loads((tmp_path / "parts.json").read_text())
    assert len(recs) == 6 and "| rse_auc |" in parts.stdout
    for agent in ("lookahead", "coverage_best"):
        mine = [r for r in recs if r["agent"] == agent]
        assert np.mean([r["rse_auc"] for r in mine]) == pytest.approx(auc[agent]["default"]["mean"], rel=1e-9)
        for r in mine:  # the parts bound the AUC: each alone is below it, together above (√ is subadditive)
            assert r["auc_people_perfect"] < r["rse_auc"] and r["auc_empty_perfect"] < r["rse_auc"]
            assert r["auc_people_perfect"] + r["auc_empty_perfect"] >= r["rse_auc"]
    ipp_tests = [t for t in board["tests"] if t["baseline"] == "ipp"]
    assert ipp_tests and all(t["verdict"].startswith("not testable") for t in ipp_tests)  # ipp is not on this board
    stamps = {f: f.stat().st_mtime_ns for f in root.glob("*/*/*/seed_*.json")}
    again = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "run", "tiny.yaml", "--results", "res",
                            "--no-progress", "--agent", "greedy"], cwd=tmp_path, capture_output=True, text=True,
                           timeout=600, env=env)
    assert again.returncode == 0, again.stdout + again.stderr
    assert len(stamps) == 3 * 4 + 2 * 3                                           # every trial, once
    assert {f: f.stat().st_mtime_ns for f in root.glob("*/*/*/seed_*.json")} == stamps   # resumed: nothing re-run


def test_agent_is_for_leaderboards_only(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "run", "fig6_11", "--quick", "--agent", "greedy",
                          "--results", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--agent adds a row to a leaderboard" in out.stderr


def test_a_one_waypoint_policy_flies_an_env_of_two_waypoints_as_a_straight_leg():
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.envs import SearchEnv

    env = SearchEnv("people_one_side")          # 3 control points: 2 waypoints per action
    obs, _ = env.reset(seed=0)
    agent = make_agent("ppo_search")            # trained with 1 waypoint, in the relative frame
    ctx = env.planning_context()
    agent.reset(ctx, 0)
    action = agent.act(obs, ctx)
    assert action.shape == (6,)
    wps = ctx.mapping.to_waypoints(action)
    start = ctx.position
    d1, d2 = wps[0] - start, wps[1] - start
    assert np.allclose(np.cross(d1, d2), 0, atol=1e-4) and np.allclose(d2, 2 * d1, atol=1e-4)   # evenly on one line


def test_a_field_error_does_not_hide_an_unknown_agent_or_scenario(tmp_path):
    """pydantic stops at a field error before the board-wide checks: every problem is named at once."""
    from ipp_gym.config import ConfigError

    path = tmp_path / "bad.yaml"
    path.write_text("kind: leaderboard\nname: bad\nagents: [lookahead, no_such_agent]\nentries:\n"
                    "  - {scenario: people_one_side, label: default, trials: 0}\n"
                    "  - {scenario: no_such_scenario, label: other, trials: 2}\n")
    with pytest.raises(ConfigError) as err:
        load_leaderboard(path)
    text = "\n".join(err.value.errors)
    assert "entries.0.trials: must be >= 1 (got 0)" in text
    assert "agents.1: unknown agent 'no_such_agent'" in text
    assert "entries.1.scenario: unknown scenario 'no_such_scenario'" in text
    # a board whose only problem is a field error reads as before
    path.write_text("kind: leaderboard\nname: bad\nagents: [lookahead]\nentries:\n"
                    "  - {scenario: people_one_side, label: default, trials: 0}\n")
    with pytest.raises(ConfigError) as err:
        load_leaderboard(path)
    assert err.value.errors == ["entries.0.trials: must be >= 1 (got 0)"]
