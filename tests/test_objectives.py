import math
import numpy as np
import pytest
from scipy.stats import norm

from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap
from ipp_gym.flight import CONTACT_DT_S
from ipp_gym.objectives import (Objective, acquisition_values, collision_penalty, height_weight, penalty_sample_indices,
                                released_collision_penalty, released_sample_penalty)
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
    obj = Objective(type="variance", penalty="hard", penalty_aggregate="worst")  # k2 = 1e4
    terms = obj.score(m, shots, clearance=np.array([3.0, 2.0]), radius=0.5, flight_time_s=4.0)
    assert terms["information"] == pytest.approx(m.gain(shots))
    assert terms["collision"] == 0.0
    assert terms["total"] == pytest.approx(terms["information"] / 4.0)
    hit = obj.score(m, shots, clearance=np.array([3.0, 0.1]), radius=0.5, flight_time_s=4.0)
    assert hit["total"] == pytest.approx((hit["information"] - 1e4) / 4.0)
    assert hit["total"] < 0  # no amount of information pays for a collision here
    released = Objective(type="variance", penalty="hard")  # the default: 25 per 4 Hz sample
    assert released.penalty_aggregate == "released" and released.collision_weight == 25.0
    assert released.score(m, shots, clearance=np.array([3.0, 0.1]), radius=0.5, flight_time_s=4.0)["collision"] == 0.0
    hit = released.score(m, shots, clearance=np.array([0.1, 3.0]), radius=0.5, flight_time_s=4.0)  # t = 0 is a 4 Hz sample
    assert hit["collision"] == -1.0 and hit["total"] == pytest.approx((hit["information"] - 25.0) / 4.0)
    og = OccupancyGridMap(GRID, InverseSensorModel())
    assert Objective(type="entropy").information(og, shots) == pytest.approx(og.gain(shots))
    with pytest.raises(TypeError, match="variance objective needs a map whose uncertainty is variance"):
        obj.information(og, shots)


# ------------------------------------------------------------- collision penalty aggregation

def _old_collision_penalty(clearance, radius, kind="hard"):
    """The worst-sample penalty as it was before the released aggregation was added,
    written sample by sample (3.7: -1 below the radius; 3.8: -1 + 0.8 d below it, the
    logistic tail above it; NaN counts as a contact)."""
    worst = 0.0
    for d in map(float, clearance):
        if math.isnan(d):
            value = -1.0
        elif kind == "hard":
            value = -1.0 if d < radius else 0.0
        elif kind == "logistic":
            value = -1.0 + 0.8 * d if d <= radius else 1.0 / (1.0 + math.exp(-10.0 * (d - radius))) - 1.0
        else:
            raise ValueError(kind)
        worst = min(worst, value)
    return worst


def _obstacle_cost(dist, kind):
    """tmPlanner::obstacleCost of the released code (tmplanner.cpp), radius 0.5 m."""
    if kind == "logistic":
        return -25 + 20 * dist if dist <= 0 else 25 / (1 + np.exp(-10 * (dist - 0.5))) - 25
    return 0.0 if dist > 0.5 else -25.0


def test_worst_aggregate_is_the_old_penalty_bit_for_bit():
    rng = np.random.default_rng(7)
    m = GaussianProcessMap(GRID, NOISE)
    for trial in range(300):
        n = int(rng.integers(0, 60))
        d = rng.normal(1.0, 1.5, n)
        if n and trial % 3 == 0:
            d[rng.integers(0, n)] = 0.5  # exactly the radius
        if n and trial % 7 == 0:
            d[rng.integers(0, n)] = np.nan
        for kind in ("hard", "logistic"):
            old = _old_collision_penalty(d, 0.5, kind)
            assert collision_penalty(d, 0.5, kind) == pytest.approx(old, rel=1e-12, abs=1e-15)
            obj = Objective(type="variance", penalty=kind, penalty_aggregate="worst")
            assert obj.collision(d, 0.5) == collision_penalty(d, 0.5, kind)
            info, t = float(rng.uniform(0, 3000)), float(rng.uniform(0.5, 20))
            got = obj.score(m, [], d, 0.5, t, information=info)["total"]
            assert got == pytest.approx((1.0 * info + 1.0e4 * old) / max(t, 1.0), rel=1e-12, abs=1e-9)


def test_released_samples_at_4_hz_from_the_clearance_spacing():
    assert CONTACT_DT_S == 0.05  # every 5th clearance sample is on the 4 Hz grid
    np.testing.assert_array_equal(penalty_sample_indices(41, 4.0), np.arange(0, 41, 5))
    np.testing.assert_array_equal(penalty_sample_indices(44, 4.0), np.arange(0, 44, 5))
    np.testing.assert_array_equal(penalty_sample_indices(3, 4.0), [0])
    np.testing.assert_array_equal(penalty_sample_indices(6, 40.0), np.arange(6))  # finer than the samples: all
    np.testing.assert_array_equal(penalty_sample_indices(21, 3.0), [0, 7, 13, 20])  # nearest to k/3 s
    assert penalty_sample_indices(0, 4.0).size == 0
    with pytest.raises(ValueError):
        Objective(penalty_rate_hz=0.0)


def test_released_hard_penalty_is_minus_25_per_4_hz_sample_inside():
    r = 0.5
    d = np.full(201, 3.0)  # a 10 s flight's clearance samples, 0.05 s apart
    d[40:100] = -0.2  # 3 s inside: 4 Hz samples at indices 40, 45, ..., 95 -> 12
    d[103] = 0.1  # close between two 4 Hz samples: not counted
    assert released_collision_penalty(d, r, "hard") == -12.0
    obj = Objective(type="variance", penalty="hard")
    assert obj.collision(d, r) == -12.0
    m = GaussianProcessMap(GRID, NOISE)
    terms = obj.score(m, [], d, r, 10.0)
    assert terms["total"] == pytest.approx(-25.0 * 12 / 10.0)
    assert terms["total"] == pytest.approx(sum(_obstacle_cost(x, "hard") for x in d[::5]) / 10.0)
    # d = r counts in the released code (dist > 0.5 is free), not in 3.7's worst form
    assert released_collision_penalty([r], r, "hard") == -1.0 and collision_penalty([r], r, "hard") == 0.0
    assert released_collision_penalty([np.nan, 2.0], r, "hard") == -1.0
    assert released_collision_penalty([], r, "hard") == 0.0


def test_released_logistic_linear_inside_only_and_tail_outside():
    r = 0.5
    for x in (-0.3, -1.0, 0.0):  # inside the obstacle: the linear part, -25 + 20 d
        assert released_sample_penalty([x], r, "logistic")[0] == pytest.approx(-1 + 0.8 * x)
        assert 25 * released_sample_penalty([x], r, "logistic")[0] == pytest.approx(_obstacle_cost(x, "logistic"))
    for x in (0.05, 0.3, 0.5, 0.7, 1.5):  # outside, also within r: the logistic tail
        tail = 1 / (1 + np.exp(-10 * (x - r))) - 1
        assert released_sample_penalty([x], r, "logistic")[0] == pytest.approx(tail)
        assert 25 * tail == pytest.approx(_obstacle_cost(x, "logistic"))
    assert collision_penalty([0.3], r, "logistic") == pytest.approx(-1 + 0.8 * 0.3)  # 3.8 (worst) differs there
    assert released_sample_penalty([0.5], r, "logistic")[0] == pytest.approx(-0.5)
    assert released_sample_penalty([10.0], r, "logistic")[0] == 0.0  # the tail rounds to 0 far out
    assert released_sample_penalty([np.nan], r, "logistic")[0] == -1.0
    d = np.full(41, 10.0)
    d[[0, 5, 10, 12]] = [-0.3, 0.3, 0.7, -2.0]  # index 12 is not on the 4 Hz grid
    want = (-1 + 0.8 * -0.3) + (1 / (1 + np.exp(2.0)) - 1) + (1 / (1 + np.exp(-2.0)) - 1)
    assert released_collision_penalty(d, r, "logistic") == pytest.approx(want)
    obj = Objective(type="variance", penalty="logistic")
    total = obj.score(GaussianProcessMap(GRID, NOISE), [], d, r, 2.0)["total"]
    assert total == pytest.approx(sum(_obstacle_cost(x, "logistic") for x in d[::5]) / 2.0)


def test_contact_overrides_in_both_aggregations():
    m = GaussianProcessMap(GRID, NOISE)
    r = 0.5
    d = np.full(23, 2.0)
    d[-1] = 0.3  # the contact's sample, index 22: between the 4 Hz samples 20 and 25
    for agg, k2 in (("released", 25.0), ("worst", 1.0e4)):
        hard = Objective(type="variance", penalty="hard", penalty_aggregate=agg)
        plain = hard.score(m, [], d, r, 1.1)["collision"]
        assert plain == (0.0 if agg == "released" else -1.0)
        hit = hard.score(m, [], d, r, 1.1, contact="obstacle")
        assert hit["collision"] == -1.0 and hit["total"] == pytest.approx(-k2 / 1.1)  # one sample's worth
        inside = np.full(41, -0.1)
        assert hard.score(m, [], inside, r, 2.0, contact="obstacle")["collision"] == (-9.0 if agg == "released" else -1.0)
        logistic = Objective(type="variance", penalty="logistic", penalty_aggregate=agg)
        base = logistic.score(m, [], d, r, 1.1)["collision"]
        assert logistic.score(m, [], d, r, 1.1, contact="obstacle")["collision"] == base  # the samples only
        mate = logistic.score(m, [], d, r, 1.1, contact="teammate")["collision"]
        assert mate == pytest.approx(min(base, -1.0)) and mate <= -1.0  # at least one sample at zero clearance


def test_collision_dominance_on_the_thesis_grid():
    """Does a plan through an obstacle score below any collision-free plan, for information
    up to the thesis grid's GP prior trace (~2900) over a ~10 s flight? With the worst form
    (k2 = 1e4) yes; with the released weight 25 per 4 Hz sample, no: even a 10 s flight with
    all 41 of its 4 Hz samples inside (-1025) is outweighed by O > 1025, and one colliding
    sample by O > 25 (plans' variance gains there are hundreds: the released code relies on
    re-planning until isCollisionFreeTrajectory instead)."""
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)  # the thesis's 30 m x 30 m, 0.75 m grid
    prior = GaussianProcessMap(grid, NOISE).total_uncertainty()
    assert 2800 < prior < 3000
    m = GaussianProcessMap(GRID, NOISE)
    t = 10.0
    free = np.full(201, 3.0)
    through = np.full(201, -0.5)  # the whole 10 s flight inside an obstacle
    grazing = free.copy()
    grazing[100] = 0.2  # one 4 Hz sample within the radius
    worst = Objective(type="variance", penalty_aggregate="worst")
    assert worst.score(m, [], through, 0.5, t, information=prior)["total"] < worst.score(m, [], free, 0.5, t,
                                                                                           information=0.0)["total"]
    released = Objective(type="variance")
    assert released.collision(through, 0.5) == -41.0
    best_colliding = released.score(m, [], through, 0.5, t, information=prior)["total"]
    worst_free = released.score(m, [], free, 0.5, t, information=0.0)["total"]
    assert best_colliding == pytest.approx((prior - 25 * 41) / t) and best_colliding > worst_free  # does not hold
    assert released.score(m, [], grazing, 0.5, t, information=26.0)["total"] > worst_free
    # break-even: k colliding samples outweigh O only for k > O / 25, ~117 samples (29 s) at O = prior
    assert int(np.floor(prior / 25.0)) + 1 == 117
