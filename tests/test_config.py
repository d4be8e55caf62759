"""Tests of ipp_gym.config: the scenario files, round trips, and bad configs via the CLI."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from ipp_gym import geometry
from ipp_gym.config import (
    CONFIG_KINDS,
    ConfigError,
    ScenarioConfig,
    configs_root,
    dump_yaml,
    list_scenarios,
    load_scenario,
    validate_file,
    with_overrides,
)

REPO = Path(__file__).resolve().parents[1]
SCENARIO_DIR = REPO / "configs" / "scenarios"
SCENARIO_FILES = sorted(SCENARIO_DIR.glob("*.yaml"))
EXPECTED = {
    "one_building", "two_buildings", "scattered_people", "people_one_side",
    "people_one_side_og", "random_small_5", "random_small_15", "random_tall_5",
    "random_tall_15", "reactor", "lab", "green_blobs",
}

# ---------------------------------------------------------------- the shipped scenarios


def test_all_expected_scenarios_exist():
    assert EXPECTED <= set(list_scenarios())
    assert configs_root() == REPO / "configs"


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_file_loads_and_validates(path):
    assert validate_file(path) == []
    cfg = load_scenario(path.stem)
    assert cfg.name == path.stem
    assert cfg == load_scenario(path)
    assert cfg.nx * cfg.field.resolution_m == pytest.approx(cfg.field.x_m[1] - cfg.field.x_m[0])


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_round_trip_dump_load_equal(path, tmp_path):
    cfg = load_scenario(path)
    text = dump_yaml(cfg)
    out = tmp_path / f"{cfg.name}.yaml"  # tmp folder name tells no kind: dump must carry it
    out.write_text(text)
    assert validate_file(out) == []
    again = load_scenario(out)
    assert again == cfg
    assert dump_yaml(again) == text
    assert ScenarioConfig.model_validate(yaml.safe_load(text)) == cfg


def test_defaults_are_the_thesis_values():
    cfg = ScenarioConfig(name="x")
    assert (cfg.nx, cfg.ny) == (40, 40)
    assert cfg.field.x_m == (-15, 15) and cfg.field.resolution_m == 0.75
    fl = cfg.flight
    assert (fl.min_height_m, fl.max_height_m, fl.world_height_m) == (2, 26, 26)
    assert fl.start_m == (-10, 0, 13)
    assert (fl.speed_mps, fl.accel_mps2, fl.control_points) == (5, 3, 3)
    assert cfg.sensor.fov_deg == (45, 60) and cfg.sensor.frequency_hz == 0.15
    assert (cfg.sensor.noise.a, cfg.sensor.noise.b) == (1.0, 0.05)
    c = cfg.sensor.classifier
    assert (c.p_max, c.p_min, c.h_opt_m, c.sigma_m, c.h_sat_m) == (0.95, 0.2, 15, 20, 25.5)
    assert cfg.map.prior_mean == 0.1 and cfg.map.obstacle_prior == 0.02
    assert cfg.objective.xi_value == 0.0
    assert with_overrides(cfg, {"objective": {"acquisition": "pi"}}).objective.xi_value == -0.1


def test_classifier_config_maps_onto_the_sensor_model():
    c = ScenarioConfig(name="x").sensor.classifier
    assert float(c.p_target_given_detection(15.0)) == pytest.approx(0.95)
    assert float(c.p_target_given_miss(15.0)) == pytest.approx(0.2)  # ch. 6: 1 - 0.8 at h_opt
    a, b = c.forward_rates(15.0)
    assert (float(a), float(b)) == pytest.approx((0.76, 0.04))  # design.md


def test_scenario_specifics():
    main = load_scenario("people_one_side")
    assert (main.objective.type, main.objective.acquisition) == ("acquisition", "ucb")
    assert len(main.targets) == 7 and all(t.xy_extent_m()[1][1] < 0 for t in main.targets)  # the released people: y < 0
    assert main.flight.budget_s == 150
    og = load_scenario("people_one_side_og")
    assert (og.map.type, og.objective.type) == ("og", "entropy")
    assert og.targets == main.targets and og.obstacles == main.obstacles
    for name, count, height in [("random_small_5", 5, 13), ("random_small_15", 15, 13),
                                ("random_tall_5", 5, 26), ("random_tall_15", 15, 26)]:
        s = load_scenario(name)
        assert (s.random_obstacles.count, s.random_obstacles.height_m) == (count, height)
        assert s.random_obstacles.footprint_m == (4, 4) and s.flight.budget_s == 300
        assert s.random_targets.count == 7 and s.objective.type == "variance"
    lab = load_scenario("lab")
    assert (lab.nx, lab.ny) == (17, 17)
    assert lab.sensor.classifier.p_min == pytest.approx(0.3)
    assert (lab.map.type, lab.objective.type) == ("og", "entropy")
    d = lab.obstacles[0].to_geometry().signed_distance(np.array([lab.flight.start_m]))
    assert d[0] >= lab.flight.uav_radius_m
    # Raising h_sat above 1.21 m exposes heights where 1 - 0.7 g(h) >= 0.5.
    with pytest.raises(ConfigError, match=r"sensor\.classifier: admits no forward model"):
        with_overrides(lab, {"sensor": {"classifier": {"h_sat_m": 1.5}}})
    reactor = load_scenario("reactor")
    cyl = [o for o in reactor.obstacles if o.type == "cylinder"]
    assert any(o.opaque for o in cyl) and any(not o.opaque for o in cyl)
    blobs = load_scenario("green_blobs")
    assert blobs.sensor.measurement == "gaussian" and not blobs.obstacles
    assert (blobs.sensor.noise.a, blobs.sensor.noise.b) == (0.05, 0.2)
    assert load_scenario("two_buildings").flight.budget_s == 130
    assert load_scenario("scattered_people").flight.budget_s == 130


def test_to_geometry():
    cfg = ScenarioConfig.model_validate({"name": "g", "obstacles": [
        {"type": "box", "center_m": [5, 5, 13], "size_m": [4, 4, 26]},
        {"type": "sphere", "center_m": [-5, 5, 6], "radius_m": 2},
        {"type": "cylinder", "center_m": [8, -8], "radius_m": 4, "height_m": 20},
    ]})
    box, sphere, cyl = cfg.obstacle_geometries()
    assert isinstance(box, geometry.Box) and box.opaque
    assert isinstance(sphere, geometry.Sphere) and sphere.radius_m == 2
    assert isinstance(cyl, geometry.Cylinder) and not cyl.opaque
    assert (cyl.z_min, cyl.z_max) == (0.0, 20.0)
    assert box.signed_distance(np.array([[5.0, 5.0, 13.0]]))[0] == pytest.approx(-2.0)
    assert cfg.bounds().z_max == 26


def test_frozen_and_hashable():
    cfg = load_scenario("people_one_side")
    with pytest.raises(ValidationError):
        cfg.flight.budget_s = 10  # type: ignore[misc]
    assert hash(cfg) == hash(load_scenario("people_one_side"))


def test_with_overrides_merges_and_validates():
    cfg = load_scenario("people_one_side")
    new = with_overrides(cfg, {"flight": {"budget_s": 250}, "objective.penalty": "logistic"})
    assert new.flight.budget_s == 250 and new.objective.penalty == "logistic"
    assert new.flight.start_m == cfg.flight.start_m  # nested dicts merge
    assert new.objective.type == "acquisition"
    assert cfg.flight.budget_s == 150  # the original is untouched
    one = with_overrides(cfg, {"targets": [{"center_m": [3, 3]}]})
    assert len(one.targets) == 1  # lists replace
    with pytest.raises(ConfigError) as info:
        with_overrides(cfg, {"flight": {"budget_s": -1, "budgt_s": 3}})
    text = "\n".join(info.value.errors)
    assert "flight.budget_s: must be > 0 (got -1)" in text
    assert "flight.budgt_s: unknown key" in text


def test_unknown_scenario_name_lists_available():
    with pytest.raises(ConfigError) as info:
        load_scenario("no_such_world")
    assert isinstance(info.value, ValueError)
    assert "no_such_world" in str(info.value) and "people_one_side" in str(info.value)


def test_configs_root_from_env(tmp_path, monkeypatch):
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "tiny.yaml").write_text("name: tiny\n")
    monkeypatch.setenv("IPP_GYM_CONFIGS", str(tmp_path))
    assert list_scenarios() == ["tiny"]
    assert load_scenario("tiny").name == "tiny"


def test_load_scenario_error_names_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: scenario\nname: b\nflight: {budget_s: 0}\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(bad)
    assert str(bad) in str(info.value)
    assert info.value.errors == ["flight.budget_s: must be > 0 (got 0)"]


def test_truth_file_resolves_next_to_the_yaml(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    np.save(folder / "truth.npy", np.zeros((40, 40)))
    path = folder / "t.yaml"
    path.write_text("name: t\ntruth_file: truth.npy\n")
    monkeypatch.chdir(tmp_path)  # not the YAML's folder
    cfg = load_scenario(path)
    assert cfg.truth_file == (folder / "truth.npy").resolve()
    assert cfg.load_truth().shape == (cfg.ny, cfg.nx)
    assert load_scenario(_write(tmp_path / "out.yaml", dump_yaml(cfg))) == cfg


def test_config_kinds_come_from_entry_points_without_importing_their_modules():
    import subprocess
    import sys

    code = ("import sys; from ipp_gym.configio import config_kinds; k = config_kinds(); "
            "print(sorted(k), k['scenario'].__name__, 'ipp_gym.experiments.config' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split("] ")[0] == "['agent', 'calibration', 'experiment', 'leaderboard', 'scenario'"
    assert "ScenarioConfig" in out  # the entry point loads on lookup, nothing registered by import
    assert CONFIG_KINDS == {} or "scenario" not in CONFIG_KINDS


def test_register_config_kind_in_process(tmp_path):
    from ipp_gym.configio import StrictModel, register_config_kind

    class Budget(StrictModel):
        name: str
        seconds: float

    register_config_kind("budget", Budget)
    try:
        good = _write(tmp_path / "b.yaml", "kind: budget\nname: b\nseconds: 3\n")
        assert validate_file(good) == []
        bad = _write(tmp_path / "c.yaml", "kind: budget\nname: b\nsecond: 3\n")
        errors = validate_file(bad)
        assert any("second: unknown key" in e and "seconds" in e for e in errors), errors
    finally:
        CONFIG_KINDS.pop("budget", None)


# ---------------------------------------------------------------- bad files, via the CLI

# The required cases, each run as its own ``python -m ipp_gym.cli validate`` process.
# name -> (file body after a "kind: scenario / name: ..." header, substrings the output must hold)
CLI = {
    "typo_key": ("flight: {budget: 100}",
                 ["flight.budget: unknown key", "budget_s"]),
    "inverted_heights": ("flight: {min_height_m: 20, max_height_m: 10, start_m: [-10, 0, 15]}",
                         ["flight.min_height_m: must be < max_height_m"]),
    "negative_height": ("flight: {min_height_m: -1}",
                        ["flight.min_height_m: must be >= 0 (got -1)"]),
    "start_inside_obstacle": (
        "obstacles: [{type: box, center_m: [-10, 0, 13], size_m: [4, 4, 26]}]",
        ["flight.start_m:", "inside obstacles.0"]),
    "start_outside_bounds": ("flight: {start_m: [-20, 0, 13]}",
                             ["flight.start_m:", "outside the field"]),
    "obstacle_outside_bounds": (
        "obstacles: [{type: box, center_m: [0, 0, 13], size_m: [4, 4, 26]},\n"
        "            {type: cylinder, center_m: [14, 0], radius_m: 3, height_m: 26}]",
        ["obstacles.1: cylinder extends outside the field"]),
    "zero_resolution": ("field: {resolution_m: 0}",
                        ["field.resolution_m: must be > 0 (got 0)"]),
    "negative_resolution": ("field: {resolution_m: -0.75}",
                            ["field.resolution_m: must be > 0 (got -0.75)"]),
    "probability_above_one": ("sensor: {classifier: {p_max: 1.2}}",
                              ["sensor.classifier.p_max: must be <= 1 (got 1.2)"]),
    "budget_zero": ("flight: {budget_s: 0}", ["flight.budget_s: must be > 0 (got 0)"]),
    "missing_truth_file": ("truth_file: nowhere/truth.npy",
                           ["truth_file: file not found", "nowhere"]),
    "malformed_yaml": ("flight: {budget_s: 150\nsensor: [", ["YAML parse error", "line"]),
    "no_forward_model": (  # p_max g(2 m) = 0.6 * 0.81 < 0.5
        "sensor: {classifier: {p_max: 0.6}}",
        ["sensor.classifier: admits no forward model at h = 2 m", "P(t|z=1,h)"]),
}
# More cases, through the same CLI entry point called in-process (fast).
MORE = {
    "typo_top_level_key": ("obstacle: []", ["obstacle: unknown key", "obstacles"]),
    "start_too_close_to_obstacle": (  # sphere surface 0.3 m from the start, uav_radius_m 0.5
        "obstacles: [{type: sphere, center_m: [-10, 2.3, 13], radius_m: 2}]",
        ["flight.start_m:", "within uav_radius_m of obstacles.0"]),
    "start_above_band": ("flight: {start_m: [-10, 0, 30]}",
                         ["flight.start_m:", "outside the flight band"]),
    "ceiling_below_max_height": ("flight: {ceiling_m: 20}",
                                 ["flight.ceiling_m: must be >= max_height_m"]),
    "obstacle_above_ceiling": (
        "obstacles: [{type: box, center_m: [5, 5, 15], size_m: [4, 4, 30]}]",
        ["obstacles.0:", "above the ceiling"]),
    "obstacle_below_ground": (
        "obstacles: [{type: box, center_m: [5, 5, 0], size_m: [4, 4, 20]}]",
        ["obstacles.0:", "below the ground"]),
    "obstacle_negative_size": (
        "obstacles: [{type: box, center_m: [0, 0, 13], size_m: [4, 4, 26]},\n"
        "            {type: box, center_m: [5, 5, 13], size_m: [4, -4, 26]}]",
        ["obstacles.1.size_m.1: must be > 0 (got -4)"]),
    "obstacle_unknown_type": ("obstacles: [{type: cone, center_m: [0, 0, 1]}]",
                              ["obstacles.0:", "cone"]),
    "resolution_not_dividing": ("field: {resolution_m: 0.7}",
                                ["field.x_m:", "not a whole multiple of resolution_m"]),
    "inverted_field": ("field: {x_m: [15, -15]}", ["field.x_m:", "min < max"]),
    "probability_below_zero": ("map: {prior_mean: -0.1}",
                               ["map.prior_mean: must be >= 0 (got -0.1)"]),
    "og_prior_zero": ("map: {type: og, obstacle_prior: 0}", ["map.obstacle_prior:"]),
    "budget_negative": ("flight: {budget_s: -5}", ["flight.budget_s: must be > 0 (got -5)"]),
    "truth_file_wrong_extension": ("truth_file: truth.txt", ["truth_file:", ".npy or .csv"]),
    "duplicate_key": ("flight: {budget_s: 150}\nflight: {budget_s: 100}",
                      ["YAML parse error", "duplicate key 'flight'"]),
    "no_forward_model_p_min": (  # 1 - 0.5 g(h) > 0.5 everywhere
        "sensor: {classifier: {p_min: 0.5}}",
        ["sensor.classifier: admits no forward model", "P(t|z=0,h)"]),
    "classifier_saturated_in_band": ("sensor: {classifier: {h_sat_m: 1.5}}",
                                     ["sensor.classifier: h_sat_m 1.5 m"]),
    "target_outside": ("targets: [{center_m: [14.5, 0]}]",
                       ["targets.0: target extends outside the field"]),
    "random_obstacles_too_tall": ("random_obstacles: {count: 5, height_m: 30}",
                                  ["random_obstacles.height_m: must be <= the ceiling"]),
    "random_targets_region": ("random_targets: {count: 3, region_x_m: [0, 20]}",
                              ["random_targets.region_x_m:"]),
    "fov_out_of_range": ("sensor: {fov_deg: [45, 180]}",
                         ["sensor.fov_deg.1: must be < 180 (got 180)"]),
    "bad_literal": ("map: {type: octree}", ["map.type: unknown map type 'octree'; registered: gp, og"]),
    "truth_and_targets": ("truth_file: truth.npy\ntargets: [{center_m: [0, 5]}]",
                          ["truth_file: give either truth_file or targets"]),
}
# Files whose whole text is given (no header added).
RAW = {
    "top_level_list": ("- 1\n- 2\n", ["top level must be a mapping"]),
    "empty_file": ("", ["empty"]),
    "missing_name": ("kind: scenario\ndescription: no name\n",
                     ["name: required field is missing"]),
    "unknown_kind": ("kind: planner\nname: x\n", ["kind: unknown config kind 'planner'"]),
    "kind_not_told": ("name: x\n", ["cannot tell the config kind"]),
}
VALID = "kind: scenario\nname: fine\nflight: {budget_s: 99}\n"


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _case_file(folder: Path, name: str, body: str) -> Path:
    return _write(folder / f"{name}.yaml", f"kind: scenario\nname: {name}\n{body}\n")


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """Run ``python -m ipp_gym.cli validate`` on each required case, all at once."""
    root = tmp_path_factory.mktemp("cli")
    files = {name: _case_file(root, name, body) for name, (body, _) in CLI.items()}
    files["valid"] = _write(root / "valid.yaml", VALID)
    procs = {
        name: subprocess.Popen([sys.executable, "-m", "ipp_gym.cli", "validate", str(p)],
                               cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        for name, p in files.items()
    }
    results = {}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=60)
        results[name] = (proc.returncode, out, err)
    return results


def _run_main(path: Path, capsys) -> tuple[int, str, str]:
    from ipp_gym.cli import main

    code = main(["validate", str(path)])
    out, err = capsys.readouterr()
    return code, out, err


def _check_bad(result, needles):
    code, out, err = result
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    assert "invalid" in out
    for needle in needles:
        assert needle in out, f"{needle!r} not in:\n{out}"


@pytest.mark.parametrize("name", list(CLI))
def test_cli_process_rejects_bad_config(cli_results, name):
    _check_bad(cli_results[name], CLI[name][1])


def test_cli_process_accepts_valid_config(cli_results):
    code, out, err = cli_results["valid"]
    assert code == 0, (out, err)
    assert out.strip().endswith("valid.yaml: ok")


@pytest.mark.parametrize("name", list(MORE))
def test_cli_rejects_more_bad_configs(name, tmp_path, capsys):
    np.save(tmp_path / "truth.npy", np.full((40, 40), 0.1))
    _check_bad(_run_main(_case_file(tmp_path, name, MORE[name][0]), capsys), MORE[name][1])


@pytest.mark.parametrize("name", list(RAW))
def test_cli_rejects_bad_files(name, tmp_path, capsys):
    _check_bad(_run_main(_write(tmp_path / f"{name}.yaml", RAW[name][0]), capsys), RAW[name][1])


def test_cli_rejects_missing_file(tmp_path, capsys):
    _check_bad(_run_main(tmp_path / "does_not_exist.yaml", capsys), ["file not found"])


def test_cli_rejects_wrong_truth_shape(tmp_path, capsys):
    np.savetxt(tmp_path / "bad.csv", np.zeros((3, 4)), delimiter=",")
    path = _write(tmp_path / "s.yaml", "kind: scenario\nname: s\ntruth_file: bad.csv\n")
    _check_bad(_run_main(path, capsys), ["truth_file: grid shape (3, 4)", "(40, 40)"])


def test_cli_accepts_kind_from_folder_and_truth_file(tmp_path, capsys):
    plain = _write(tmp_path / "scenarios" / "plain.yaml", "name: plain\n")
    assert _run_main(plain, capsys)[0] == 0
    np.save(tmp_path / "truth.npy", np.full((40, 40), 0.1))
    with_truth = _write(tmp_path / "t.yaml", "kind: scenario\nname: t\ntruth_file: truth.npy\n")
    assert _run_main(with_truth, capsys)[0] == 0


def test_every_error_is_printed(tmp_path):
    path = _write(tmp_path / "many.yaml", textwrap.dedent("""\
        kind: scenario
        name: many
        flight: {budget_s: -1, speed_mps: 0, control_points: 1}
        sensor: {frequency_hz: -2}
        """))
    errors = validate_file(path)
    assert sorted(e.split(":")[0] for e in errors) == [
        "flight.budget_s", "flight.control_points", "flight.speed_mps", "sensor.frequency_hz"]


@pytest.mark.parametrize("bad", ["../../../../ESCAPED_agent", "a/b", "x" * 300, "..", ".hidden", "-x", "a b",
                                 "tab\there", "semi;colon"])
def test_agent_and_scenario_names_are_safe_slugs(tmp_path, bad):
    """Issue 27: names become results paths; ``../../x`` wrote outside ``--results``, ``a/b``
    nested, a 300-character name crashed ``run`` with ``OSError``. validate names the field."""
    import json as _json

    from ipp_gym.configio import ConfigError
    from ipp_gym.experiments.config import load_experiment

    path = tmp_path / "e.yaml"
    path.write_text("kind: experiment\nname: e\nscenarios: [people_one_side]\nagents: [random, "
                    f"{{name: {_json.dumps(bad)}, type: random}}]\ntrials: 1\nbudget_s: 5\n")
    with pytest.raises(ConfigError, match=r"agents\.1\.name"):
        load_experiment(path)
    path.write_text("kind: experiment\nname: e\nscenarios: [{name: people_one_side, label: "
                    f"{_json.dumps(bad)}}}]\nagents: [random]\ntrials: 1\nbudget_s: 5\n")
    with pytest.raises(ConfigError, match="results name"):
        load_experiment(path)
    assert not (tmp_path.parent / "ESCAPED_agent").exists()


def test_an_agent_type_must_name_an_agent_class_and_nothing_is_called(tmp_path):
    """Issue 27: ``type: "subprocess:call"`` with shell params validated and ran the command
    before the interface was checked. A type now resolves only to a class with ``reset`` and
    ``act``; anything else is refused at validation, before it is called."""
    from ipp_gym.agents.config import AgentConfig
    from ipp_gym.agents.registry import AGENT_TYPES, AgentSpecError, make_agent, resolve_agent_class
    from ipp_gym.configio import ConfigError

    marker = tmp_path / "RAN"
    for spec, params in (("subprocess:call", {"args": f"touch {marker}", "shell": True}),
                         ("os:system", {"command": f"touch {marker}"}),
                         ("subprocess:Popen", {"args": f"touch {marker}", "shell": True}),
                         ("collections:OrderedDict", {})):
        with pytest.raises((ConfigError, ValidationError), match="not a class|has no"):
            AgentConfig(name="x", type=spec, params=params)
        with pytest.raises(AgentSpecError, match="not a class|has no"):
            make_agent(spec, **params)
    assert not marker.exists()
    for spec in AGENT_TYPES:  # every built-in still resolves
        assert callable(resolve_agent_class(spec).act)


def test_a_uav_larger_than_the_field_is_refused():
    """Issue 27: ``uav_radius_m: 40`` in a 30 m field validated and ran."""
    with pytest.raises(ValueError, match=r"uav_radius_m.*does not fit"):
        with_overrides(load_scenario("people_one_side"), {"flight": {"uav_radius_m": 40}})
    with_overrides(load_scenario("people_one_side"), {"flight": {"uav_radius_m": 1.0}})  # a large one still fits


def test_a_target_wholly_under_a_building_is_refused():
    """Issue 27: a target under a building was dropped silently (``targets_total`` 1 of the 2
    given). validate now names it; one partly under a building keeps its visible cells."""
    base = load_scenario("people_one_side")
    box = {"type": "box", "center_m": [-8.0, -8.0, 5.0], "size_m": [4.0, 4.0, 10.0]}
    under = {"center_m": [-8.0, -8.0], "size_m": [1.5, 2.25]}
    with pytest.raises(ValueError, match=r"targets\.\d+.*wholly under obstacles\.\d+"):
        with_overrides(base, {"obstacles": [box], "targets": [under, {"center_m": [8.0, 8.0], "size_m": [1.5, 2.25]}]})
    partly = {"center_m": [-6.0, -8.0], "size_m": [1.5, 2.25]}
    with_overrides(base, {"obstacles": [box], "targets": [partly]})


@pytest.mark.parametrize("override, field", [({"flight": {"budget_s": True}}, "flight.budget_s"),
                                             ({"flight": {"budget_s": "30"}}, "flight.budget_s"),
                                             ({"flight": {"start_m": [0, "1", 5]}}, "flight.start_m"),
                                             ({"sensor": {"frequency_hz": False}}, "sensor.frequency_hz")])
def test_numbers_are_numbers(override, field):
    """Issue 27: ``budget_s: true`` meant 1 s and numeric strings passed as numbers."""
    with pytest.raises(ValueError, match=rf"{field}: must be (a number|numbers), not"):
        with_overrides(load_scenario("people_one_side"), override)
    cfg = with_overrides(load_scenario("people_one_side"), {"flight": {"budget_s": 30}})  # an int is a number
    assert cfg.flight.budget_s == 30.0


def test_the_quick_variant_is_validated_with_the_experiment(tmp_path):
    """Issue 27: ``quick: {n_uavs: [2, 2]}`` passed validate and failed at run time."""
    from ipp_gym.configio import ConfigError
    from ipp_gym.experiments.config import load_experiment

    path = tmp_path / "q.yaml"
    path.write_text("kind: experiment\nname: q\nscenarios: [people_one_side]\nagents: [random]\ntrials: 2\n"
                    "budget_s: 5\nquick: {n_uavs: [2, 2]}\n")
    with pytest.raises(ConfigError, match=r"quick: the quick variant is invalid: n_uavs\.1: repeats a team size"):
        load_experiment(path)
    path.write_text(path.read_text().replace("[2, 2]", "[2]"))
    assert load_experiment(path).quick_variant().n_uavs == (2,)


def test_an_alias_bomb_and_deep_nesting_are_refused_at_load(tmp_path):
    """Issue 27: a 395-byte YAML alias bomb made ``validate`` take 71 s and 3.5 GB; a
    5,000-deep flow sequence gave an internal error without a field path."""
    lines = ["kind: scenario", "name: bomb", 'a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for prev, cur in zip("abcdefgh", "bcdefghi"):
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 9) + "]")
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(lines) + "\n")
    assert len(bomb.read_bytes()) < 600
    problems = validate_file(bomb)  # refused on the node graph, before anything is expanded
    assert problems and "490,329,068 values with its aliases followed" in problems[0] and "alias bomb" in problems[0]
    deep = tmp_path / "deep.yaml"
    deep.write_text("kind: scenario\nname: deep\nx: " + "[" * 5000 + "]" * 5000 + "\n")
    assert "nested too deeply" in validate_file(deep)[0]


def test_negative_seeds_are_refused_at_validate(tmp_path):
    """Issue 27: negative seeds passed validate and failed at run time (numpy's seeding)."""
    from ipp_gym.configio import ConfigError
    from ipp_gym.experiments.config import load_experiment

    path = tmp_path / "s.yaml"
    for block in ("seeds: [3, -1]\n", "trials: 2\nquick: {seeds: [-2]}\n"):
        path.write_text("kind: experiment\nname: s\nscenarios: [people_one_side]\nagents: [random]\n"
                        "budget_s: 5\n" + block)
        with pytest.raises(ConfigError, match=r"seeds\.\d+: must be >= 0"):
            load_experiment(path)


def test_an_acting_policy_config_must_name_a_file_that_exists(tmp_path):
    """Issue 27: checkpoint paths that do not exist passed validate and failed at run time.
    A config that trains (a ``train`` block) may name the file it will write."""
    from ipp_gym.config import validate_file

    path = tmp_path / "p.yaml"
    path.write_text("kind: agent\nname: p\ntype: ppo\nparams: {checkpoint: models/nope.zip}\n")
    (problem,) = validate_file(path)
    assert "checkpoint 'models/nope.zip' not found" in problem
    path.write_text("kind: agent\nname: p\ntype: ppo\nparams:\n  checkpoint: out/mine.zip\n"
                    "  train: {env_id: ipp_gym/SearchSafeProcedural-v1, total_timesteps: 64}\n")
    assert validate_file(path) == []
    assert validate_file("ppo_search_v0") == []  # a shipped one is found from anywhere


@pytest.mark.parametrize("override, message", [
    ({"field": {"x_m": [-150, 150], "y_m": [-150, 150]}}, r"map\.type: a dense GP over 160,000 cells .* use map: \{type: local_gp\}"),
    ({"flight": {"budget_s": 2**63}}, r"flight\.budget_s: must be <= 86400"),
    ({"flight": {"speed_mps": 1e9}}, r"flight\.speed_mps: must be <= 50"),
])
def test_values_that_never_end_or_never_fit_are_refused(override, message):
    """Issue 27: ``budget_s: 2**63`` ran forever; a ±150 m field with the dense GP validated,
    then failed allocating 381 GiB."""
    with pytest.raises(ValueError, match=message):
        with_overrides(load_scenario("people_one_side"), override)
    # the same field is fine on the scalable map
    with_overrides(load_scenario("people_one_side"), {"field": {"x_m": [-150, 150], "y_m": [-150, 150]},
                                                     "map": {"type": "local_gp"}})


def test_experiment_bounds(tmp_path):
    """``trials: 10**9`` died with MemoryError planning the trials; IPP populations are bounded."""
    from ipp_gym.configio import ConfigError
    from ipp_gym.experiments.config import load_experiment

    path = tmp_path / "b.yaml"
    path.write_text("kind: experiment\nname: b\nscenarios: [people_one_side]\nagents: [random]\n"
                    f"trials: {10**9}\nbudget_s: 5\n")
    with pytest.raises(ConfigError, match=r"trials: must be <= 100000"):
        load_experiment(path)
    path.write_text("kind: experiment\nname: b\nscenarios: [people_one_side]\n"
                    "agents: [{config: ipp, name: big, params: {popsize: 100000}}]\ntrials: 1\nbudget_s: 5\n")
    with pytest.raises(ConfigError, match=r"agents\.0\.params\.popsize: .*less than or equal to 1000"):
        load_experiment(path)


@pytest.mark.parametrize("obstacles", ["[{type: {x: box}}]", "[{type: [1]}]"])
def test_an_unhashable_type_is_a_field_error_not_an_internal_one(tmp_path, obstacles):
    """Issue 27: ``obstacles: [{type: {x: box}}]`` was rejected with an internal error and no field path."""
    path = tmp_path / "m.yaml"
    path.write_text(f"kind: scenario\nname: m\nobstacles: {obstacles}\n")
    (problem,) = validate_file(path)
    assert problem.startswith("obstacles.0: unknown obstacle type") and "unexpected" not in problem


def test_validate_lists_every_problem_of_an_agent_file(tmp_path):
    """Issue 27: validate showed one problem of a file with several."""
    path = tmp_path / "a.yaml"
    path.write_text('kind: agent\nname: "../x"\ntype: coverage\nparams: {altitude_m: -5, passes: 0}\n')
    problems = validate_file(path)
    assert [p.split(":")[0] for p in problems] == ["name", "params.altitude_m", "params.passes"], problems


def test_a_checkpoint_name_too_long_for_the_file_system_is_a_field_error(tmp_path):
    """Found by the fuzzer (issue 27): a 5,000-character checkpoint path raised OSError
    (ENAMETOOLONG) from inside validate."""
    path = tmp_path / "p.yaml"
    path.write_text(f"kind: agent\nname: p\ntype: sac\nparams: {{checkpoint: {'x' * 5000}}}\n")
    (problem,) = validate_file(path)
    assert problem.startswith("params:") and "not found" in problem and "unexpected" not in problem


def test_a_height_weight_too_narrow_to_compute_is_refused():
    """Found by the fuzzer (issue 27): ``height_weight.width_m: 1e-300`` validated, then the
    objective overflowed (OverflowError) in the first plan."""
    with pytest.raises(ValueError, match=r"objective\.height_weight\.width_m"):
        with_overrides(load_scenario("people_one_side"), {"objective": {"height_weight": {"width_m": 1e-300}}})


def test_check_without_pydantic_returns_and_raises_what_pydantic_does():
    # check()'s fast path for plain floats must not change a returned value or an error
    from ipp_gym.configio import NonNegativeFloat, PositiveFloat, PositiveVec3, _adapter, check

    values = [1.5, 0.0, -0.0, -2.0, float("nan"), float("inf"), float("-inf"), 3, True, np.float64(2.0),
              (1.0, 2.0, 3.0), (1.0, 0.0, 3.0), (1.0, 2.0), (1.0, float("nan"), 2.0), (1, 2, 3), "1.0"]
    for tp in (PositiveFloat, NonNegativeFloat, PositiveVec3):
        for v in values:
            try:
                want = _adapter(tp).validate_python(v)
            except Exception:  # noqa: BLE001 (pydantic's ValidationError)
                with pytest.raises(ValueError, match="got"):
                    check(v, tp, "x")
                continue
            got = check(v, tp, "x")
            assert type(got) is type(want) and repr(got) == repr(want), (tp, v)
