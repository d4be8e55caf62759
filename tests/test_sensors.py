import numpy as np
import pytest

from ipp_gym.geometry import Bounds, Box
from ipp_gym.grid import Grid
from ipp_gym.sensors import Camera, GaussianNoise, InverseSensorModel, Sensor, Shot
from ipp_gym.world import World

GRID = Grid.from_extent((-15, 15), (-15, 15), 0.75)


@pytest.mark.parametrize("h", [6.0, 13.0])
def test_footprint_size_matches_2h_tan_half_fov(h):
    cam = Camera((45.0, 60.0))
    pose = np.array([0.0, 0.0, h])
    cells = cam.footprint(pose, GRID)
    wx = 2 * h * np.tan(np.deg2rad(22.5))
    wy = 2 * h * np.tan(np.deg2rad(30.0))
    c = GRID.centers[cells]
    # every centre is inside the rectangle and the count matches the centres' lattice count
    assert np.all(np.abs(c[:, 0]) <= wx / 2 + 1e-9) and np.all(np.abs(c[:, 1]) <= wy / 2 + 1e-9)
    xs = GRID.x_min + (np.arange(GRID.nx) + 0.5) * 0.75
    ys = GRID.y_min + (np.arange(GRID.ny) + 0.5) * 0.75
    expect = np.sum(np.abs(xs) <= wx / 2) * np.sum(np.abs(ys) <= wy / 2)
    assert len(cells) == expect
    # and the covered area tracks the footprint area to within one cell row/column
    area = len(cells) * 0.75**2
    assert abs(area - wx * wy) <= 0.75 * (wx + wy) + 0.75**2


def test_footprint_clipped_at_edge_and_excludes_hidden_and_building_cells():
    cam = Camera()
    edge = cam.footprint([14.5, 14.5, 10.0], GRID)
    assert len(edge) > 0 and np.all(GRID.centers[edge] <= 15)
    w = World(Bounds(-15, 15, -15, 15, 26), (Box([0, 0, 13], [4, 4, 26]),))
    under = w.obstacle_mask(GRID.centers)
    cells = cam.footprint([-3.0, 0.0, 12.0], GRID, w, exclude=under)
    full = cam.footprint([-3.0, 0.0, 12.0], GRID)
    assert len(cells) < len(full)
    assert not under[cells].any()
    # every kept cell is visible by the exact segment test, every dropped non-building cell hidden
    dropped = np.setdiff1d(full, cells)
    dropped = dropped[~under[dropped]]
    o = np.array([[-3.0, 0.0, 12.0]])
    assert not w.segments_blocked(np.repeat(o, len(cells), 0), GRID.centers3d[cells] + [0, 0, 1e-6]).any()
    assert w.segments_blocked(np.repeat(o, len(dropped), 0), GRID.centers3d[dropped] + [0, 0, 1e-6]).all()


def test_noise_curve():
    n = GaussianNoise(a=1.0, b=0.05)
    assert n.variance(0.0) == pytest.approx(1e-9)
    assert n.variance(10.0) == pytest.approx(1 - np.exp(-0.5))
    assert n.variance(1000.0) == pytest.approx(1.0)
    h = np.linspace(0.1, 26, 50)
    assert np.all(np.diff(n.variance(h)) > 0)


def test_inverse_model_at_h_opt_and_beyond_h_sat():
    m = InverseSensorModel(p_max=0.95, p_min=0.2, h_opt_m=15, sigma_m=20, h_sat_m=25.5)
    assert m.p_target_given_detection(15.0) == pytest.approx(0.95)
    assert m.p_target_given_miss(15.0) == pytest.approx(0.2)
    assert m.p_target_given_detection(26.0) == 0.5
    assert m.p_target_given_miss(30.0) == 0.5
    g = np.exp(-0.5 * (5 / 20) ** 2)
    assert m.p_target_given_detection(10.0) == pytest.approx(0.95 * g)
    assert m.p_target_given_miss(10.0) == pytest.approx(1 - 0.8 * g)
    # The lab model 7.1-7.2 is the same form.
    lab = InverseSensorModel(p_max=0.95, p_min=0.3, h_opt_m=0.6, sigma_m=0.75, h_sat_m=1.0)
    assert lab.p_target_given_miss(0.6) == pytest.approx(0.3)
    assert lab.p_target_given_detection(1.2) == 0.5


def test_forward_rates_agree_with_inverse_model():
    m = InverseSensorModel()
    h = np.linspace(2, 25, 40)
    a, b = m.forward_rates(h)
    p1 = m.p_target_given_detection(h)
    p0 = m.p_target_given_miss(h)
    np.testing.assert_allclose(a / (a + b), p1, rtol=1e-12)
    np.testing.assert_allclose((1 - a) / (2 - a - b), p0, rtol=1e-12)
    a15, b15 = m.forward_rates(15.0)
    assert float(a15) == pytest.approx(0.76) and float(b15) == pytest.approx(0.04)
    a_sat, b_sat = m.forward_rates(26.0)
    assert float(a_sat) == 0.0 and float(b_sat) == 0.0
    bad = InverseSensorModel(p_max=0.6, p_min=0.2, h_opt_m=15, sigma_m=2, h_sat_m=25.5)
    with pytest.raises(ValueError, match="no forward model"):
        bad.forward_rates(5.0)
    assert bad.admits_forward_model(np.linspace(2, 26, 100))[0] is False


def test_simulated_detections_match_forward_rates():
    s = Sensor()
    truth = np.zeros(GRID.n)
    truth[: GRID.n // 2] = 1.0
    rng = np.random.default_rng(0)
    shot = Shot(np.arange(GRID.n), 15.0)
    hits = np.zeros(GRID.n)
    for _ in range(200):
        hits += s.measure(shot, truth, rng).values
    a, b = s.classifier.forward_rates(15.0)
    assert hits[: GRID.n // 2].mean() / 200 == pytest.approx(float(a), abs=0.01)
    assert hits[GRID.n // 2 :].mean() / 200 == pytest.approx(float(b), abs=0.01)
    # seeded: the same generator state gives the same readings
    r1 = s.measure(shot, truth, np.random.default_rng(7)).values
    r2 = s.measure(shot, truth, np.random.default_rng(7)).values
    assert np.array_equal(r1, r2)


def test_gaussian_measurement_noise_level():
    s = Sensor(measurement="gaussian", noise=GaussianNoise(a=0.05, b=0.2))
    truth = np.full(GRID.n, 0.3)
    vals = s.measure(Shot(np.arange(GRID.n), 10.0), truth, np.random.default_rng(1)).values
    assert vals.mean() == pytest.approx(0.3, abs=0.02)
    assert vals.var() == pytest.approx(0.05 * (1 - np.exp(-2.0)), rel=0.1)


def test_one_height_rates_are_the_array_rates_bit_for_bit():
    """forward_rates and the inverse model at one height (the env's every look) run in
    float64 scalars: the same bits as the array evaluation, at every height, for the
    default model, the YOLO fit and a blind one; a bad model raises the same error."""
    from ipp_gym.sensors import YOLO_FIT

    heights = np.concatenate([np.linspace(0, 40, 401), [-0.0, 10.0, 15.0, 20.0, 25.5, np.nextafter(25.5, 0)]])
    for model in (InverseSensorModel(), InverseSensorModel(**YOLO_FIT), InverseSensorModel(h_sat_m=12.0)):
        a_arr, b_arr = model.forward_rates(heights)
        p1_arr, p0_arr = model.p_target_given_detection(heights), model.p_target_given_miss(heights)
        for k, h in enumerate(heights):
            a, b = model.forward_rates(h)
            assert (np.float64(a).tobytes(), np.float64(b).tobytes()) == (a_arr[k].tobytes(), b_arr[k].tobytes())
            p1, p0 = model._p1p0_at(h)
            assert (np.float64(p1).tobytes(), np.float64(p0).tobytes()) == (p1_arr[k].tobytes(), p0_arr[k].tobytes())
    bad = InverseSensorModel(p_max=0.4)
    with pytest.raises(ValueError, match="no forward model"):
        bad.forward_rates(10.0)
    with pytest.raises(ValueError, match="no forward model"):
        bad.forward_rates(np.array([10.0]))
