"""The object-level detector (ipp_gym.sensors.ObjectDetector / ObjectSensor) and eq. 5.8's
height weighting (Fig. 5.9): closed forms and invariants of the model as it is documented."""

from __future__ import annotations

import numpy as np
import pytest

from ipp_gym.grid import Grid
from ipp_gym.scenario import build
from ipp_gym.sensors import (RELEASED_MISS_READING, Camera, ObjectDetector, ObjectSensor, Sensor, Shot,
                             box_coverage)

GRID = Grid.from_extent((-15, 15), (-15, 15), 0.75)
MISS = RELEASED_MISS_READING


def _block(grid: Grid, ix0: int, iy0: int, nx: int, ny: int) -> np.ndarray:
    return (np.arange(iy0, iy0 + ny)[:, None] * grid.nx + np.arange(ix0, ix0 + nx)[None, :]).ravel()


def _sensor(**det) -> ObjectSensor:
    return ObjectSensor(miss_reading=MISS, objects=ObjectDetector(**det))


def _shot(height: float, cells=None) -> Shot:
    cells = np.arange(GRID.n) if cells is None else np.sort(np.asarray(cells))
    return Shot(cells, float(height), grid=GRID)


TARGET = _block(GRID, 20, 8, 2, 3)   # a 1.5 m x 2.25 m person, the released code's strip as cells


def test_recall_curve_closed_forms():
    d = ObjectDetector()
    # F(h_opt) = f1_peak; precision one: R = F / (2 - F)
    assert float(d.f1(10.0)) == pytest.approx(0.95)
    assert float(d.recall(10.0)) == pytest.approx(0.95 / 1.05)
    g = np.exp(-0.5 * ((4.0 - 10.0) / 10.0) ** 2)
    assert float(d.recall(4.0)) == pytest.approx(0.95 * g / (2 - 0.95 * g))
    assert float(ObjectDetector(recall_from_f1="equal").recall(4.0)) == pytest.approx(0.95 * g)
    # blind from h_sat up; the ramp makes the cut continuous, a ramp of 0 is the hard cut
    assert float(d.f1(20.0)) == 0.0 and float(d.f1(23.0)) == 0.0
    assert float(d.f1(19.5)) == pytest.approx(0.95 * np.exp(-0.5 * 0.95 ** 2) * 0.5)
    assert float(d.f1(20.0 - 1e-9)) < 1e-8
    hard = ObjectDetector(saturation_ramp_m=0.0)
    assert float(hard.f1(20.0 - 1e-9)) == pytest.approx(0.95 * np.exp(-0.5))
    assert float(hard.f1(20.0)) == 0.0
    # the F1 peak lies at h_opt and the curve is below it at 2 m (Fig. 3.13's shape)
    hs = np.linspace(2, 26, 481)
    assert hs[np.argmax(d.f1(hs))] == pytest.approx(10.0)
    assert float(d.f1(2.0)) < float(d.f1(10.0))


def test_a_person_in_view_is_detected_at_the_recall_rate():
    s = _sensor(false_boxes_per_image=0.0)
    n = 4000
    for h in (4.0, 10.0, 17.0):
        rng = np.random.default_rng(1)
        hits = sum(bool((s.measure(_shot(h), np.zeros(GRID.n), rng, targets=[TARGET]).values > 0.5).any())
                   for _ in range(n))
        r = float(s.objects.recall(h))
        assert abs(hits / n - r) < 4 * np.sqrt(r * (1 - r) / n) + 1e-9, (h, hits / n, r)


def test_readings_the_released_way_and_nothing_from_h_sat():
    s = _sensor(false_boxes_per_image=0.0, localisation_std_m=0.0, f1_peak=1.0, recall_from_f1="equal")
    truth = np.zeros(GRID.n)
    truth[TARGET] = 1.0
    # F1 peak 1 with R = F: the person is always detected at h_opt; a box exactly on its cells
    m = s.measure(_shot(10.0), truth, np.random.default_rng(0), targets=[TARGET])
    assert np.array_equal(np.flatnonzero(m.values == 1.0), TARGET)
    assert np.all(m.values[np.setdiff1d(np.arange(GRID.n), TARGET)] == MISS)
    # from h_sat up nothing reads other than the miss reading
    for h in (20.0, 21.0, 26.0):
        m = s.measure(_shot(h), truth, np.random.default_rng(0), targets=[TARGET])
        assert np.all(m.values == MISS)
    # without targets the connected regions of truth are the targets (the same readings)
    a = s.measure(_shot(10.0), truth, np.random.default_rng(3))
    b = s.measure(_shot(10.0), truth, np.random.default_rng(3), targets=[TARGET])
    assert np.array_equal(a.values, b.values)


def test_box_coverage_is_the_pixel_share_and_counts_overlaps_once():
    r = GRID.resolution
    x0, y0 = GRID.x_min, GRID.y_min
    # a box over the left half of cell (0, 0) and all of cell (1, 0)
    cells, share = box_coverage(GRID, [[x0 + r / 2, y0, x0 + 2 * r, y0 + r]], 8)
    assert cells.tolist() == [0, 1] and share.tolist() == [0.5, 1.0]
    # the same box twice, and a second box overlapping its half: the union, not the sum
    cells2, share2 = box_coverage(GRID, [[x0 + r / 2, y0, x0 + 2 * r, y0 + r], [x0 + r / 4, y0, x0 + r, y0 + r]], 8)
    assert cells2.tolist() == [0, 1] and share2.tolist() == [0.75, 1.0]
    # a box off the field touches nothing
    assert box_coverage(GRID, [[100, 100, 101, 101]], 8)[0].size == 0
    # readings: miss + (1 - miss) * share
    s = _sensor(false_boxes_per_image=0.0, localisation_std_m=0.0, f1_peak=1.0, recall_from_f1="equal")
    one = np.array([0, 1])
    m = s.measure(_shot(10.0), np.zeros(GRID.n), np.random.default_rng(0), targets=[one])
    assert m.values[0] == 1.0 and m.values[1] == 1.0


def test_a_person_mostly_hidden_is_not_seen():
    s = _sensor(false_boxes_per_image=0.0, f1_peak=1.0, recall_from_f1="equal", min_visible_fraction=0.5)
    seen_two = np.setdiff1d(np.arange(GRID.n), TARGET[2:])      # 2 of its 6 cells visible: 1/3 < 1/2
    seen_three = np.setdiff1d(np.arange(GRID.n), TARGET[3:])    # 3 of 6: exactly half, seen
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert not (s.measure(_shot(10.0, seen_two), np.zeros(GRID.n), rng, targets=[TARGET]).values > 0.5).any()
        assert (s.measure(_shot(10.0, seen_three), np.zeros(GRID.n), rng, targets=[TARGET]).values > 0.5).any()


def test_cells_seen_counts_each_targets_cells_in_view():
    from ipp_gym.sensors import _cells_seen

    rng = np.random.default_rng(3)
    for _ in range(30):
        view = rng.choice(GRID.n, size=int(rng.integers(1, 400)), replace=False)   # unsorted
        targets = [rng.choice(GRID.n, size=int(rng.integers(0, 9)), replace=False) for _ in range(int(rng.integers(1, 8)))]
        seen, sizes = _cells_seen(view, targets, GRID.n)
        assert sizes == [len(t) for t in targets]
        assert seen == [int(np.isin(t, view).sum()) for t in targets]
    assert _cells_seen(np.arange(5), [np.zeros(0, dtype=int)], GRID.n) == ([0], [0])


def test_false_boxes_per_picture_do_not_grow_with_the_footprint():
    s = _sensor(false_boxes_per_image=0.5)
    cam = Camera()
    n = 3000
    counts = {}
    for h in (5.0, 15.0):
        hx, hy = cam.half_extent(h)
        cells = GRID.cells_in_rect((-hx, -hy), (hx, hy))
        rng = np.random.default_rng(2)
        counts[h] = np.mean([len(s.boxes(_shot(h, cells), rng, [])) for _ in range(n)])
        assert counts[h] == pytest.approx(0.5, abs=4 * np.sqrt(0.5 / n))
    # person-sized: the released code's 0.75 m x 2 m strip without targets; never above h_sat
    boxes = np.concatenate([s.boxes(_shot(10.0), np.random.default_rng(k), []) for k in range(200)])
    sides = np.sort(np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]], axis=1), axis=1)
    assert np.allclose(sides, [0.75, 2.0])
    assert all(len(s.boxes(_shot(20.0), np.random.default_rng(k), [])) == 0 for k in range(200))


def test_giant_boxes_only_without_the_size_filter():
    on = _sensor(false_boxes_per_image=0.0, giant_boxes_per_image=2.0)
    off = _sensor(false_boxes_per_image=0.0, giant_boxes_per_image=2.0, size_filter=False)
    b_on = [on.boxes(_shot(10.0), np.random.default_rng(k), []) for k in range(100)]
    b_off = np.concatenate([off.boxes(_shot(10.0), np.random.default_rng(k), []) for k in range(100)])
    assert sum(len(b) for b in b_on) == 0
    assert len(b_off) == pytest.approx(200, rel=0.3)
    sides = np.stack([b_off[:, 2] - b_off[:, 0], b_off[:, 3] - b_off[:, 1]], axis=1)
    assert sides.min() >= 4.0 and sides.max() <= 10.0   # all larger than removeGiants' 3 m


def test_seeded_and_needs_a_grid():
    inst = build("people_one_side", 0)
    shot = inst.sensor.shot(np.array([0.0, -9.0, 12.0]), inst.grid, inst.world, inst.obstacle_mask)
    draws = [inst.sensor.measure(shot, inst.truth, np.random.default_rng(s), targets=inst.target_cells).values
             for s in (5, 5, 6, 7, 8)]
    assert np.array_equal(draws[0], draws[1])
    assert any(not np.array_equal(draws[0], d) for d in draws[2:])
    with pytest.raises(ValueError, match="carries the grid"):
        inst.sensor.measure(Shot(shot.cells, 12.0), inst.truth, np.random.default_rng(0))


def test_scenario_sensor_types():
    from ipp_gym.config import ConfigError, load_scenario, with_overrides

    cfg = load_scenario("people_one_side")
    assert cfg.sensor.type == "objects" and isinstance(build(cfg, 0).sensor, ObjectSensor)
    assert load_scenario("green_blobs").sensor.type == "per_cell"
    per_cell = with_overrides(cfg, {"sensor": {"type": "per_cell"}})
    s = build(per_cell, 0).sensor
    assert type(s) is Sensor
    old = with_overrides(cfg, {"sensor": {"type": "simulated"}})   # the former name
    assert type(build(old, 0).sensor) is Sensor
    with pytest.raises(ConfigError, match=r"sensor\.type.*per_cell"):
        with_overrides(cfg, {"sensor": {"type": "objects", "measurement": "gaussian"}})
    with pytest.raises(ConfigError, match=r"sensor\.objects\.false_boxes_per_image"):
        with_overrides(cfg, {"sensor": {"objects": {"false_boxes_per_image": -1}}})


def test_ids_registered_before_the_detector_keep_the_per_cell_one():
    import gymnasium as gym

    import ipp_gym  # noqa: F401

    old = gym.make("ipp_gym/Search-v0").unwrapped
    new = gym.make("ipp_gym/Search-v1").unwrapped
    old.reset(seed=0)
    new.reset(seed=0)
    assert type(old._instance.sensor) is Sensor
    assert old._instance.config.objective.height_weight.center_m == 18.0
    assert isinstance(new._instance.sensor, ObjectSensor)
    assert new._instance.config.objective.height_weight.center_m == 10.0
    # a user's overrides do not lift the pin
    mine = gym.make("ipp_gym/SearchSafe-v1", overrides={"flight": {"budget_s": 60}}).unwrapped
    mine.reset(seed=0)
    assert type(mine._instance.sensor) is Sensor and mine._instance.budget_s == 60


# --------------------------------------------------------------------------- Fig. 5.9


def test_fig5_9_uniform_field_objective_peaks_at_16_1_m():
    """Eq. 5.8 with 5.9: h² N(h; 10, 7²) peaks where h² − 10h − 98 = 0, h = 5 + √123."""
    from ipp_gym.objectives import uniform_field_argmax, uniform_field_objective

    closed = 5.0 + np.sqrt(123.0)
    assert uniform_field_argmax(10.0, 7.0) == pytest.approx(closed) == pytest.approx(16.09, abs=0.005)
    hs = np.linspace(2.0, 26.0, 24001)
    assert hs[np.argmax(uniform_field_objective(hs, 10.0, 7.0))] == pytest.approx(closed, abs=1e-3)
    # the fit's own sigma_1 of 10 m would put it at the saturation height; the released 18 m above it
    assert uniform_field_argmax(10.0, 10.0) == pytest.approx(20.0)
    assert uniform_field_argmax(18.0, 7.0) > 20.0


def test_fig5_9_the_planner_objective_on_a_uniform_field():
    """The objective the planner scores (the acquisition view of one shot, weighted by the
    default HeightWeight) on a uniform prior over a field wide enough for every footprint:
    the best height is Fig. 5.9's 16.1 m, to the grid's resolution."""
    from ipp_gym.maps import GaussianProcessMap
    from ipp_gym.objectives import HeightWeight, Objective

    grid = Grid.from_extent((-20, 20), (-20, 20), 1.0)
    belief = GaussianProcessMap(grid)
    obj = Objective(type="acquisition", acquisition="ucb", height_weight=HeightWeight())
    assert (obj.height_weight.center_m, obj.height_weight.width_m) == (10.0, 7.0)
    sensor = Sensor()
    hs = np.arange(6.0, 24.01, 0.25)
    # a uniform unit acquisition field: every cell's UCB the same (the prior's mean and variance
    # are uniform), so the view is (cells in the footprint) x w(h)
    vals = [obj.acquisition_view(belief, [sensor.shot(np.array([0.0, 0.0, h]), grid)]) for h in hs]
    best = hs[int(np.argmax(vals))]
    assert abs(best - 16.09) <= 1.0, best


def test_the_released_weighting_is_an_agent_config():
    """The released code's N(h; 18, 7) stays runnable by name: agent ipp_released_weight
    lays it over the scenario's eq. 5.8 weighting, and it sends the planner higher."""
    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.envs import SearchEnv

    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    ctx = env.planning_context()
    released = agent_from_config(load_agent_config("ipp_released_weight"))
    ipp = agent_from_config(load_agent_config("ipp"))
    assert ctx.objective.height_weight.center_m == 10.0
    assert released.objective_for(ctx).height_weight.center_m == 18.0
    assert ipp.objective_for(ctx).height_weight.center_m == 10.0
