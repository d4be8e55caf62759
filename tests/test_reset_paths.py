"""The reset path's shortcuts (issue 29) give the numbers of the computation they skip.

A procedural env's reset draws a world and pins the learning map's prior under its
buildings. Three shortcuts make it cheaper without changing a number: grids are shared
values (``Grid.from_extent``), a target's cells are found by bisection on the lattice
(``rect_cells``), and the pinned prior of a tile is read back when a window's obstacle
pattern recurs (``maps_local._PINNED``). Each is checked here against the direct form.
"""

from __future__ import annotations

import numpy as np
import pytest

import ipp_gym.maps_local as ml
from ipp_gym.config import load_scenario, with_overrides
from ipp_gym.grid import Grid
from ipp_gym.scenario import build, rect_cells


def _rect_cells_by_mask(grid: Grid, lo, hi) -> np.ndarray:
    """The direct form: every centre compared against the half-open rectangle."""
    eps = 1e-9
    xs, ys = grid.center_axes
    cols = np.flatnonzero((xs >= lo[0] - eps) & (xs < hi[0] - eps))
    rows = np.flatnonzero((ys >= lo[1] - eps) & (ys < hi[1] - eps))
    return (rows[:, None] * grid.nx + cols[None, :]).ravel()


def test_rect_cells_is_the_centre_test_on_and_off_the_lattice():
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    xs, ys = grid.center_axes
    rng = np.random.default_rng(0)
    cases = []
    for _ in range(400):  # anywhere, partly or wholly off the field, empty
        lo = rng.uniform(-17, 17, 2)
        cases.append((lo, lo + rng.uniform(-1, 6, 2)))
    for _ in range(400):  # corners on a centre, a hair either side of one (the eps edge)
        i, j = rng.integers(0, 40, 2)
        d = rng.choice([0.0, 1e-9, -1e-9, 2e-9, -2e-9, 1e-12], 2)
        lo = np.array([xs[i], ys[j]]) + d
        cases.append((lo, lo + rng.integers(0, 6, 2) * 0.75 + rng.choice([0.0, 1e-9, -1e-9], 2)))
    for lo, hi in cases:
        got, want = rect_cells(grid, lo, hi), _rect_cells_by_mask(grid, lo, hi)
        assert got.dtype == want.dtype and np.array_equal(got, want), (lo, hi)


def test_grids_are_shared_values():
    a = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    b = Grid.from_extent([-15.0, 15.0], (-15, 15.0), 0.75)
    assert a is b
    c = Grid.from_extent((-15, 15), (-15, 15), 1.0)
    assert c is not a and c != a
    assert not a.centers.flags.writeable  # shared: nobody may write into its arrays


def _procedural_learning(seed: int):
    cfg = with_overrides(load_scenario("procedural_search"), {"map": {"type": "local_gp", "local_gp": {
        "tile_cells": 8, "halo_cells": 2, "dtype": "float32", "compute": "float32"}}})
    return build(cfg, seed)


def _pinned_prior(inst, clear: bool):
    if clear:
        ml._PINNED.clear()
    b = inst.new_belief() if not clear else type(inst.new_belief()).from_config(
        inst.config.map, inst.grid, inst.obstacle_mask)
    return b.mean.copy(), b.variance


def test_pinned_prior_read_back_is_the_one_computed():
    """Every world's prior from a warm pattern cache equals it computed afresh, bit for bit,
    and the cache is used (a repeated world is all hits)."""
    insts = [_procedural_learning(s) for s in range(40)]
    cold = []
    for inst in insts:
        ml._PINNED.clear()
        cold.append(_pinned_prior(inst, clear=True))
    ml._PINNED.clear()
    for inst in insts:  # warm: later worlds read the earlier ones' patterns
        b = type(inst.new_belief()).from_config(inst.config.map, inst.grid, inst.obstacle_mask)
        want_mean, want_var = cold[insts.index(inst)]
        assert np.array_equal(b.mean, want_mean) and np.array_equal(b.variance, want_var)
    size = len(ml._PINNED)
    assert size > 0
    calls = []
    original = ml.LocalGPMap._pin_core

    def counting(self, t):
        calls.append(t)
        return original(self, t)

    first = insts[0]
    ml.LocalGPMap._pin_core = counting
    try:
        before = dict(ml._PINNED)
        b = type(first.new_belief()).from_config(first.config.map, first.grid, first.obstacle_mask)
    finally:
        ml.LocalGPMap._pin_core = original
    assert calls and len(ml._PINNED) == len(before)  # every tile read back, nothing new stored
    assert np.array_equal(b.mean, cold[0][0])


def test_pinned_prior_cache_keys_on_the_prior_constants():
    """Another prior (obstacle reading, length scale) on the same world is computed, not read
    back: it differs from the default's and equals its own cold computation."""
    inst = _procedural_learning(3)
    default_mean, default_var = _pinned_prior(inst, clear=True)
    for override in ({"obstacle_prior": 0.3}, {"gp": {"log_length_cells": 1.6}}):
        cfg = with_overrides(inst.config, {"map": override})
        other = build(cfg, 3)
        # warm cache holds the default's patterns
        _pinned_prior(inst, clear=True)
        warm = type(other.new_belief()).from_config(other.config.map, other.grid, other.obstacle_mask)
        ml._PINNED.clear()
        cold = type(other.new_belief()).from_config(other.config.map, other.grid, other.obstacle_mask)
        assert np.array_equal(warm.mean, cold.mean) and np.array_equal(warm.variance, cold.variance)
        assert not np.array_equal(cold.mean, default_mean) or not np.array_equal(cold.variance, default_var)


@pytest.fixture(autouse=True)
def _restore_cache():
    saved = dict(ml._PINNED)
    yield
    ml._PINNED.clear()
    ml._PINNED.update(saved)


def _random_rects_numpy(cfg, grid, obstacle_mask, rng):
    """The direct numpy form of the people's rectangles (before issue 29's Python-float one)."""
    rt = cfg.random_targets
    rx = tuple(rt.region_x_m or cfg.field.x_m)
    ry = tuple(rt.region_y_m or cfg.field.y_m)
    if rt.half == "random":
        side = int(rng.integers(4))
        mx, my = (rx[0] + rx[1]) / 2, (ry[0] + ry[1]) / 2
        rx, ry = [((rx[0], mx), ry), ((mx, rx[1]), ry), (rx, (ry[0], my)), (rx, (my, ry[1]))][side]
    lo_size = np.asarray(rt.size_m, dtype=float)
    hi_size = np.asarray(rt.max_size_m or rt.size_m, dtype=float)
    res = grid.resolution
    out = []
    while len(out) < rt.count:
        size = lo_size + rng.random(2) * (hi_size - lo_size)
        size = np.maximum(np.round(size / res), 1) * res
        cx = rng.uniform(rx[0] + size[0] / 2, rx[1] - size[0] / 2)
        cy = rng.uniform(ry[0] + size[1] / 2, ry[1] - size[1] / 2)
        lo = np.array([cx, cy]) - size / 2
        lo = np.array([grid.x_min, grid.y_min]) + np.round((lo - [grid.x_min, grid.y_min]) / res) * res
        hi = lo + size
        cells = _rect_cells_by_mask(grid, lo, hi)
        if cells.size == 0 or obstacle_mask[cells].any():
            continue
        out.append((lo, hi))
    return out


@pytest.mark.parametrize("name", ["procedural_search", "people_random_side_v2", "random_small_15"])
def test_random_people_are_the_numpy_forms_draws(name):
    from ipp_gym.scenario import _random_rects

    cfg = load_scenario(name)
    if cfg.random_targets is None or not cfg.random_targets.count:
        cfg = with_overrides(cfg, {"random_targets": {"count": 7, "size_m": [1.5, 2.25], "max_size_m": [1.5, 3.0]}})
    for seed in range(60):
        inst = build(cfg, seed)
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        got = _random_rects(cfg, inst.grid, inst.obstacle_mask, a)
        want = _random_rects_numpy(cfg, inst.grid, inst.obstacle_mask, b)
        assert len(got) == len(want)
        for (lo, hi), (wlo, whi) in zip(got, want):
            assert np.array_equal(lo, wlo) and np.array_equal(hi, whi)
        assert a.random() == b.random()  # the same number of draws


def test_world_shortcuts_match_their_direct_forms():
    """A world of boxes: the sight boxes (bounds grown by the margin) and the grid's
    obstacle mask equal the per-obstacle loop and the per-cell test."""
    from ipp_gym.world import _CLEAR_MARGIN

    cfg = load_scenario("procedural_search")
    for seed in range(30):
        inst = build(cfg, seed)
        world = inst.world
        lo, hi = world._sight_boxes
        want_lo = [[*(np.asarray(ob.xy_extent()[0]) - _CLEAR_MARGIN), ob.z_extent()[0] - _CLEAR_MARGIN]
                   for ob in world.obstacles if ob.opaque]
        want_hi = [[*(np.asarray(ob.xy_extent()[1]) + _CLEAR_MARGIN), ob.z_extent()[1] + _CLEAR_MARGIN]
                   for ob in world.obstacles if ob.opaque]
        assert np.array_equal(lo, np.reshape(want_lo, (-1, 3))) and np.array_equal(hi, np.reshape(want_hi, (-1, 3)))
        assert np.array_equal(world.grid_obstacle_mask(inst.grid), world.obstacle_mask(inst.grid.centers))


def test_pinned_prior_cache_stays_within_its_bound(monkeypatch):
    monkeypatch.setattr(ml, "_PINNED_MAX", 10)
    ml._PINNED.clear()
    for seed in range(5):
        inst = _procedural_learning(100 + seed)
        type(inst.new_belief()).from_config(inst.config.map, inst.grid, inst.obstacle_mask)
        assert len(ml._PINNED) <= 10
    assert len(ml._PINNED) == 10
