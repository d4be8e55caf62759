import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap, entropy, matern32, merge_shots
from ipp_gym.sensors import GaussianNoise, InverseSensorModel, Measurement, Shot

SMALL = Grid.from_extent((-3, 3), (-3, 3), 0.75)  # 8 x 8 = 64 cells
NOISE = GaussianNoise(a=1.0, b=0.05)


def dense_prior(grid, obstacle_mask=None, prior_mean=0.1, obstacle_prior=0.02, obstacle_noise=1e-4):
    k = matern32(grid.distance_matrix_cells(), np.exp(1.3), np.exp(0.6))
    mu = np.full(grid.n, prior_mean)
    if obstacle_mask is not None and obstacle_mask.any():
        mu, k = dense_kalman(mu, k, np.flatnonzero(obstacle_mask), np.full(obstacle_mask.sum(), obstacle_prior),
                             np.full(obstacle_mask.sum(), obstacle_noise))
    return mu, k


def dense_kalman(mu, p, idx, z, r):
    """The textbook update 4.2-4.3 with the dense selection matrix H."""
    h = np.zeros((len(idx), len(mu)))
    h[np.arange(len(idx)), idx] = 1.0
    s = h @ p @ h.T + np.diag(r)
    k = p @ h.T @ np.linalg.inv(s)
    return mu + k @ (z - h @ mu), p - k @ h @ p


def test_prior_matches_matern_and_building_cells_are_low():
    mask = np.zeros(SMALL.n, bool)
    mask[[27, 28, 35, 36]] = True
    m = GaussianProcessMap(SMALL, NOISE, obstacle_mask=mask)
    mu, p = dense_prior(SMALL, mask)
    np.testing.assert_allclose(m.covariance, p, atol=1e-10)
    np.testing.assert_allclose(m.mean, mu, atol=1e-10)
    assert np.all(m.mean[mask] < 0.03) and np.all(m.variance[mask] < 1e-3)
    # next to the building the mean and variance are lowered through the correlations (Fig. 3.2)
    assert m.mean[26] < m.mean[0] < 0.1
    assert m.variance[26] < m.variance[0] < np.exp(0.6)
    assert matern32(np.array([0.0]), 3.7, 1.82)[0] == pytest.approx(1.82)


def test_kalman_update_matches_dense_textbook_formula():
    rng = np.random.default_rng(0)
    m = GaussianProcessMap(SMALL, NOISE)
    mu, p = dense_prior(SMALL)
    for _ in range(6):
        idx = np.sort(rng.choice(SMALL.n, rng.integers(1, 20), replace=False))
        z = (rng.random(idx.size) < 0.3).astype(float)
        h = rng.uniform(2, 26)
        m.update(Measurement(idx, z, h))
        mu, p = dense_kalman(mu, p, idx, z, np.full(idx.size, NOISE.variance(h)))
        np.testing.assert_allclose(m.covariance, p, atol=1e-10, rtol=0)
        np.testing.assert_allclose(m.mean, mu, atol=1e-10, rtol=0)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.lists(st.integers(0, SMALL.n - 1), min_size=1, max_size=30, unique=True),
                          st.floats(0.5, 26.0)), min_size=1, max_size=12))
def test_covariance_stays_symmetric_positive_definite(looks):
    m = GaussianProcessMap(SMALL, NOISE, obstacle_mask=np.arange(SMALL.n) % 17 == 0)
    for cells, h in looks:
        m.update(Measurement(np.array(cells), np.ones(len(cells)), h))
        p = m.covariance
        assert np.array_equal(p, p.T)
        assert np.linalg.eigvalsh(p).min() > 0
        assert np.all(m.variance > 0)


def test_trace_gain_equals_sequential_updates():
    rng = np.random.default_rng(1)
    grid = Grid.from_extent((-7.5, 7.5), (-7.5, 7.5), 0.75)
    m = GaussianProcessMap(grid, NOISE)
    m.update(Measurement(np.arange(0, 60), np.zeros(60), 8.0))
    # overlapping shots: repeated looks of the same cells must be merged exactly
    shots = [Shot(np.sort(rng.choice(grid.n, 40, replace=False)), float(rng.uniform(2, 26))) for _ in range(5)]
    shots.append(Shot(shots[0].cells[:15], 3.0))
    seq = m.copy()
    before = seq.trace()
    for s in shots:
        seq.update(Measurement(s.cells, np.zeros(len(s.cells)), s.height))
    expect = before - seq.trace()
    assert m.gain(shots) == pytest.approx(expect, rel=1e-9)
    assert before - m.predicted(shots).trace() == pytest.approx(expect, rel=1e-9)
    np.testing.assert_allclose(m.predicted(shots).covariance, seq.covariance, atol=1e-10)
    # predicted updates leave the mean alone and never touch the original
    assert np.array_equal(m.predicted(shots).mean, m.mean)
    assert m.trace() == pytest.approx(before)


def test_merge_shots_adds_information():
    idx, r = merge_shots([Shot(np.array([1, 2]), 10.0), Shot(np.array([2, 3]), 20.0)], NOISE)
    assert idx.tolist() == [1, 2, 3]
    r10, r20 = NOISE.variance(10.0), NOISE.variance(20.0)
    np.testing.assert_allclose(r, [r10, 1 / (1 / r10 + 1 / r20), r20])


def test_copy_is_independent():
    m = GaussianProcessMap(SMALL, NOISE)
    c = m.copy()
    c.update(Measurement(np.array([0, 1]), np.array([1.0, 1.0]), 5.0))
    assert m.mean[0] == pytest.approx(0.1) and c.mean[0] > 0.1
    assert m.variance[0] > c.variance[0]


def test_occupancy_update_and_probabilities_in_unit_interval():
    model = InverseSensorModel()
    og = OccupancyGridMap(SMALL, model, prior_mean=0.1, clamp_logodds=6.0)
    assert np.allclose(og.mean, 0.1)
    og.update(Measurement(np.array([0, 1]), np.array([1.0, 0.0]), 15.0))
    l0 = np.log(0.1 / 0.9)
    assert og.logodds[0] == pytest.approx(l0 + np.log(0.95 / 0.05))
    assert og.logodds[1] == pytest.approx(l0 + np.log(0.2 / 0.8))  # "no target" lowers the belief
    rng = np.random.default_rng(0)
    for _ in range(200):
        cells = rng.choice(SMALL.n, 10, replace=False)
        og.update(Measurement(cells, (rng.random(10) < 0.5).astype(float), rng.uniform(0, 30)))
        p = og.mean
        assert np.all((p >= 0) & (p <= 1))
        assert np.all(np.abs(og.logodds) <= 6.0 + 1e-12)
    # beyond h_sat a reading changes nothing
    before = og.logodds.copy()
    og.update(Measurement(np.arange(5), np.ones(5), 26.0))
    assert np.array_equal(before, og.logodds)


def test_occupancy_predicted_uses_most_probable_reading_and_gain_is_entropy_drop():
    model = InverseSensorModel()
    og = OccupancyGridMap(SMALL, model, prior_mean=0.1)
    og.update(Measurement(np.array([5]), np.array([1.0]), 15.0))
    og.update(Measurement(np.array([5]), np.array([1.0]), 15.0))  # p(5) > 0.5 now
    assert og.mean[5] > 0.5
    shots = [Shot(np.array([4, 5, 6]), 12.0), Shot(np.array([5, 6]), 18.0)]
    pred = og.predicted(shots)
    assert pred.mean[5] > og.mean[5]           # predicted detection
    assert pred.mean[4] < og.mean[4]           # predicted miss
    gain = og.gain(shots)
    assert gain == pytest.approx(og.total_uncertainty() - pred.total_uncertainty(), rel=1e-12)
    assert entropy(np.array([0.5]))[0] == pytest.approx(np.log(2))


def test_obstacle_prior_in_og():
    mask = np.zeros(SMALL.n, bool)
    mask[3] = True
    og = OccupancyGridMap(SMALL, InverseSensorModel(), prior_mean=0.1, obstacle_mask=mask, obstacle_prior=0.02)
    assert og.mean[3] == pytest.approx(0.02) and og.mean[2] == pytest.approx(0.1)


def test_the_speed_benchmarks_dense_yardsticks_are_the_same_kalman_update():
    """experiments.speed times the index-form update against the dense formula in its
    cheapest order and in the textbook order: all three must be the same update."""
    from ipp_gym.experiments.speed import _dense_update, _dense_update_naive
    from ipp_gym.grid import Grid
    from ipp_gym.maps import GaussianProcessMap
    from ipp_gym.sensors import GaussianNoise, Measurement

    grid = Grid.from_extent((-3, 3), (-3, 3), 0.75)
    gp = GaussianProcessMap(grid, GaussianNoise(a=1.0, b=0.05), prior_mean=0.1)
    rng = np.random.default_rng(3)
    idx = np.sort(rng.choice(grid.n, 12, replace=False))
    z = (rng.random(12) < 0.3).astype(float)
    r = np.full(12, gp.noise.variance(9.0))
    mu0, p0 = gp.mean.copy(), gp.covariance.copy()
    gp.update(Measurement(idx, z, 9.0))
    for form in (_dense_update, _dense_update_naive):
        mu, p = form(mu0, p0, idx, z, r)
        assert np.allclose(mu, gp.mean, atol=1e-10) and np.allclose(p, gp.covariance, atol=1e-10), form.__name__


def test_occupancy_mean_and_entropy_follow_every_change_of_the_log_odds():
    """The grid computes mean and entropy once per state; a change through ``update``, a
    prediction or an assigned ``logodds`` is seen, and the arrays handed out are the caller's."""
    grid = Grid.from_extent((-5, 5), (-5, 5), 1.0)
    m = OccupancyGridMap(grid, prior_mean=0.1)
    before = m.mean
    before[:] = 0.9  # the caller's copy
    np.testing.assert_allclose(m.mean, 0.1)
    with pytest.raises(ValueError, match="read-only"):
        m.logodds[3] = 2.0  # a read-only view: the cache cannot miss a change
    values = m.logodds.copy()
    values[3] = 2.0
    m.logodds = values
    assert np.isclose(m.mean[3], 1 / (1 + np.exp(-2.0)))
    assert np.isclose(m.total_uncertainty(), entropy(m.mean).sum())
    model = InverseSensorModel()
    m.update(Measurement(np.array([3, 4]), np.array([1.0, 1.0]), model.h_opt_m, classifier=model))
    assert m.mean[4] > 0.1 and m.mean[3] > 1 / (1 + np.exp(-2.0))
    np.testing.assert_allclose(m.uncertainty, entropy(m.mean))
    c = m.copy()
    c.logodds = np.where(np.arange(grid.n) == 0, 4.0, c.logodds)
    assert m.mean[0] < 0.2 < c.mean[0]
    p = m.predicted([Shot(np.array([5, 6]), model.h_opt_m, classifier=model)])
    assert p.mean[5] != m.mean[5] and np.array_equal(p.uncertainty, entropy(p.mean))
    with pytest.raises(ValueError, match="logodds"):
        m.logodds = np.zeros(3)


def test_float32_covariance_tracks_the_float64_map_and_keeps_its_precision():
    """``dtype="float32"`` (the learnable -v1 ids): the same Kalman filter in single
    precision. Over a run of looks of an episode's size its mean, variances, trace and gain
    stay within single-precision rounding of the float64 map's; the storage stays float32
    through updates, copies, predictions and pickling, and what it reports is float64."""
    import pickle

    rng = np.random.default_rng(7)
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)  # 40 x 40, the thesis field
    mask = np.zeros(grid.n, bool)
    mask[np.ravel_multi_index((np.arange(18, 22)[:, None], np.arange(18, 22)), grid.shape).ravel()] = True
    m64 = GaussianProcessMap(grid, NOISE, obstacle_mask=mask)
    m32 = GaussianProcessMap(grid, NOISE, obstacle_mask=mask, dtype="float32")
    assert (m64.dtype, m32.dtype) == ("float64", "float32")
    # the prior and its obstacle pinning are the float64 ones, rounded once
    np.testing.assert_array_equal(m32.variance, np.diag(m64.covariance).astype(np.float32).astype(float))
    for _ in range(40):
        x, y = rng.integers(0, grid.nx - 16, size=2)
        idx = np.sort(np.ravel_multi_index((np.arange(y, y + 16)[:, None], np.arange(x, x + 16)), grid.shape).ravel())
        z = (rng.random(idx.size) < 0.2).astype(float)
        h = float(rng.uniform(3, 25))
        m64.update(Measurement(idx, z, h))
        m32.update(Measurement(idx, z, h))
    assert m32._cov.dtype == np.float32 and m32.variance.dtype == np.float64 and m32.mean.dtype == np.float64
    np.testing.assert_allclose(m32.mean, m64.mean, rtol=0, atol=5e-5)
    np.testing.assert_allclose(m32.variance, m64.variance, rtol=0, atol=2e-5)
    assert m32.trace() == pytest.approx(m64.trace(), rel=1e-6)
    assert np.all(m32.variance > 0)
    shots = [Shot(np.arange(300, 420), 12.0), Shot(np.arange(380, 500), 20.0)]
    assert m32.gain(shots) == pytest.approx(m64.gain(shots), rel=1e-4)
    for a, b in zip(m32.sequential_variances(shots), m64.sequential_variances(shots)):
        assert a.dtype == np.float64
        np.testing.assert_allclose(a, b, rtol=0, atol=2e-5)
    assert m32.predicted(shots)._cov.dtype == np.float32 and m32.copy()._cov.dtype == np.float32
    twin = pickle.loads(pickle.dumps(m32))
    assert twin._cov.dtype == np.float32 and np.array_equal(twin.covariance, m32.covariance)
    assert twin.covariance.dtype == np.float64
    assert len(pickle.dumps(m32)) < 0.6 * len(pickle.dumps(m64))  # half the bytes


def test_gp_dtype_is_checked_by_the_map_and_the_scenario():
    with pytest.raises(ValueError, match="dtype"):
        GaussianProcessMap(SMALL, NOISE, dtype="float16")
    from ipp_gym.config import load_scenario, with_overrides
    from ipp_gym.configio import ConfigError

    with pytest.raises(ConfigError, match=r"map\.gp\.dtype"):
        with_overrides(load_scenario("people_one_side"), {"map": {"gp": {"dtype": "half"}}})


def test_occupancy_cache_follows_updates_cell_by_cell_bit_for_bit():
    """An update refreshes the cached mean and entropy on its cells only; they must equal,
    bit for bit, what the grid computes from its log-odds afresh (and a copy keeps its own)."""
    rng = np.random.default_rng(3)
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    model = InverseSensorModel()
    m = OccupancyGridMap(grid, model, prior_mean=0.1)
    m.total_uncertainty(), m.trace()  # fill the cache
    twin = m.copy()
    for k in range(60):
        cells = np.sort(rng.choice(grid.n, int(rng.integers(1, 300)), replace=False))
        if k % 7 == 3:
            cells = np.concatenate([cells, cells[:5]])  # a cell listed twice: added twice
        m.update(Measurement(cells, (rng.random(cells.size) < 0.3).astype(float), float(rng.uniform(2, 30)),
                             classifier=model))
        fresh = OccupancyGridMap(grid, model, prior_mean=0.1)
        fresh.logodds = m.logodds
        assert m.mean.tobytes() == fresh.mean.tobytes()
        assert m.uncertainty.tobytes() == fresh.uncertainty.tobytes()
        assert m.total_uncertainty() == fresh.total_uncertainty()
        assert m.trace() == fresh.trace()
    np.testing.assert_array_equal(twin.mean, OccupancyGridMap(grid, model, prior_mean=0.1).mean)
