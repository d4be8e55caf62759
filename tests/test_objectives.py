import numpy as np
import pytest
from scipy.stats import norm

from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap
from ipp_gym.objectives import Objective, acquisition_values, collision_penalty, height_weight
from ipp_gym.sensors import GaussianNoise, InverseSensorModel, Measurement, Shot

GRID = Grid.from_extent((-6, 6), (-6, 6), 0.75)
NOISE = GaussianNoise()


def test_hard_and_logistic_penalties_match_3_7_and_3_8():
    r = 0.5
    assert collision_penalty([2.0, 0.6, 0.5], r, "hard") == 0.0
    assert collision_penalty([2.0, 0.49], r, "hard") == -1.0
    assert collision_penalty([0.3], r, "logistic") == pytest.approx(-1 + 0.8 * 0.3)
    assert collision_penalty([0.7], r, "logistic") == pytest.approx(1 / (1 + np.exp(-2.0)) - 1)
    assert collision_penalty([10.0], r, "logistic") == pytest.approx(0.0, abs=1e-30)
    assert collision_penalty([5.0, 0.2], r, "logistic") == pytest.approx(-0.84)  # the worst sample
    assert collision_penalty([np.nan], r, "hard") == -1.0


def test_acquisition_functions_closed_forms():
    mu = np.array([0.1, 0.5, 0.9, 0.2])
    var = np.array([1.0, 0.25, 0.04, 0.01])
    sd = np.sqrt(var)
    ucb = acquisition_values(mu, var, "ucb", kappa=1.0, cutoff=0.02)
    np.testing.assert_allclose(ucb, np.where(var >= 0.02, mu + sd, 0.0))
    best, xi = 0.9, -0.1
    z = (mu - best - xi) / sd
    np.testing.assert_allclose(acquisition_values(mu, var, "pi", xi=xi, best=best), np.where(var >= 0.02, norm.cdf(z), 0))
    z0 = (mu - best) / sd
    ei = sd * (z0 * norm.cdf(z0) + norm.pdf(z0))
    np.testing.assert_allclose(acquisition_values(mu, var, "ei", xi=0.0, best=best), np.where(var >= 0.02, ei, 0))


def test_height_weight_is_a_gaussian_density():
    h = np.linspace(-60, 100, 20001)
    w = np.array([height_weight(x, 18, 7) for x in h])
    assert np.trapezoid(w, h) == pytest.approx(1.0, rel=1e-6)
    assert h[np.argmax(w)] == pytest.approx(18, abs=0.01)


def test_sequential_variances_equal_predicted_updates():
    m = GaussianProcessMap(GRID, NOISE)
    m.update(Measurement(np.arange(30), np.zeros(30), 9.0))
    rng = np.random.default_rng(0)
    shots = [Shot(np.sort(rng.choice(GRID.n, 25, replace=False)), float(h)) for h in (5, 12, 20)]
    got = m.sequential_variances(shots)
    np.testing.assert_allclose(got[0], m.variance[shots[0].cells])
    for k in (1, 2):
        np.testing.assert_allclose(got[k], m.predicted(shots[:k]).variance[shots[k].cells], atol=1e-12)


def test_acquisition_view_discounts_repeated_looks_and_prefers_high_mean():
    m = GaussianProcessMap(GRID, NOISE)
    cells = np.arange(40, 80)
    obj = Objective(type="acquisition", acquisition="ucb", height_weight=None)
    once = obj.information(m, [Shot(cells, 10.0)])
    twice = obj.information(m, [Shot(cells, 10.0), Shot(cells, 10.0)])
    assert once < twice < 2 * once  # the second look pays only for what is left
    hot = m.copy()
    hot.update(Measurement(cells, np.ones(cells.size), 10.0))
    cold = m.copy()
    cold.update(Measurement(cells, np.zeros(cells.size), 10.0))
    assert obj.information(hot, [Shot(cells, 10.0)]) > obj.information(cold, [Shot(cells, 10.0)])


def test_objective_terms_and_combination():
    m = GaussianProcessMap(GRID, NOISE)
    shots = [Shot(np.arange(10, 50), 8.0)]
    obj = Objective(type="variance", penalty="hard")  # default k2 = 1e4
    terms = obj.score(m, shots, clearance=np.array([3.0, 2.0]), radius=0.5, flight_time_s=4.0)
    assert terms["information"] == pytest.approx(m.gain(shots))
    assert terms["collision"] == 0.0
    assert terms["total"] == pytest.approx(terms["information"] / 4.0)
    hit = obj.score(m, shots, clearance=np.array([3.0, 0.1]), radius=0.5, flight_time_s=4.0)
    assert hit["total"] == pytest.approx((hit["information"] - 1e4) / 4.0)
    assert hit["total"] < 0  # no amount of information pays for a collision here
    og = OccupancyGridMap(GRID, InverseSensorModel())
    assert Objective(type="entropy").information(og, shots) == pytest.approx(og.gain(shots))
    with pytest.raises(TypeError, match="variance objective needs a map whose uncertainty is variance"):
        obj.information(og, shots)
