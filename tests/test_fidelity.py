"""The thesis's setups as its released code ran them (issue 12): the two sensor models, the
released code's people, the non-detection reading, run-time curves."""

import math

import numpy as np
import pytest

from ipp_gym.agents import rollout
from ipp_gym.agents.registry import make_agent
from ipp_gym.config import ConfigError, load_scenario, with_overrides
from ipp_gym.envs.search import SearchEnv
from ipp_gym.grid import Grid
from ipp_gym.scenario import build as build_instance
from ipp_gym.sensors import RELEASED_MISS_READING, YOLO_FIT, InverseSensorModel, Sensor, Shot

GRID = Grid.from_extent((-15, 15), (-15, 15), 0.75)


# --------------------------------------------------------------------------- two models


def test_yolo_fit_is_the_thesis_figure_3_14_model():
    m = InverseSensorModel(**YOLO_FIT)
    # 3.13 at h_opt: P(t | z=1) = p_max; 3.14 at h_opt: P(t | z=0) = 1 - (1 - p_min) = p_min
    assert float(m.p_target_given_detection(10.0)) == pytest.approx(0.95)
    assert float(m.p_target_given_miss(10.0)) == pytest.approx(0.1)
    # blind from the saturation height on: no forward rates
    a, b = m.forward_rates(np.array([20.0, 25.0]))
    assert np.all(a == 0) and np.all(b == 0)
    # the height trade-off the ch. 6 inverse model lacks: far better at 10 m than at 19 m
    a10, b10 = m.forward_rates(10.0)
    a19, b19 = m.forward_rates(19.0)
    assert a10 - b10 > 0.8 and a19 - b19 < 0.25


def test_detections_are_drawn_from_the_detection_model_and_fused_with_the_classifier():
    det = InverseSensorModel(**YOLO_FIT)
    cls = InverseSensorModel()  # ch. 6's map model
    s = Sensor(classifier=cls, detection_model=det, miss_reading=0.0)
    n = 200_000
    shot = Shot(np.arange(n) % GRID.n, 10.0)
    rng = np.random.default_rng(0)
    hits_t = s.measure(shot, np.ones(GRID.n), rng).values.mean()
    hits_f = s.measure(shot, np.zeros(GRID.n), rng).values.mean()
    a, b = det.forward_rates(10.0)
    a_cls, _ = cls.forward_rates(10.0)
    se = math.sqrt(0.25 / n)
    assert abs(hits_t - a) < 5 * se and abs(hits_f - b) < 5 * se
    assert abs(hits_t - a_cls) > 0.1  # not the classifier's rates
    meas = s.measure(Shot(np.arange(5), 10.0), np.zeros(GRID.n), rng)
    assert meas.classifier is cls  # the map's model travels with the readings


def test_no_detection_model_means_a_matched_sensor():
    cls = InverseSensorModel(**YOLO_FIT)
    assert Sensor(classifier=cls).drawing_model is cls


def test_miss_reading_is_the_released_code_pixel_value():
    assert RELEASED_MISS_READING == pytest.approx(12 / 255)  # (unsigned int)(0.05*255) / 255
    s = Sensor(detection_model=InverseSensorModel(**YOLO_FIT), miss_reading=RELEASED_MISS_READING)
    vals = s.measure(Shot(np.arange(GRID.n), 22.0), np.ones(GRID.n), np.random.default_rng(1)).values
    assert np.all(vals == RELEASED_MISS_READING)  # blind above h_sat: only misses
    vals = s.measure(Shot(np.arange(GRID.n), 10.0), np.ones(GRID.n), np.random.default_rng(1)).values
    assert set(np.unique(vals)) == {RELEASED_MISS_READING, 1.0}


def test_scenario_sections_state_the_models_apart():
    gp = load_scenario("people_one_side")
    og = load_scenario("people_one_side_og")
    for cfg in (gp, og):
        assert cfg.sensor.detection_model.model_dump() == InverseSensorModel(**YOLO_FIT).model_dump()
    assert og.sensor.classifier.h_opt_m == 15 and og.sensor.classifier.h_sat_m == 25.5
    assert load_scenario("lab").sensor.detection_model is None  # its 7.1-7.2 fit is the detector's own
    inst = build_instance(gp, np.random.default_rng(0))
    assert inst.sensor.drawing_model.h_opt_m == 10 and inst.sensor.miss_reading == pytest.approx(12 / 255)


@pytest.mark.parametrize("section, value, match", [
    ({"detection_model": {"p_max": 0.4}}, None, "sensor.detection_model"),
    ({"miss_reading": 0.5}, None, "sensor.miss_reading"),
    ({"miss_reading": -0.1}, None, "sensor.miss_reading"),
])
def test_bad_sensor_models_name_their_field(section, value, match):
    with pytest.raises(ConfigError, match=match):
        with_overrides(load_scenario("people_one_side"), {"sensor": section})


# --------------------------------------------------------------------------- the released people


def _released_cells(x, y, res=0.75, origin=-15.0, nx=40):
    """tmplanner_discrete/src/grid_map.cpp addHumanToGroundTruth, re-derived: a 0.75 m x 2 m
    strip from (x - 0.375, y), corners truncated to indices, both ends included."""
    i0, i1 = math.trunc((x - 0.375 - origin) / res), math.trunc((x + 0.375 - origin) / res)
    j0, j1 = math.trunc((y - origin) / res), math.trunc((y + 2 - origin) / res)
    return {j * nx + i for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)}


@pytest.mark.parametrize("name, people", [
    ("people_one_side", [(8, -12), (-6, -7), (12, -7), (-7, -12), (4, -11), (-12, -6), (0, -7)]),
    ("people_scattered", [(8, 12), (-6, -10), (12, 0), (-7, 12), (4, -11), (-12, -6), (0, 7)]),
])
def test_ground_truth_is_the_released_codes(name, people):
    inst = build_instance(load_scenario(name), np.random.default_rng(0))
    want = set().union(*(_released_cells(x, y) for x, y in people))
    assert set(np.flatnonzero(inst.truth >= 0.5)) == want
    assert len(inst.target_cells) == 7


def test_initial_rse_spans_the_thesis_axis():
    env = SearchEnv("people_one_side")
    _, info = env.reset(seed=0)
    # Fig. 6.11's axis runs 4.5-7.5; the prior map (0.1 everywhere) scores 7.30 here
    assert 7.2 < info["rse"] < 7.5


# --------------------------------------------------------------------------- run time


def test_hover_takes_shots_on_the_schedule_and_charges_the_budget():
    env = SearchEnv("people_one_side", trace_info=True)
    env.reset(seed=0)
    before = env.instance.metrics(env._belief)["trace"]
    period = 1.0 / env.instance.sensor.frequency_hz
    info = env.hover(2.5 * period)
    assert info["elapsed_s"] == pytest.approx(2.5 * period)
    assert len(info["shot_poses"]) == 2 and not info["truncated"]
    assert np.allclose(info["shot_poses"], env.instance.start_m)
    assert info["trace"] < before
    # the phase carries: half a period has passed since the last shot
    assert env.planning_context().sensor_phase_s == pytest.approx(0.5 * period)
    info = env.hover(1e6)
    assert info["truncated"] and info["elapsed_s"] == pytest.approx(env.instance.budget_s)
    with pytest.raises(RuntimeError, match="ended"):
        env.hover(1.0)


def test_hover_rejects_bad_durations():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="duration_s"):
            env.hover(bad)


def test_run_time_axis_adds_planning_time(monkeypatch):
    """With a fixed 'planning time' per decision the run-time curve is the flight-time
    curve shifted by it, and the budget counts it."""
    def fixed(fn, *args):
        return fn(*args), 4.0
    monkeypatch.setattr(rollout, "timed", fixed)
    env = SearchEnv("people_one_side", overrides={"flight": {"budget_s": 60}})
    res = rollout.run_episode(env, make_agent("coverage", name="c", altitude_m=10), seed=0, time_axis="run")
    t = np.array([r["t_s"] for r in res["curve"]])
    assert t[-1] == pytest.approx(60.0)
    flight = rollout.run_episode(env, make_agent("coverage", name="c", altitude_m=10), seed=0)
    # fewer decisions fit: each costs 4 s more
    assert res["steps"] < flight["steps"]
    assert np.all(np.diff(t) >= 4.0 - 1e-9)
    assert all(r["plan_s"] == 4.0 for r in res["curve"][1:])
    with pytest.raises(ValueError, match="time_axis"):
        rollout.run_episode(env, make_agent("random", name="r"), seed=0, time_axis="wall")


def test_curves_record_the_highest_point_flown():
    env = SearchEnv("people_one_side", overrides={"flight": {"budget_s": 40}})
    res = rollout.run_episode(env, make_agent("coverage", name="c", altitude_m=20), seed=0)
    top = [r["max_height_m"] for r in res["curve"]]
    assert top[0] == pytest.approx(13.0) and np.all(np.diff(top) >= 0)
    assert top[-1] == pytest.approx(res["path"][:, 2].max())


def test_experiments_carry_the_time_axis_into_trials():
    from ipp_gym.experiments.config import load_experiment
    from ipp_gym.experiments.harness import plan_trials

    exp = load_experiment("fig6_1")
    assert exp.time_axis == "run"
    run_trials = plan_trials(exp)
    assert {t.time_axis for t in run_trials} == {"run"}
    assert run_trials[0].payload()["time_axis"] == "run"
    flight = plan_trials(exp.model_copy(update={"time_axis": "flight"}))
    assert run_trials[0].fingerprint != flight[0].fingerprint  # a changed axis re-runs the trial
    assert "max_height_m" in __import__("ipp_gym.experiments.harness", fromlist=["columns"]).columns()


def test_run_time_is_for_single_uavs(tmp_path):
    from ipp_gym.experiments.config import load_experiment

    p = tmp_path / "e.yaml"
    p.write_text("kind: experiment\nname: e\nscenarios: [people_one_side]\nagents: [random]\ntrials: 1\n"
                 "n_uavs: [1, 2]\ntime_axis: run\n")
    with pytest.raises(ConfigError, match="time_axis"):
        load_experiment(p)
