"""Benchmarking one's own planner (issue 14): the resume key covers the code that flew a
trial, every documented way of naming an agent, seeds alone, agent-by-scenario checks,
clipped actions, errored trials' partial curves, the tidy table, the CLI's working-directory
imports. (The installed-package round trip, by entry point and with a changed source, is in
scripts/wheel_check.sh, which CI runs.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ipp_gym.agents import provenance
from ipp_gym.experiments.config import ExperimentConfig
from ipp_gym.experiments.harness import plan_trials, run_experiment, trial_state

PLANNER = '''
import numpy as np


class Planner:
    """Flies to a seeded random point (a stand-in for a researcher's planner)."""

    def __init__(self, action_scale: float = 1.0, fail_at: int = -1, climb: bool = False):
        self.name = "planner"
        self.scale = float(action_scale)
        self.fail_at = int(fail_at)
        self.climb = bool(climb)  # up and down on the spot, between the band's top and middle

    def reset(self, context, seed=None):
        self.rng = np.random.default_rng(seed)
        self.k = 0

    def act(self, observation, context):
        if self.k == self.fail_at:
            raise RuntimeError("planner gave up")
        self.k += 1
        if self.climb:
            lo, hi = context.mapping.low, context.mapping.high
            z = hi[2] if self.k % 2 else 0.5 * (lo[2] + hi[2])
            point = [context.position[0], context.position[1], z]
            return context.mapping.to_action(np.array([point] * context.n_waypoints))
        return (self.scale * self.rng.uniform(-1, 1, context.mapping.low.size * context.n_waypoints)).astype(np.float32)
'''


@pytest.fixture
def own_module(tmp_path, monkeypatch):
    """A planner module ``myplanner.py`` in a folder on sys.path (what ``python -m`` finds)."""
    folder = tmp_path / "code"
    folder.mkdir()
    (folder / "myplanner.py").write_text(PLANNER)
    monkeypatch.syspath_prepend(str(folder))
    provenance.clear_cache()
    yield folder / "myplanner.py"
    provenance.clear_cache()
    sys.modules.pop("myplanner", None)


def _exp(agents, **kw) -> ExperimentConfig:
    data = {"name": "own", "scenarios": ["people_one_side_og"], "agents": agents, "seeds": [0, 1], "budget_s": 12}
    data.update(kw)
    return ExperimentConfig.model_validate(data)


def _errors(agents, **kw) -> list[str]:
    """The messages ``ipp-gym validate`` prints for this experiment ([] when it is valid)."""
    from pydantic import ValidationError

    from ipp_gym.configio import format_validation_error

    try:
        _exp(agents, **kw)
    except ValidationError as exc:
        return format_validation_error(exc, ExperimentConfig)
    return []


def _quiet(msg):
    pass


def test_a_changed_planner_source_reruns_its_trials_and_force_reruns_all(own_module, tmp_path):
    exp = _exp(["myplanner:Planner", "random"])
    first = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet)
    assert first.ran == 4 and not first.failed and not first.rerun
    again = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet)
    assert again.ran == 0 and again.skipped == 4

    side = json.loads((tmp_path / "res/own/people_one_side_og/Planner/seed_0000.json").read_text())
    planner = side["code"]["planner"]
    assert planner["class"] == "myplanner:Planner" and planner["source"] == "unpackaged"
    assert planner["distribution"] is None and planner["file"] == str(own_module.resolve())
    assert side["code"]["ipp_gym"]["version"] and side["code_key"]

    own_module.write_text(PLANNER.replace("a stand-in", "the second stand-in"))  # a new version of the planner
    provenance.clear_cache()
    trials = plan_trials(exp)
    states = {t.agent: trial_state(tmp_path / "res/own", t) for t in trials}
    assert states["Planner"][0] == "code" and "planner source changed" in states["Planner"][1]
    assert states["random"] == ("complete", "")
    changed = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet)
    assert changed.ran == 2 and changed.skipped == 2
    assert changed.rerun == {f"planner source changed ({own_module.resolve()})": 2}

    forced = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet, force=True)
    assert forced.ran == 4 and forced.rerun == {"--force": 4}


EDITING = PLANNER + '''

import pathlib


class Editing(Planner):
    """Saves an edit to its own module at its first decision (a researcher changing the
    planner while a sweep runs)."""

    def act(self, observation, context):
        path, mark = pathlib.Path(__file__), "# " + "edited"  # (the mark is not in this text itself)
        if mark not in path.read_text():
            path.write_text(path.read_text() + "\\n" + mark + "\\n")
        return super().act(observation, context)
'''


def test_a_source_edited_during_a_sweep_is_not_recorded_under_the_old_key(own_module, tmp_path):
    """The trial during which the planner's file changed, and the one after it (planned with
    the old source), are failures, not results; the next run flies both on the new source."""
    own_module.write_text(EDITING)
    provenance.clear_cache()
    exp = _exp(["myplanner:Editing"])
    first = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet)
    assert first.ran == 2 and len(first.failed) == 2
    errors = {json.loads(side.read_text())["seed"]: json.loads(side.read_text())["error"] for _, _, side in first.failed}
    assert "changed while the trial ran (the planner's source" in errors[0] and str(own_module.resolve()) in errors[0]
    assert "changed after the sweep was planned" in errors[1] and "not flown" in errors[1]
    folder = tmp_path / "res/own/people_one_side_og/Editing"
    assert not (folder / "seed_0000.csv").exists() and (folder / "seed_0000.partial.csv").exists()
    assert own_module.read_text().endswith("\n# edited\n")

    provenance.clear_cache()  # (a new command reads the sources again)
    again = run_experiment(exp, tmp_path / "res", workers=1, progress=False, log=_quiet)
    assert again.ran == 2 and not again.failed
    side = json.loads((folder / "seed_0000.json").read_text())
    assert side["status"] == "ok" and side["code"]["planner"]["source_sha256"] == provenance.source_digest(
        "myplanner", str(own_module.resolve()))


def test_code_drift_names_what_changed_on_disk(tmp_path):
    from ipp_gym.experiments.harness import code_drift, code_record

    code = code_record("random", {})
    assert code_drift(code) is None
    assert code_drift({**code, "ipp_gym": {**code["ipp_gym"], "source_sha256": "0" * 64}}) == "ipp-gym's source"
    weights = tmp_path / "weights.bin"
    weights.write_bytes(b"1")
    assert code_drift({**code, "files": {str(weights): "0" * 64}}) == f"the file {weights}"
    assert code_drift({**code, "files": {str(tmp_path / "gone.bin"): "0" * 64}}) is None  # left to the trial


def test_a_sidecar_without_a_code_key_is_rerun(tmp_path):
    exp = _exp(["random"], seeds=[0])
    run_experiment(exp, tmp_path, workers=1, progress=False, log=_quiet)
    side = tmp_path / "own/people_one_side_og/random/seed_0000.json"
    meta = json.loads(side.read_text())
    del meta["code_key"], meta["code"]  # as every result written before the key existed
    side.write_text(json.dumps(meta))
    (trial,) = plan_trials(exp)
    status, why = trial_state(tmp_path / "own", trial)
    assert status == "code" and "without a code key" in why


def test_a_checkpoint_the_agent_loads_is_part_of_the_key():
    from ipp_gym.experiments.harness import code_record

    rec = code_record("ppo", {"checkpoint": "models/ppo_people_one_side.zip"})
    (name, digest), = rec["files"].items()
    assert name.endswith("ppo_people_one_side.zip") and len(digest) == 64
    assert rec["planner"]["class"] == "ipp_gym.agents.rl:PPOAgent"
    # ipp-gym's own agent: its source is ipp-gym's
    assert rec["planner"]["source_sha256"] == rec["ipp_gym"]["source_sha256"]


def test_a_packaged_planner_is_recorded_by_distribution_and_version(tmp_path, monkeypatch):
    """A distribution on sys.path (dist-info with an entry point): the bare name resolves,
    the provenance names the distribution and its version, the hash covers its package."""
    site = tmp_path / "site"
    pkg = site / "fakeplanner"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLANNER)
    info = site / "fakeplanner-0.3.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fakeplanner\nVersion: 0.3.1\n")
    (info / "top_level.txt").write_text("fakeplanner\n")
    (info / "entry_points.txt").write_text("[ipp_gym.agents]\nfakeplanner = fakeplanner:Planner\n")
    monkeypatch.syspath_prepend(str(site))
    provenance.clear_cache()
    try:
        exp = _exp(["fakeplanner", {"config": "fakeplanner", "name": "fast", "params": {"action_scale": 0.5}}])
        assert [a.type for a in exp.agents] == ["fakeplanner", "fakeplanner"]
        assert [a.name for a in exp.agents] == ["fakeplanner", "fast"]
        rec = provenance.agent_provenance("fakeplanner")
        assert rec["distribution"] == "fakeplanner" and rec["version"] == "0.3.1" and rec["source"] == "distribution"
        before = rec["source_sha256"]
        (pkg / "helpers.py").write_text("X = 1\n")  # any file of the package counts
        # read again at once, in the same process, with no cache to clear (a notebook's next sweep)
        after = provenance.agent_provenance("fakeplanner")["source_sha256"]
        assert after != before
        assert plan_trials(exp)[0].code["planner"]["source_sha256"] == after   # the sweep plans on it
    finally:
        provenance.clear_cache()
        sys.modules.pop("fakeplanner", None)


def test_unknown_agent_lists_every_form_and_a_broken_import_says_why(own_module):
    (text,) = _errors(["no_such_planner"])
    for form in ("not an agent config", "built-in type", "entry point of the group 'ipp_gym.agents'",
                 "'package.module:Class'", "{name: ..., type: ..., params: ...}"):
        assert form in text, form
    assert _errors([{"name": "x", "type": "nosuchmodule:X"}]) == ["agents.0.type: cannot import module 'nosuchmodule' for agent 'nosuchmodule:X': "
                                "No module named 'nosuchmodule'"]  # and no spurious "at least 1 item"


def test_seeds_alone_and_their_checks():
    assert _exp(["random"], seeds=[3, 5, 9]).trials == 3
    assert _exp(["random"], seeds=[3, 5], trials=2).trial_seeds() == (3, 5)
    assert _errors(["random"], seeds=[3, 5], trials=3) == ["seeds: lists 2 seeds for 3 trials"]
    assert _errors(["random"], seeds=None) == ["trials: give trials (with seed) or seeds"]


def test_an_agent_parameter_that_cannot_hold_in_a_scenario_names_both():
    errs = _errors([{"config": "coverage", "name": "high", "params": {"altitude_m": 500}}],
                   scenarios=["people_one_side_og", "two_buildings"])
    assert len(errs) == 2, errs
    assert errs[0].startswith("agents.0.params.altitude_m: agent 'high' in scenario 'people_one_side_og': "
                              "500 m is outside the flight band [2, 26] m"), errs
    assert "in scenario 'two_buildings'" in errs[1]
    _exp([{"config": "coverage", "name": "ok", "params": {"altitude_m": 20}}])  # inside the band: fine


def test_clipped_actions_are_counted_and_reported(own_module, tmp_path):
    from ipp_gym.experiments.report import write_report

    exp = _exp([{"name": "wild", "type": "myplanner:Planner", "params": {"action_scale": 3.0}},
                {"name": "tame", "type": "myplanner:Planner", "params": {"action_scale": 0.5}}])
    run_experiment(exp, tmp_path, workers=1, progress=False, log=_quiet)
    wild = json.loads((tmp_path / "own/people_one_side_og/wild/seed_0000.json").read_text())
    tame = json.loads((tmp_path / "own/people_one_side_og/tame/seed_0000.json").read_text())
    # 3x the box: a seeded uniform draw leaves [-1, 1] in some coordinate of every action
    # (all six inside has probability 3^-6); the clipped flight may end at its first contact
    assert wild["clipped_actions"] == wild["steps"] >= 1
    assert tame["clipped_actions"] == 0
    rep = write_report(tmp_path / "own")
    assert "clipped actions" in rep["table"].splitlines()[0]
    assert "Actions outside the action space (the env clipped them):" in rep["markdown"]


def test_an_errored_trial_keeps_its_partial_curve_and_the_failing_step(own_module, tmp_path):
    exp = _exp([{"name": "quitter", "type": "myplanner:Planner", "params": {"fail_at": 2, "climb": True}}], seeds=[0], budget_s=60)
    summary = run_experiment(exp, tmp_path, workers=1, progress=False, log=_quiet)
    assert len(summary.failed) == 1
    folder = tmp_path / "own/people_one_side_og/quitter"
    meta = json.loads((folder / "seed_0000.json").read_text())
    assert meta["status"] == "error" and meta["failed_at_step"] == 2
    assert "planner gave up (at decision 2)" in meta["error"] and "RuntimeError" in meta["traceback"]
    assert not (folder / "seed_0000.csv").exists()  # never mistaken for a result
    partial = (folder / meta["partial_curve_file"]).read_text().splitlines()
    assert len(partial) == 1 + 3  # header, the start and two decisions


def test_tidy_table_parquet_and_csv(own_module, tmp_path, monkeypatch):
    pd = pytest.importorskip("pandas")
    from ipp_gym.experiments.report import write_report

    exp = _exp(["myplanner:Planner", "random"], metrics=["rse", "entropy"])
    run_experiment(exp, tmp_path, workers=1, progress=False, log=_quiet)
    rep = write_report(tmp_path / "own")
    path = rep["tidy"]
    frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    assert set(frame["agent"]) == {"Planner", "random"} and set(frame["seed"]) == {0, 1}
    for col in ("scenario", "step", "t_s", "rse", "entropy", "plan_s", "clipped_actions"):
        assert col in frame.columns, col
    curve = (tmp_path / "own/people_one_side_og/random/seed_0001.csv").read_text().splitlines()
    one = frame[(frame.agent == "random") & (frame.seed == 1)]
    assert len(one) == len(curve) - 1
    assert one["rse"].iloc[-1] == pytest.approx(float(curve[-1].split(",")[curve[0].split(",").index("rse")]))
    # the docs' example loads the same table and reads each trial's last row
    example = subprocess.run([sys.executable, str(Path(__file__).parents[1] / "docs/examples/load_trials.py"),
                              str(tmp_path / "own")], capture_output=True, text=True, timeout=120)
    assert example.returncode == 0, example.stderr
    mean_random = frame[frame.agent == "random"].sort_values("step").groupby("seed")["rse"].last().mean()
    line = next(ln for ln in example.stdout.splitlines() if " random " in f" {ln} ")
    assert float(line.split()[-3]) == pytest.approx(mean_random, rel=1e-4), example.stdout  # mean, std, count
    real = sys.modules.get("pyarrow")
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # without pyarrow: the CSV, the same rows
    rep = write_report(tmp_path / "own")
    monkeypatch.setitem(sys.modules, "pyarrow", real)  # pandas' own CSV reader may want it
    assert rep["tidy"].suffix == ".csv" and not rep["tidy"].with_suffix(".parquet").exists()
    back = pd.read_csv(rep["tidy"])
    assert len(back) == len(frame) and np.allclose(back["rse"], frame["rse"])


def test_a_claim_is_labelled_thesis_only_with_a_thesis_field(tmp_path):
    from ipp_gym.experiments.report import write_report

    claims = [{"better": "random", "than": "coverage_10m", "metric": "rse", "at": "final", "text": "my words"}]
    for thesis, label in ((None, '("my words")'), ("Fig. 6.11", '(thesis: "my words")')):
        exp = _exp(["random", "coverage"], seeds=[0], claims=claims, name=f"c{bool(thesis)}", thesis=thesis,
                   budget_s=8)
        run_experiment(exp, tmp_path, workers=1, progress=False, log=_quiet)
        rep = write_report(tmp_path / exp.name)
        assert label in rep["claims"][0], rep["claims"]
        if thesis is None:
            assert "thesis:" not in rep["claims"][0]


def _console_script() -> tuple[list[str], dict]:
    """The ``ipp-gym`` console script (whose ``sys.path[0]`` is its bin folder, not the
    working directory) and an environment without PYTHONPATH."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    exe = Path(sys.executable).with_name("ipp-gym")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-c", "import sys; from ipp_gym.cli import main; "
                                                                 "sys.path.remove(sys.path[0]); sys.exit(main())"]
    return cmd, env


def test_the_command_line_imports_from_the_working_directory(tmp_path):
    (tmp_path / "myplanner.py").write_text(PLANNER)
    (tmp_path / "exp.yaml").write_text(textwrap.dedent("""\
        kind: experiment
        name: cwd
        scenarios: [people_one_side_og]
        agents: ["myplanner:Planner"]
        seeds: [0]
        budget_s: 8
        """))
    cmd, env = _console_script()
    val = subprocess.run(cmd + ["validate", "exp.yaml"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert val.returncode == 0 and "exp.yaml: ok" in val.stdout, val.stdout + val.stderr
    run = subprocess.run(cmd + ["run", "exp.yaml", "--workers", "1", "--no-progress", "--no-report"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "1 trial(s) run" in run.stdout, run.stdout + run.stderr
    helptext = subprocess.run(cmd + ["run", "--help"], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=60).stdout
    assert "working directory" in " ".join(helptext.split()) and "--force" in helptext


def test_copies_of_a_gp_belief_share_one_p_squared():
    from ipp_gym.envs.multi import MultiSearchEnv

    env = MultiSearchEnv("people_one_side", n_uavs=2)
    env.reset(seed=0)
    a, b = (env.planning_context(u).belief for u in env.agents)
    p2 = a.p_squared()
    assert b.p_squared() is p2  # the teammate's context pays nothing
    c = a.copy()
    ctx = env.planning_context(env.agents[0])
    shot = ctx.sensor.shot(np.array([0.0, 8.0, 10.0]), ctx.grid)
    c.update_many([])  # no change: still shared
    assert c.p_squared() is p2
    d = c.predicted([shot])  # a changed copy computes its own, the others keep theirs
    assert d.p_squared() is not p2 and a.p_squared() is p2
    full = d.covariance
    assert np.allclose(d.p_squared(), full @ full)


def test_a_folder_named_ipp_gym_in_the_working_directory_does_not_shadow_the_installed_one(tmp_path):
    """Run from a source checkout with ipp-gym installed from elsewhere: the checkout's
    ``ipp_gym/`` must not replace the installed package, in the spawned workers neither."""
    (tmp_path / "ipp_gym").mkdir()
    (tmp_path / "ipp_gym" / "__init__.py").write_text("raise ImportError('the working directory shadowed ipp_gym')\n")
    (tmp_path / "myplanner.py").write_text(PLANNER)
    (tmp_path / "exp.yaml").write_text(textwrap.dedent("""\
        kind: experiment
        name: shadow
        scenarios: [people_one_side_og]
        agents: ["myplanner:Planner", random]
        seeds: [0]
        budget_s: 8
        """))
    cmd, env = _console_script()
    run = subprocess.run(cmd + ["run", "exp.yaml", "--workers", "1", "--no-progress", "--no-report"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "2 trial(s) run, 0 skipped" in run.stdout, run.stdout + run.stderr
    assert "shadowed" not in run.stderr


@pytest.mark.parametrize("owner,name", [("PlanningContext", "first_contact"), ("PlanningContext", "position"),
                                        ("PlanningContext", "shot_times"), ("WaypointMapping", "to_action"),
                                        ("WaypointMapping", "to_waypoints"), ("WaypointMapping", "for_world"),
                                        ("Sensor", "shot"), ("Measurement", "shot")])
def test_what_a_planner_author_calls_is_documented(owner, name):
    import ipp_gym.envs.search as search
    import ipp_gym.sensors as sensors

    cls = getattr(search, owner, None) or getattr(sensors, owner)
    doc = getattr(cls, name).__doc__ or ""
    assert len(doc.split()) >= 8, f"{owner}.{name} has no real docstring: {doc!r}"
