"""Obstacles found in flight (issue 30, part 2): the range sensor, the voxel map and the
known world, against closed forms and the invariants that make flying on it safe."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ipp_gym.config import ConfigError, load_scenario, with_overrides
from ipp_gym.geometry import Bounds, Box, Cylinder, Sphere
from ipp_gym.perception import (FREE_BELOW, L_CLAMP, L_FREE, L_OCC, OCCUPIED_ABOVE, KnownMap, KnownWorld, RangeSensor,
                                VoxelMap, ray_distances)
from ipp_gym.scenario import build
from ipp_gym.world import World

FIELD = Bounds(-15, 15, -15, 15, 26)


def _mixed_world() -> World:
    return World(FIELD, (Box(center_m=(3, 2, 6), size_m=(4, 3, 12)), Sphere(center_m=(-6, 5, 9), radius_m=2.0),
                         Cylinder(center_m=(5, -7), radius_m=1.5, z_min=0.0, z_max=20.0),
                         Cylinder(center_m=(-8, -8), radius_m=3.0, z_min=0.0, z_max=26.0, opaque=False)))


def _unit(rng, n):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


# --------------------------------------------------------------------------- rays
def test_ray_distances_agree_with_the_exact_segment_test():
    """Each returned distance is where the ray first meets an opaque obstacle or the
    ground: the segment just short of it is clear, just past it is blocked; a ray that
    returns nothing within range is clear all the way (and the danger zone never returns)."""
    w = _mixed_world()
    rng = np.random.default_rng(0)
    o = np.array([0.0, -1.0, 10.0])
    d = _unit(rng, 4000)
    r = ray_distances(w, o, d, 30.0)
    assert np.isfinite(r).sum() > 1200
    hit = np.isfinite(r)
    short = o + d[hit] * (r[hit] - 1e-6)[:, None]
    assert not w.segments_blocked(np.repeat(o[None], len(short), 0), short).any()
    assert np.all(short[:, 2] >= -1e-9)
    past = o + d[hit] * (r[hit] + 1e-3)[:, None]
    blocked = w.segments_blocked(np.repeat(o[None], len(past), 0), past) | (past[:, 2] < 0)
    assert blocked.all()
    far = o + d[~hit] * 30.0
    assert not w.segments_blocked(np.repeat(o[None], len(far), 0), far).any()
    assert np.all(far[:, 2] >= 0)


def test_a_ray_straight_down_returns_the_height_and_the_box_top():
    w = World(FIELD, (Box(center_m=(0, 0, 2), size_m=(2, 2, 4)),))
    down = np.array([[0.0, 0.0, -1.0]])
    assert ray_distances(w, np.array([5.0, 5.0, 12.0]), down, 30.0)[0] == pytest.approx(12.0)
    assert ray_distances(w, np.array([0.0, 0.0, 12.0]), down, 30.0)[0] == pytest.approx(8.0)
    assert math.isinf(ray_distances(w, np.array([5.0, 5.0, 12.0]), down, 10.0)[0])


def test_the_scan_is_full_sphere_seeded_and_its_noise_bounded():
    s = RangeSensor(range_m=15.0, resolution_deg=2.0, noise_std_m=0.05)
    assert s.shape == (90, 180)
    d = s.directions.reshape(-1, 3)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    el, az = s.angles
    assert el[0] == pytest.approx(-math.pi / 2 + math.radians(1)) and el[-1] == pytest.approx(math.pi / 2 - math.radians(1))
    w = World(FIELD)
    o = np.array([0.0, 0.0, 10.0])
    a = s.scan(w, o, np.random.default_rng(3))
    b = s.scan(w, o, np.random.default_rng(3))
    assert np.array_equal(a, b)
    true = ray_distances(w, o, d, 15.0).reshape(s.shape)
    hit = np.isfinite(true)
    assert hit.sum() > 0 and np.all(a[~hit] == 15.0)
    assert np.max(np.abs(a[hit] - true[hit])) <= 3 * 0.05 + 1e-12
    assert np.std(a[hit] - true[hit]) > 0.02  # there is noise


@pytest.mark.parametrize("bad", [dict(resolution_deg=7.0), dict(range_m=0.0), dict(rate_hz=float("nan")),
                                 dict(noise_std_m=-1.0)])
def test_a_bad_range_sensor_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="RangeSensor." + next(iter(bad))):
        RangeSensor(**bad)


# --------------------------------------------------------------------------- carving
def _cube_hits(ob, lo, hi) -> np.ndarray:
    """Exact: does each cube [lo, hi] (m, 3) meet the obstacle?"""
    if isinstance(ob, Box):
        return np.all((lo < ob.upper) & (hi > ob.lower), axis=1)
    if isinstance(ob, Sphere):
        q = np.clip(ob.center_m, lo, hi)
        return np.linalg.norm(q - ob.center_m, axis=1) < ob.radius_m
    if isinstance(ob, Cylinder):
        q = np.clip(ob.center_m, lo[:, :2], hi[:, :2])
        return (np.linalg.norm(q - ob.center_m, axis=1) < ob.radius_m) & (lo[:, 2] < ob.z_max) & (hi[:, 2] > ob.z_min)
    raise TypeError(type(ob))


def _flown_map(world: World, start, seed: int, scans: int = 8, sensor: RangeSensor | None = None) -> KnownMap:
    """A map after ``scans`` scans along a random walk through the known-free space."""
    km = KnownMap(world, sensor or RangeSensor(), 0.5, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    p = np.asarray(start, dtype=float)
    km.scan_from(world, p)
    for _ in range(scans - 1):
        kw = km.world()
        cand = p + rng.uniform(-3, 3, size=(64, 3))
        ok = kw.points_visible_from(p, cand) & kw.in_flight_band(cand)
        if ok.any():
            p = cand[np.flatnonzero(ok)[0]]
        km.scan_from(world, p)
    return km


WORLDS = [("random_tall_15", 0), ("random_tall_5", 1), ("procedural_search", 2), ("mixed", 3)]


def _world(name, seed):
    if name == "mixed":
        return _mixed_world(), np.array([0.0, -6.0, 12.0])
    inst = build(name, seed)
    return inst.world, inst.start_m


@pytest.mark.parametrize("name, seed", WORLDS)
def test_no_carved_voxel_holds_an_obstacle(name, seed):
    """Carving is conservative: no voxel the map calls free meets an opaque obstacle
    (exact cube-primitive tests), after scans along a flight."""
    world, start = _world(name, seed)
    km = _flown_map(world, start, seed)
    vm = km.voxels
    free = np.argwhere(vm.free)
    assert len(free) > 0.05 * vm.logodds.size
    lo = vm.origin + free * vm.voxel_m
    hi = lo + vm.voxel_m
    for ob in world.obstacles:
        if ob.opaque:
            assert not _cube_hits(ob, lo, hi).any(), ob


def test_no_return_ever_lands_in_a_carved_voxel():
    """The noise is bounded (3σ) and carving keeps 3σ clear of every return, so the
    log-odds never conflict: a voxel is carved (L = L_FREE) or hit, never both."""
    world, start = _world("random_tall_15", 4)
    km = _flown_map(world, start, 4, scans=6, sensor=RangeSensor(noise_std_m=0.1))
    lo = km.voxels.logodds
    assert set(np.unique(lo[lo < 0]).tolist()) == {L_FREE}
    assert np.all(lo[lo > 0] >= L_OCC - 1e-6)


def test_logodds_thresholds_and_clamp():
    vm = VoxelMap((0, 2), (0, 2), 2.0, 1.0)
    assert vm.shape == (2, 2, 2) and vm.unknown.all()
    vm.logodds[0, 0, 0] = FREE_BELOW - 0.1
    vm.logodds[1, 0, 0] = OCCUPIED_ABOVE + 0.1
    assert vm.free.sum() == 1 and vm.occupied.sum() == 1 and vm.unknown.sum() == 6
    world = World(Bounds(0, 2, 0, 2, 2), (Box(center_m=(1.5, 1.5, 1.0), size_m=(1.0, 1.0, 2.0)),), 0.2, 1.8, 0.1)
    km = KnownMap(world, RangeSensor(range_m=5.0, noise_std_m=0.0), 0.25, np.random.default_rng(0))
    for _ in range(20):
        km.scan_from(world, np.array([0.5, 0.5, 1.0]))
    # returns add up to the clamp; a carved voxel is not carved again (one carve is a proof)
    assert km.voxels.logodds.max() == pytest.approx(L_CLAMP) and km.voxels.logodds.min() == pytest.approx(L_FREE)


# --------------------------------------------------------------------------- the known world
@pytest.mark.parametrize("name, seed", WORLDS)
def test_the_known_distance_never_exceeds_the_true_one(name, seed):
    """The planner's safety: at every point the known world's distance is at most the true
    world's where that is clear, and negative inside a true obstacle."""
    world, start = _world(name, seed)
    km = _flown_map(world, start, seed)
    kw = km.world()
    rng = np.random.default_rng(seed)
    p = rng.uniform([-15, -15, 0], [15, 15, 26], size=(40_000, 3))
    near = start + rng.normal(scale=2.0, size=(20_000, 3))  # where the known world is tight
    p = np.concatenate([p, near[(np.abs(near[:, :2]) < 15).all(1) & (near[:, 2] > 0)]])
    known, true = kw.signed_distance(p), world.signed_distance(p)
    opaque_true = np.minimum(world.obstacle_distance(p), np.minimum(p[:, 2], world.bounds.wall_distance(p)))
    clear = true >= 0
    assert np.all(known[clear] <= true[clear] + 1e-9)
    above = p[:, 2] >= km.voxels.voxel_m  # the ground layer is the ground plane's (never flown: below the band)
    assert np.all(known[(opaque_true < 0) & above] < 0)
    assert np.mean(known > kw.uav_radius_m) > 0.05  # and it is not empty


def test_unknown_space_counts_as_occupied():
    """Before any scan nothing in the flight band is flyable; one scan opens the space
    around the start, and only there."""
    world, start = _world("random_tall_5", 0)
    km = KnownMap(world, RangeSensor(), 0.5, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    p = rng.uniform([-14, -14, 2], [14, 14, 26], size=(5000, 3))
    assert not km.world().is_clear(p).any()
    km.scan_from(world, start)
    kw = km.world()
    assert kw.is_clear(start[None])[0]
    far = np.linalg.norm(p - start, axis=1) > km.sensor.range_m + 1.0
    assert far.any() and not kw.is_clear(p[far]).any()


def test_the_known_world_sees_only_what_was_seen():
    """Its opaque obstacles are the occupied voxels (boxes, above the ground layer) and the
    declared danger zones; ``optimistic`` is the same obstacles with unknown space free."""
    world = _mixed_world()
    km = _flown_map(world, np.array([0.0, -6.0, 12.0]), 5, scans=3)
    kw = km.world()
    assert isinstance(kw, KnownWorld)
    zones = [ob for ob in kw.obstacles if not ob.opaque]
    assert zones == [ob for ob in world.obstacles if not ob.opaque]
    boxes = [ob for ob in kw.obstacles if ob.opaque]
    assert boxes and all(isinstance(b, Box) for b in boxes)
    vm = km.voxels
    occ = vm.occupied.copy()
    occ[:, :, 0] = False
    assert sum(float(np.prod(np.round(b.size_m / vm.voxel_m))) for b in boxes) == pytest.approx(occ.sum())
    with pytest.raises(ValueError):  # planners share the known world with the env
        kw.esdf_m[0, 0, 0] = 1.0
    opt = kw.optimistic()
    assert type(opt) is World and opt.obstacles == kw.obstacles
    assert opt.signed_distance(np.array([[14.0, 14.0, 20.0]]))[0] > 0 > kw.signed_distance(np.array([[14.0, 14.0, 20.0]]))[0]


# --------------------------------------------------------------------------- config
def test_perception_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"perception\.range_sensor\.resolution_deg"):
        with_overrides(load_scenario("random_tall_15"), {"perception": {"range_sensor": {"resolution_deg": 7}}})
    with pytest.raises(ConfigError, match=r"perception\.voxel_m"):
        with_overrides(load_scenario("random_tall_15"), {"perception": {"voxel_m": 5}})
    with pytest.raises(ConfigError, match=r"perception\.voxel_m.*min_height_m"):
        with_overrides(load_scenario("random_tall_15"), {"perception": {"voxel_m": 1.5}, "flight": {"min_height_m": 1.0}})
    with pytest.raises(ConfigError, match=r"perception\.known"):
        with_overrides(load_scenario("random_tall_15"), {"perception": {"known": "everything"}})


def test_a_known_world_scenario_dumps_as_before():
    """Fingerprints of the scenarios without ``perception`` are unchanged (no new key)."""
    assert "perception" not in load_scenario("random_tall_15").model_dump()
    assert load_scenario("random_tall_15_unknown").model_dump()["perception"]["voxel_m"] == 0.5


# --------------------------------------------------------------------------- the envs
def _unknown_env(**kw):
    from ipp_gym.envs import SearchEnv

    return SearchEnv("random_tall_5", overrides={"flight": {"budget_s": 40}, "perception": {}}, **kw)


def test_planners_see_the_known_world_and_the_env_flies_the_true_one():
    env = _unknown_env()
    env.reset(seed=0)
    inst = env.unwrapped.instance
    ctx = env.planning_context()
    assert isinstance(ctx.world, KnownWorld) and ctx.world is not inst.world
    assert not np.asarray(ctx.obstacle_mask).any() or np.asarray(ctx.obstacle_mask).sum() < inst.obstacle_mask.sum()
    # a leg into space no scan has reached: the planner's flight touches (unknown counts as
    # occupied); the env's own flight of it, on the true world, does not
    far = np.array([[12.0, 12.0, 13.0], [12.0, -12.0, 13.0]])
    clear = inst.world.points_visible_from(ctx.position, far[:1])[0]
    planned = ctx.flight(far)
    true = env.planning_context(true_world=True).flight(far)
    assert planned.terminated
    if clear and inst.world.points_visible_from(far[0], far[1:])[0]:
        assert not true.terminated
    scans = env.known_map.scans
    obs, _, _, _, info = env.step(env.action_space.sample() * 0)
    assert env.known_map.scans > scans  # it scanned along the leg
    assert set(np.unique(obs["belief"][..., 2]).tolist()) <= {0, 128, 255}


def test_a_known_world_scenario_is_untouched():
    """Without ``perception`` nothing changes: the planner's world is the instance's, no
    known map, and the episode's draws are those of before (the same readings)."""
    from ipp_gym.envs import SearchEnv

    env = SearchEnv("random_tall_5", overrides={"flight": {"budget_s": 40}})
    env.reset(seed=3)
    assert env.known_map is None
    assert env.planning_context().world is env.unwrapped.instance.world
    assert env.planning_context().obstacle_mask is env.unwrapped.instance.obstacle_mask


def test_random_flights_in_unknown_worlds_never_touch():
    """Random sampling (the least careful planner) flies only legs the known world allows;
    audited against the true world, none touches (the experiment flies 240 such flights)."""
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.envs.audit import SafetyAudit

    for seed in range(3):
        env = SafetyAudit(_unknown_env())
        out = run_episode(env, make_agent("random"), seed=seed)
        s = env.summary()
        assert s["contacts"] == 0 and s["band_exits"] == 0, s
        assert out["steps"] >= 2  # it flew


def test_the_team_shares_one_obstacle_map():
    from ipp_gym import multi_search_unknown_v0

    env = multi_search_unknown_v0.parallel_env(overrides={"flight": {"budget_s": 20}})
    obs, _ = env.reset(seed=1)
    km = env.known_map
    assert km is not None and km.scans == env.n_uavs  # every UAV's scan at its start
    worlds = [env.planning_context(a).world for a in env.agents]
    assert all(isinstance(w, KnownWorld) for w in worlds) and all(w is worlds[0] for w in worlds)
    env.step({a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in env.agents})
    assert km.scans > env.n_uavs
    for a in env.possible_agents:
        assert set(np.unique(env.observe(a)["belief"][..., 2]).tolist()) <= {0, 128, 255}
