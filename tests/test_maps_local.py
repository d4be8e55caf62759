"""The scalable GP map (``local_gp``, issue 15) against the dense GP it approximates.

Tolerances, measured on the thesis's world (people_one_side: 40 × 40 cells, the released
code's building) with the scenario's own sensor, 5 and 30 random looks, 5 seeds, at the
defaults (12-cell tiles, 6-cell halo): after 5 looks the largest error was 0.093 in a
cell's mean, 0.067 in a cell's variance (0.059 already in the prior, next to the building),
0.30 % in the trace, 1.3 % in a look's gain; after 30 looks 3e-4, 5e-7, 2e-7 %. The bounds
below are about 1.5 to 2 times those. A halo that covers the field is the dense map exactly.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from ipp_gym.config import ConfigError, load_scenario, with_overrides
from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap
from ipp_gym.maps_local import LocalGPMap, TileLayout
from ipp_gym.scenario import build
from ipp_gym.sensors import GaussianNoise, Measurement, Shot


def _pair(tile=12, halo=6, dtype="float64"):
    # the per-cell detector the tolerances above were measured with: the looks' poses are
    # drawn from the same generator as the readings, so the detector decides which looks
    # these are (the maps get the same readings whatever the detector)
    cfg = with_overrides(load_scenario("people_one_side"), {"sensor": {"type": "per_cell"}})
    local = with_overrides(cfg, {"map": {"type": "local_gp",
                                         "local_gp": {"tile_cells": tile, "halo_cells": halo, "dtype": dtype}}})
    return build(cfg, 0), build(local, 0)


def _looks(inst, rng, k):
    out = []
    while len(out) < k:
        pose = np.array([rng.uniform(-14, 14), rng.uniform(-14, 14), rng.uniform(3, 25)])
        shot = inst.sensor.shot(pose, inst.grid, inst.world, exclude=inst.obstacle_mask)
        if len(shot.cells):
            out.append((shot, inst.sensor.measure(shot, inst.truth, rng)))
    return out


def test_scenario_builds_the_local_map_with_the_dense_prior():
    dense, local = _pair()
    d, l = dense.new_belief(), local.new_belief()
    assert isinstance(l, LocalGPMap) and isinstance(d, GaussianProcessMap)
    far = ~np.isin(np.arange(d.grid.n), np.flatnonzero(dense.obstacle_mask))
    # away from the building the prior is the same stationary Matérn marginal
    assert np.allclose(l.variance[far].max(), d.signal_var)
    assert np.abs(l.variance - d.variance).max() < 0.1
    assert np.abs(l.mean - d.mean).max() < 0.02
    # inside the building the pseudo-readings pin it as in the dense map
    inside = dense.obstacle_mask
    assert np.allclose(l.mean[inside], d.mean[inside], atol=1e-3)


@pytest.mark.parametrize("k, tol_mean, tol_var, tol_trace", [(5, 0.15, 0.1, 0.01), (30, 0.01, 1e-4, 1e-4)])
def test_local_map_tracks_the_dense_map(k, tol_mean, tol_var, tol_trace):
    dense, local = _pair()
    for seed in range(3):
        rng = np.random.default_rng(seed)
        d, l = dense.new_belief(), local.new_belief()
        for shot, meas in _looks(dense, rng, k):
            g_d, g_l = d.gain([shot]), l.gain([shot])
            assert g_l == pytest.approx(g_d, rel=0.03)
            d.update(meas)
            l.update(meas)
        assert np.abs(l.mean - d.mean).max() < tol_mean
        assert np.abs(l.variance - d.variance).max() < tol_var
        assert abs(l.trace() - d.trace()) / d.trace() < tol_trace


def test_a_halo_covering_the_field_is_the_dense_map_exactly():
    dense, local = _pair(tile=20, halo=20)
    rng = np.random.default_rng(4)
    d, l = dense.new_belief(), local.new_belief()
    looks = _looks(dense, rng, 6)
    for shot, meas in looks:
        d.update(meas)
        l.update(meas)
    np.testing.assert_allclose(l.mean, d.mean, atol=1e-10)
    np.testing.assert_allclose(l.variance, d.variance, atol=1e-10)
    shots = [s for s, _ in looks[:3]]
    assert l.gain(shots) == pytest.approx(d.gain(shots), rel=1e-9)
    for a, b in zip(l.sequential_variances(shots), d.sequential_variances(shots)):
        np.testing.assert_allclose(a, b, atol=1e-10)


def test_gain_is_the_trace_drop_of_the_predicted_map():
    _, local = _pair()
    rng = np.random.default_rng(1)
    l = local.new_belief()
    looks = _looks(local, rng, 8)
    for _, meas in looks[:4]:
        l.update(meas)
    plan = [s for s, _ in looks[4:]] + [looks[0][0]]  # a repeated look is merged
    before = l.trace()
    after = l.predicted(plan).trace()
    assert l.gain(plan) == pytest.approx(before - after, rel=1e-9)
    assert l.trace() == before  # predicting changed nothing
    assert l.gain([]) == 0.0


@pytest.mark.parametrize("dtype, atol", [("float64", 1e-10), ("float32", 1e-4)])
def test_sequential_variances_are_the_predicted_maps_variances(dtype, atol):
    # float32 windows are read in float32 (the planner's hot path): within 1e-4 of σ² = 1.82
    _, local = _pair(dtype=dtype)
    rng = np.random.default_rng(2)
    l = local.new_belief()
    looks = _looks(local, rng, 12)
    for _, meas in looks[:2]:
        l.update(meas)
    # a plan along a path: overlapping looks, as a candidate's
    start = looks[2][0].pose
    plan = [local.sensor.shot(start + [1.5 * k, 0.8 * k, 0.3 * k], local.grid, local.world,
                              exclude=local.obstacle_mask) for k in range(8)]
    plan += [s for s, _ in looks[3:7]]
    seq = l.sequential_variances(plan)
    for k, (shot, var) in enumerate(zip(plan, seq)):
        expect = l.predicted(plan[:k]).variance[shot.cells] if k else l.variance[shot.cells]
        np.testing.assert_allclose(var, expect, atol=atol)


def test_copies_share_windows_but_not_updates():
    _, local = _pair(dtype="float32")
    rng = np.random.default_rng(3)
    l = local.new_belief()
    (_, m1), (_, m2) = _looks(local, rng, 2)
    l.update(m1)
    snap_mean, snap_var = l.mean.copy(), l.variance
    c = l.copy()
    c.update(m2)
    np.testing.assert_array_equal(l.mean, snap_mean)
    np.testing.assert_array_equal(l.variance, snap_var)
    assert not np.array_equal(c.mean, snap_mean)
    shared = [t for t in l._tiles if c._tiles[t] is l._tiles[t]]
    assert shared, "a copy shares the windows it did not change"
    # float32 storage: products stay float64
    assert all(cov.dtype == np.float32 for _, cov in l._tiles.values())
    assert l.mean.dtype == np.float64


def test_pickles():
    _, local = _pair()
    l = local.new_belief()
    l.update(_looks(local, np.random.default_rng(5), 1)[0][1])
    back = pickle.loads(pickle.dumps(l))
    np.testing.assert_array_equal(back.mean, l.mean)
    np.testing.assert_array_equal(back.variance, l.variance)


def test_a_field_of_160k_cells_costs_only_what_it_touches():
    grid = Grid(0.0, 0.0, 0.75, 400, 400)
    m = LocalGPMap(grid, noise=GaussianNoise())
    assert m.windows_stored == 0 and m.trace() == pytest.approx(grid.n * m.signal_var)
    cells = (np.arange(200, 210)[:, None] * 400 + np.arange(100, 115)[None, :]).ravel()
    m.update(Measurement(cells, np.ones(cells.size), 12.0))
    assert 1 <= m.windows_stored <= 9
    assert m.nbytes() < 40e6
    changed = np.flatnonzero(m.variance < m.signal_var - 1e-12)
    iy, ix = np.divmod(changed, 400)
    # a look changes cells no farther than a tile plus a halo from it
    assert iy.min() >= 200 - 18 and iy.max() < 210 + 18 and ix.min() >= 100 - 18 and ix.max() < 115 + 18
    assert m.gain([Shot(cells, 12.0)]) > 0


def test_one_cell_gain_closed_form():
    # one cell observed with noise r in an untouched window: its own variance drops by
    # σ⁴/(σ² + r), each neighbour j in its tile by k_j²/(σ² + r)
    grid = Grid(0.0, 0.0, 1.0, 24, 24)
    m = LocalGPMap(grid, noise=GaussianNoise(), tile_cells=24, halo_cells=0, dtype="float64")
    r = GaussianNoise().variance(10.0)
    c = 12 * 24 + 12
    ij = np.divmod(np.arange(grid.n), 24)
    d = np.hypot(ij[0] - 12, ij[1] - 12)
    from ipp_gym.maps import matern32
    k = matern32(d, m.length_cells, m.signal_var)
    assert m.gain([Shot(np.array([c]), 10.0)]) == pytest.approx(float(np.sum(k ** 2)) / (m.signal_var + r), rel=1e-10)


def test_layout_splits_cells_into_every_window_they_fall_in():
    grid = Grid(0.0, 0.0, 1.0, 30, 25)
    lay = TileLayout(grid, 8, 3)
    cells = np.arange(grid.n)
    parts = lay.split(cells)
    for t, (pos, local) in parts.items():
        win = lay.window(t)[4]
        np.testing.assert_array_equal(win[local], cells[pos])
    # every cell is in its owner's window, and in no more than 4 windows' halos (h <= T/2)
    owners = lay.owner(cells)
    for c in (0, 7, 8, 100, grid.n - 1):
        assert c in lay.window(int(owners[c]))[4]
    counts = np.zeros(grid.n, int)
    for pos, _ in parts.values():
        counts[pos] += 1
    assert counts.min() == 1 and counts.max() <= 4


@pytest.mark.parametrize("tile,halo", [(8, 2), (8, 3), (5, 4), (4, 0), (6, 6)])
def test_layout_split_matches_every_windows_own_cells(tile, halo):
    # the definition, window by window: a cell is in window t where layout.window(t) lists it;
    # the split (a per-cell table) must give those windows, their local indices, tiles in
    # increasing order and positions in input order, repeated cells included
    grid = Grid(0.0, 0.0, 1.0, 23, 17)
    lay = TileLayout(grid, tile, halo)
    rng = np.random.default_rng(tile * 10 + halo)
    cells = np.concatenate([rng.integers(0, grid.n, 200), [0, grid.n - 1, 5, 5]])
    want = {}
    for t in range(lay.n_tiles):
        win = lay.window(t)[4]
        where = np.flatnonzero(np.isin(cells, win))
        if where.size:
            want[t] = (where, np.searchsorted(win, cells[where]))
    got = lay.split(cells)
    assert list(got) == sorted(want)
    for t, (pos, local) in want.items():
        np.testing.assert_array_equal(got[t][0], pos)
        np.testing.assert_array_equal(got[t][1], local)
    assert got.keys() == lay._split_scan(cells).keys()
    assert lay.split(np.array([], dtype=int)) == {}


def test_bad_window_settings_are_named():
    cfg = load_scenario("people_one_side")
    with pytest.raises(ConfigError, match="halo_cells"):
        with_overrides(cfg, {"map": {"type": "local_gp", "local_gp": {"tile_cells": 4, "halo_cells": 6}}})
    with pytest.raises(ConfigError, match="dtype"):
        with_overrides(cfg, {"map": {"type": "local_gp", "local_gp": {"dtype": "float16"}}})
    with pytest.raises(ValueError, match="tile_cells"):
        LocalGPMap(Grid(0.0, 0.0, 1.0, 4, 4), tile_cells=0)


def test_a_dense_scenario_keeps_its_fingerprint():
    # the new map section is left out of a dense map's dump (trials keep their resume keys)
    cfg = load_scenario("people_one_side")
    assert "local_gp" not in cfg.map.model_dump()
    assert "local_gp" in with_overrides(cfg, {"map": {"type": "local_gp"}}).map.model_dump()


def _generator():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "make_large_field.py"
    spec = importlib.util.spec_from_file_location("make_large_field", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_large_field_yaml_is_its_generators_output():
    from ipp_gym.config import find_config

    gen = _generator()
    assert find_config("scenario", "large_field").read_text() == gen.render(0)


def test_large_field_builds_and_flies_a_step_on_the_local_map():
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.envs import SearchEnv

    inst = build("large_field", 0)
    assert inst.grid.shape == (400, 400) and inst.grid.n == 160_000
    assert len(inst.target_cells) == 50 and len(inst.world.obstacles) == 40
    assert inst.budget_s == 15_000
    assert not inst.obstacle_mask[np.concatenate(inst.target_cells)].any()
    env = SearchEnv("large_field")
    obs, info = env.reset(seed=0)
    belief = env.unwrapped._belief
    assert isinstance(belief, LocalGPMap) and belief.windows_stored == 0
    agent = make_agent("random")
    agent.reset(env.planning_context(), 0)
    before = belief.trace()
    obs, reward, term, trunc, info = env.step(agent.act(obs, env.planning_context()))
    assert np.isfinite(reward) and not term
    after = env.unwrapped._belief
    assert after.trace() < before and 0 < after.windows_stored < 200
    assert after.nbytes() < 600e6
