"""The experiment harness: configs, `ipp-gym run` / `report` as subprocesses, kill and
resume, an erroring agent, and local processes against Ray."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ipp_gym.experiments.config import ExperimentConfig, list_experiments, load_experiment
from ipp_gym.experiments.harness import COLUMNS, plan_trials, read_curve, trial_status
from ipp_gym.config import ConfigError, validate_file

REPO = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "ipp_gym.cli"]


def _env(**extra) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    env.update(extra)
    return env


def _cli(args, cwd, timeout=180, **env):
    return subprocess.run(CLI + [str(a) for a in args], cwd=cwd, env=_env(**env), capture_output=True, text=True,
                          timeout=timeout)


def _tiny(tmp_path, name="tiny", agents=("coverage", "random"), seeds=2, budget=20, extra=""):
    ag = "\n".join(f"  - {a}" for a in agents)
    text = textwrap.dedent(f"""\
        kind: experiment
        name: {name}
        scenarios: [people_one_side]
        agents:
        {{agents}}
        trials: {seeds}
        budget_s: {budget}
        metrics: [rse, targets_found]
        """).replace("{agents}", ag) + extra
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- configs


def test_every_experiment_config_validates_and_has_a_quick_variant():
    names = list_experiments()
    for fig in ("fig6_1", "fig6_4", "fig6_5", "fig6_9", "fig6_10", "fig6_11", "fig6_12", "fig6_13", "fig6_14",
                "fig6_15"):
        assert fig in names
    for name in names:
        path = REPO / "configs" / "experiments" / f"{name}.yaml"
        assert validate_file(path) == [], name
        exp = load_experiment(name)
        quick = exp.quick_variant()
        assert quick.name == f"{name}_quick" and quick.quick is None
        assert len(quick.trial_seeds()) <= len(exp.trial_seeds())
        assert plan_trials(quick)
    fig6_11 = load_experiment("fig6_11")
    assert fig6_11.trials == 25  # "the results of 25 flights each" (thesis, Fig. 6.11)
    assert [a.name for a in fig6_11.agents] == ["ipp", "coverage_10m", "random"]
    assert fig6_11.scenario_config(0).flight.budget_s == 150


def test_experiment_config_errors_name_the_field(tmp_path):
    folder = tmp_path / "experiments"  # the kind comes from the folder's name
    folder.mkdir()

    def errors(body: str) -> list[str]:
        p = folder / "bad.yaml"
        p.write_text(textwrap.dedent(body))
        return validate_file(p)

    base = "name: bad\nscenarios: [people_one_side]\ntrials: 2\n"
    errs = errors(base + "agents: [random, {config: coverage, name: c15, params: {altitud_m: 15}}]\n")
    assert errs == ["agents.1.params.altitud_m: unknown key (did you mean 'altitude_m'?)"] or \
        any(e.startswith("agents.1.params.altitud_m:") for e in errs), errs
    errs = errors(base + "agents: [random, no_such_agent]\n")
    assert len(errs) == 1 and errs[0].startswith("agents.1: unknown agent 'no_such_agent': it is not an agent config")
    assert "entry point of the group 'ipp_gym.agents'" in errs[0] and "'package.module:Class'" in errs[0], errs
    errs = errors(base + "agents: [random]\nmetrics: [rse, rmse]\n")
    assert errs[0].startswith("metrics.1: unknown metric 'rmse'; registered: rse, trace")
    errs = errors("name: bad\nscenarios: [{name: people_one_side, overrides: {flight.budget_s: -1}}]\n"
                  "agents: [random]\ntrials: 2\n")
    assert errs == ["scenarios.0.overrides: flight.budget_s: must be > 0 (got -1)"]
    errs = errors("name: bad\nscenarios: [nowhere]\nagents: [random]\ntrials: 2\n")
    assert errs[0].startswith("scenarios.0.name: unknown scenario 'nowhere'")
    errs = errors(base + "agents: [random]\nseeds: [1, 2, 3]\n")
    assert errs == ["seeds: lists 3 seeds for 2 trials"]
    errs = errors(base + "agents: [random, coverage]\nclaims: [{better: random, than: [coverage_10m, cov]}]\n")
    assert errs and errs[0].startswith("claims.0.than: unknown agent 'cov'")
    errs = errors(base + "agents: [random, random]\n")
    assert errs[0].startswith("agents.1.name: agent name 'random' is used twice")
    errs = errors(base + "agents: [random]\nbudget_s: 0\nquick: {trials: 0}\n")
    assert any(e.startswith("budget_s: must be > 0") for e in errs)
    assert any(e.startswith("quick.trials: must be >= 1") for e in errs)
    errs = errors(base + "agents: [random]\ntrails: 3\n")
    assert errs == ["trails: unknown key (did you mean 'trials'?)"]
    with pytest.raises(ConfigError, match="unknown experiment 'nope'"):
        load_experiment("nope")


def test_seeds_overrides_and_agent_variants():
    exp = ExperimentConfig.model_validate({
        "name": "x", "scenarios": ["people_one_side", {"name": "people_one_side", "label": "long",
                                                       "overrides": {"flight": {"budget_s": 90}}}],
        "overrides": {"flight.speed_mps": 4.0},
        "agents": ["coverage", {"config": "coverage", "name": "coverage_15m", "params": {"altitude_m": 15}}],
        "trials": 3, "seed": 10, "budget_s": 30, "quick": {"trials": 1, "budget_s": 10}})
    assert exp.trial_seeds() == (10, 11, 12)
    assert exp.scenario_config(0).flight.budget_s == 30 and exp.scenario_config(0).flight.speed_mps == 4.0
    assert exp.scenario_config(1).flight.budget_s == 90  # the scenario's own override wins
    assert [(a.name, a.params["altitude_m"]) for a in exp.agents] == [("coverage_10m", 10), ("coverage_15m", 15)]
    trials = plan_trials(exp)
    assert len(trials) == 12 and str(trials[0]) == "people_one_side/coverage_10m/seed 10"
    assert trials[0].stem == Path("people_one_side/coverage_10m/seed_0010")
    assert len({t.fingerprint for t in trials}) == 12
    q = exp.quick_variant()
    assert q.trial_seeds() == (10,) and q.scenario_config(0).flight.budget_s == 10


# --------------------------------------------------------------------------- run and report


def test_run_and_report_smoke(tmp_path):
    exp = _tiny(tmp_path, extra="claims: [{better: coverage_10m, than: random, metric: rse, at: final}]\n")
    out = _cli(["run", exp, "--results", tmp_path / "res", "--workers", "2"], cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    folder = tmp_path / "res" / "tiny"
    assert f"results: {folder}" in out.stdout
    assert "plot:" in out.stdout and "table:" in out.stdout and "| coverage_10m | 2/2 |" in out.stdout
    for agent in ("coverage_10m", "random"):
        for seed in (0, 1):
            stem = folder / "people_one_side" / agent / f"seed_{seed:04d}"
            meta = json.loads(stem.with_suffix(".json").read_text())
            assert meta["status"] == "ok" and meta["truncated"] and not meta["terminated"]
            assert meta["config"]["scenario"]["flight"]["budget_s"] == 20 and meta["config"]["agent"]["name"] == agent
            assert meta["versions"]["numpy"] and meta["wall_s"] > 0
            curve = read_curve(stem.with_suffix(".csv"))
            assert tuple(curve) == COLUMNS
            assert curve["t_s"][0] == 0.0 and curve["t_s"][-1] == pytest.approx(20.0)
            assert len(curve["t_s"]) == meta["rows"] == meta["steps"] + 1
            assert curve["targets_total"][0] == 7
    assert not list(folder.rglob("*.tmp"))
    rep = _cli(["report", folder, "--out", tmp_path / "rep"], cwd=tmp_path)
    assert rep.returncode == 0, rep.stdout + rep.stderr
    for name in ("tiny_rse.png", "tiny_rse.svg", "tiny_targets_found.png", "report.md", "summary.json"):
        assert (tmp_path / "rep" / name).stat().st_size > 100, name
    assert "4 of 4 trials complete" in rep.stdout and "Mann–Whitney" in rep.stdout
    assert "| random | 2/2 |" in rep.stdout
    bad = _cli(["report", tmp_path], cwd=tmp_path)
    assert bad.returncode == 2 and "no experiment.json" in bad.stderr


def test_kill_and_resume_skips_finished_trials(tmp_path):
    exp = _tiny(tmp_path, name="resume", seeds=6, budget=40)
    results = tmp_path / "res"
    folder = results / "resume"
    proc = subprocess.Popen(CLI + ["run", str(exp), "--results", str(results), "--workers", "1", "--no-report"],
                            cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not list(folder.rglob("seed_*.json")):
            assert proc.poll() is None, "the run ended before it could be killed"
            time.sleep(0.05)
        assert list(folder.rglob("seed_*.json")), "no result appeared"
    finally:
        os.kill(proc.pid, signal.SIGKILL)  # the harness itself: its workers die with it
        proc.wait()
        time.sleep(0.5)
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # anything left of this test's own process group
        except ProcessLookupError:
            pass
    trials = plan_trials(load_experiment(exp))
    done = [t for t in trials if trial_status(folder, t) == "complete"]
    assert 1 <= len(done) < len(trials)
    before = {}
    for t in done:
        for suffix in (".csv", ".json"):
            p = folder / t.stem.with_suffix(suffix)
            before[p] = (p.stat().st_mtime_ns, p.read_bytes())
    again = _cli(["run", exp, "--results", results, "--workers", "2", "--no-report"], cwd=tmp_path)
    assert again.returncode == 0, again.stdout + again.stderr
    log = again.stdout + again.stderr
    assert f"{len(done)} of {len(trials)} trials already complete, skipped" in again.stderr, log
    assert f"{len(trials) - len(done)} trial(s) run, {len(done)} skipped" in again.stdout, log
    for p, (mtime, data) in before.items():
        assert p.stat().st_mtime_ns == mtime and p.read_bytes() == data, p
    assert all(trial_status(folder, t) == "complete" for t in trials)
    assert not list(folder.rglob("*.tmp")), list(folder.rglob("*.tmp"))  # a killed writer's leftovers are cleaned
    # a damaged curve is not complete: the next run redoes that trial only
    victim = folder / trials[-1].stem.with_suffix(".csv")
    victim.write_text(victim.read_text()[:-20])
    third = _cli(["run", exp, "--results", results, "--workers", "1", "--no-report"], cwd=tmp_path)
    assert third.returncode == 0 and f"1 trial(s) run, {len(trials) - 1} skipped" in third.stdout, third.stdout
    assert trial_status(folder, trials[-1]) == "complete"


def test_an_erroring_agent_is_recorded_and_the_sweep_goes_on(tmp_path):
    (tmp_path / "boom_agent.py").write_text(textwrap.dedent("""\
        class Boom:
            name = "boom"

            def reset(self, context, seed=None):
                self.n = 0

            def act(self, observation, context):
                raise RuntimeError("boom in act")
        """))
    exp = _tiny(tmp_path, name="errors", agents=("random", "{name: boom, type: 'boom_agent:Boom'}"))
    out = _cli(["run", exp, "--results", tmp_path / "res", "--workers", "2"], cwd=tmp_path,
               PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "2 trial(s) failed" in out.stderr
    assert "people_one_side/boom/seed 0: RuntimeError: boom in act" in out.stderr
    folder = tmp_path / "res" / "errors"
    for seed in (0, 1):
        meta = json.loads((folder / "people_one_side" / "boom" / f"seed_{seed:04d}.json").read_text())
        assert meta["status"] == "error" and "boom in act" in meta["traceback"]
        assert not (folder / "people_one_side" / "boom" / f"seed_{seed:04d}.csv").exists()
        ok = json.loads((folder / "people_one_side" / "random" / f"seed_{seed:04d}.json").read_text())
        assert ok["status"] == "ok"
    assert "Partial results" in out.stdout and "2 errored" in out.stdout  # the report still ran


def _curves(folder: Path) -> dict:
    out = {}
    for csv in sorted(folder.rglob("seed_*.csv")):
        lines = csv.read_text().splitlines()
        drop = lines[0].split(",").index("plan_s")  # the agent's wall time: the one column not from the seed
        out[csv.relative_to(folder)] = [",".join(c for i, c in enumerate(line.split(",")) if i != drop)
                                        for line in lines]
    return out


def test_local_and_ray_give_the_same_results(tmp_path):
    pytest.importorskip("ray")
    exp = _tiny(tmp_path, name="same", seeds=2, budget=20)
    local = _cli(["run", exp, "--results", tmp_path / "local", "--workers", "2", "--no-report"], cwd=tmp_path)
    assert local.returncode == 0, local.stdout + local.stderr
    ray = _cli(["run", exp, "--results", tmp_path / "ray", "--workers", "2", "--ray", "--no-report"], cwd=tmp_path,
               timeout=300)
    assert ray.returncode == 0, ray.stdout + ray.stderr
    a, b = _curves(tmp_path / "local" / "same"), _curves(tmp_path / "ray" / "same")
    assert len(a) == 4 and a.keys() == b.keys()
    for key in a:
        assert a[key] == b[key], key
    for side in sorted((tmp_path / "local" / "same").rglob("seed_*.json")):
        ma = json.loads(side.read_text())
        mb = json.loads((tmp_path / "ray" / "same" / side.relative_to(tmp_path / "local" / "same")).read_text())
        assert ma["backend"] == "local" and mb["backend"].startswith("ray")
        for k in ("status", "fingerprint", "steps", "terminated", "truncated", "episode_return", "config"):
            assert ma[k] == mb[k], k


def test_trial_status_and_stale_temp_files(tmp_path):
    from ipp_gym.experiments.harness import _write_trial, remove_stale_temp_files

    exp = ExperimentConfig.model_validate({"name": "st", "scenarios": ["people_one_side"], "agents": ["random"],
                                           "trials": 1, "budget_s": 20})
    (trial,) = plan_trials(exp)
    assert trial_status(tmp_path, trial) == "missing"
    rows = [{"step": 0, "t_s": 0.0, "rse": 1.0}]
    _write_trial(tmp_path, trial, {"status": "ok", "curve": rows, "steps": 0, "terminated": False,
                                   "truncated": True, "episode_return": 0.0, "plan_s_total": 0.0}, {})
    assert trial_status(tmp_path, trial) == "complete"
    (changed,) = plan_trials(exp.model_copy(update={"budget_s": 30.0}))
    assert changed.stem == trial.stem and changed.fingerprint != trial.fingerprint
    assert trial_status(tmp_path, changed) == "stale"  # another budget: re-run, not skipped
    (tmp_path / trial.stem.with_suffix(".json")).unlink()
    assert trial_status(tmp_path, trial) == "partial"  # a curve without its sidecar
    folder = tmp_path / trial.stem.parent
    dead = folder / ".seed_0000.json.999999999.abcd1234.tmp"
    live = folder / f".seed_0000.csv.{os.getppid()}.abcd1234.tmp"  # a writer still running
    dead.write_text("x")
    live.write_text("x")
    assert remove_stale_temp_files(tmp_path) == 1
    assert not dead.exists() and live.exists()


def test_experiment_env_options_reach_every_trial(tmp_path):
    """An experiment's ``env`` section is the trials' env options (issue 26): the learnable
    ids' search task, flown by the harness; a bad key or value is named."""
    from ipp_gym.experiments.harness import run_trial

    path = _tiny(tmp_path, agents=("coverage",), seeds=1, budget=30,
                 extra="env: {contact: stop, reward: search, budget_end: terminated, min_leg_m: 1.0}\n")
    exp = load_experiment(path)
    (trial,) = plan_trials(exp)
    assert trial.env_options["reward"] == "search"
    plain = plan_trials(load_experiment(_tiny(tmp_path, name="plain", agents=("coverage",), seeds=1, budget=30)))[0]
    assert trial.fingerprint != plain.fingerprint  # another env is another trial
    out = run_trial(trial.payload())
    assert out["status"] == "ok", out
    assert out["terminated"] and not out["truncated"]  # budget_end: terminated reached the env
    assert out["episode_return"] == pytest.approx(sum(r["reward"] for r in out["curve"][1:]))
    for extra, msg in (("env: {observation: box}\n", "env.observation: not an env option"),
                       ("env: {reward: people}\n", "reward must be one of"),
                       ("env: {min_leg_m: 1.0}\nn_uavs: [2]\n", "env.min_leg_m: a team's env does not take")):
        with pytest.raises(ConfigError, match=msg):
            load_experiment(_tiny(tmp_path, name="bad", extra=extra))


def test_result_files_follow_the_umask(tmp_path):
    """Issue 27: result files were written 0600 whatever the umask (mkstemp's mode), so a
    shared results folder could not be read by a colleague."""
    from ipp_gym.experiments.harness import atomic_write

    old = os.umask(0o022)
    try:
        atomic_write(tmp_path / "a.json", b"{}")
        assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
        os.umask(0o077)
        atomic_write(tmp_path / "b.json", b"{}")
        assert (tmp_path / "b.json").stat().st_mode & 0o777 == 0o600
    finally:
        os.umask(old)
