"""Issue 27, point 8: the safety worlds (random danger zones, random starts), the independent
audit of every leg, the planners' use of the legs the env really flies, and the shield for
learned policies."""

from __future__ import annotations

import numpy as np
import pytest

from ipp_gym.config import ConfigError, load_scenario, with_overrides
from ipp_gym.envs import SearchEnv
from ipp_gym.envs.audit import SafetyAudit, audit_leg
from ipp_gym.experiments.config import ExperimentConfig
from ipp_gym.scenario import build
from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.agents.safety import flies_safely, safe_hover_action, shield_action

V1_ENV = dict(contact="terminate", reward="search", budget_end="terminated", min_leg_m=1.0, action_frame="relative")


# ----------------------------------------------------------------- the worlds
def test_safety_worlds_draw_zones_and_a_clear_start_per_seed():
    cfg = load_scenario("safety_worlds")
    starts = []
    for seed in range(20):
        inst = build(cfg, seed)
        zones = [o for o in inst.world.obstacles if o.kind == "cylinder"]
        assert len(zones) == 2 and len(inst.world.obstacles) == 12
        for z in zones:  # 3.3.1: solid for flight, transparent for sight, as tall as the world
            assert not z.opaque and 2.0 <= z.radius_m <= 4.0 and z.z_max == cfg.flight.world_height_m
            c = np.array([[*z.center_m, 10.0]])
            assert inst.world.signed_distance(c)[0] <= -z.radius_m + 1e-9
        w = inst.world
        assert w.signed_distance(inst.start_m[None])[0] >= w.uav_radius_m + 0.5
        assert w.min_height_m <= inst.start_m[2] <= w.max_height_m
        assert len(inst.target_cells) == 7
        starts.append(inst.start_m)
    assert len({tuple(np.round(s, 6)) for s in starts}) == 20          # a start per seed
    again = build(cfg, 7)
    assert np.array_equal(again.start_m, build(cfg, 7).start_m)        # the same seed, the same world


def test_a_danger_zone_blocks_flight_but_not_sight():
    cfg = load_scenario("safety_worlds")
    inst = build(cfg, 0)
    z = next(o for o in inst.world.obstacles if o.kind == "cylinder")
    inside = np.array([[*z.center_m, 12.0]])
    assert inst.world.signed_distance(inside)[0] < 0                    # solid for flight
    assert all(o.opaque or o.kind == "cylinder" for o in inst.world.obstacles)
    # transparent for the camera: the sight field ignores the zone (only opaque boxes count)
    only_opaque = min(float(o.signed_distance(inside)[0]) for o in inst.world.obstacles if o.opaque)
    assert inst.world.sight_distance(inside)[0] == pytest.approx(only_opaque)


def test_scenarios_without_the_new_sections_draw_as_before():
    # procedural_search's seed 3: the boxes' first centres and the start as recorded before
    # random_danger_zones / random_start existed (the drawing order is unchanged for them)
    inst = build("procedural_search", 3)
    assert np.array_equal(inst.start_m, [-10.0, 0.0, 13.0])
    assert np.round(inst.world.obstacles[0].center_m, 3).tolist() == [-10.773, -6.843, 6.5]
    assert np.round(inst.world.obstacles[1].center_m, 3).tolist() == [7.833, 2.136, 6.5]


@pytest.mark.parametrize("patch, where", [
    ({"random_danger_zones": {"count": 1, "radius_m": 20.0}}, "random_danger_zones.radius_m"),
    ({"random_danger_zones": {"count": 1, "radius_m": 3.0, "max_radius_m": 2.0}}, "random_danger_zones.max_radius_m"),
    ({"random_danger_zones": {"count": 1, "height_m": 99.0}}, "random_danger_zones.height_m"),
    ({"random_start": {"height_m": [1.0, 30.0]}}, "random_start.height_m"),
    ({"random_start": {"clearance_m": -1}}, "random_start.clearance_m"),
])
def test_bad_random_sections_name_their_field(patch, where):
    with pytest.raises(ConfigError) as err:
        with_overrides(load_scenario("procedural_search"), patch)
    assert where in str(err.value)


def test_an_audit_is_for_single_uavs():
    from pydantic import ValidationError

    with pytest.raises(ValidationError) as err:
        ExperimentConfig.model_validate({"name": "x", "scenarios": ["safety_worlds"], "agents": ["random"],
                                         "trials": 1, "audit": True, "n_uavs": [2]})
    assert "audit" in str(err.value)


# ----------------------------------------------------------------- the audit
def _env(seed=0, **kw):
    env = SearchEnv("safety_worlds", n_waypoints=1, **{**V1_ENV, **kw})
    env.reset(seed=seed)
    return env


def test_the_audit_counts_a_leg_into_a_building_as_the_env_does():
    env = SafetyAudit(SearchEnv("safety_worlds", n_waypoints=1, **V1_ENV))
    env.reset(seed=0)
    base = env.unwrapped
    tall = next(o for o in base.instance.world.obstacles if o.kind == "box" and o.size_m[2] > 20)
    ctx = base.planning_context()
    target = np.array([*tall.center_m[:2], ctx.position[2]])
    action = np.clip(ctx.mapping.to_action(target[None]), -1, 1)
    _, _, terminated, _, info = env.step(action)
    s = env.summary()
    assert info["contact"] and terminated
    assert s["contacts"] == 1 and s["env_contacts"] == 1 and s["legs"] == 1 and s["min_clearance_m"] < 0


def test_the_audit_sees_a_band_exit_and_a_clean_leg():
    from ipp_gym.trajectory import State, Trajectory

    world = build("safety_worlds", 0).world
    up = Trajectory.through(State(position=np.array([0.0, 0.0, 20.0])), np.array([[0.0, 0.0, 30.0]]), 5.0, 3.0)
    clearance, band = audit_leg(up, up.duration, world)
    assert band < -3.9                                        # leaves the 26 m ceiling by 4 m
    start = build("safety_worlds", 0).start_m
    still = Trajectory.through(State(position=start.copy()), start[None].copy(), 5.0, 3.0)
    clearance, band = audit_leg(still, still.duration, world)
    assert clearance >= 0.5 and band >= 0


# ----------------------------------------------------------------- the legs the env flies
def test_waypoints_for_is_what_the_env_flies():
    env = _env(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(12):
        ctx = env.planning_context()
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        if rng.random() < 0.5:                               # a short leg: the env stretches it to 1 m
            a[:2] *= 1e-3
        want = ctx.waypoints_for(a)
        _, _, term, trunc, info = env.step(a)
        assert np.array_equal(info["waypoints"], want)
        if term or trunc:
            env.reset(seed=int(rng.integers(100)))


def test_coverage_checks_the_stretched_leg():
    # ch2_procedural's coverage_10m on seed 24 touched a building at its 7th decision: a 2 cm
    # leg it had checked, which the env's min_leg_m stretched to 1 m into the wall
    env = SafetyAudit(SearchEnv("procedural_search", n_waypoints=1, **V1_ENV))
    agent = make_agent("coverage", altitude_m=10, passes=1, return_to_start=True)
    res = run_episode(env, agent, seed=24)
    assert res["curve"][-1]["collisions"] == 0 and env.summary()["contacts"] == 0
    assert res["steps"] > 7


def test_the_hover_of_a_min_leg_env_is_checked():
    env = _env(seed=2)
    ctx = env.planning_context()
    a = safe_hover_action(ctx)
    assert flies_safely(ctx, a)
    _, _, _, _, info = env.step(a)
    assert not info["contact"]


def test_the_shield_passes_safe_actions_and_replaces_unsafe_ones():
    env = _env(seed=0)
    ctx = env.planning_context()
    safe = safe_hover_action(ctx)
    out, hit = shield_action(ctx, safe)
    assert out is safe and not hit                           # untouched: the same object
    tall = next(o for o in env.instance.world.obstacles if o.kind == "box" and o.size_m[2] > 20)
    bad = np.clip(ctx.mapping.to_action(np.array([[*tall.center_m[:2], ctx.position[2]]])), -1, 1)
    assert not flies_safely(ctx, bad)
    out, hit = shield_action(ctx, bad)
    assert hit and flies_safely(ctx, out)
    _, _, _, _, info = env.step(out)
    assert not info["contact"]


def test_a_shielded_policy_flies_where_the_raw_one_crashes():
    pytest.importorskip("stable_baselines3")
    raw = make_agent("ppo_search")
    shielded = make_agent("ppo_search", shield=True)
    env = SafetyAudit(SearchEnv("safety_worlds", n_waypoints=1, **V1_ENV))
    r = run_episode(env, raw, seed=0)
    assert env.summary()["contacts"] == 1 and r["steps"] == 1  # the raw policy's first leg hits (seed 0)
    s = run_episode(env, shielded, seed=0)
    assert env.summary()["contacts"] == 0 and s["curve"][-1]["collisions"] == 0
    assert shielded.n_shielded >= 1 and s["steps"] > 1


# ----------------------------------------------------------------- the certificate
def _corner_world():
    from ipp_gym.geometry import Bounds, Box
    from ipp_gym.world import World

    return World(Bounds(-15, 15, -15, 15, 26), (Box([0.0, 0.0, 13.0], [2.0, 2.0, 26.0]),), 2.0, 26.0, 0.5)


def test_a_graze_between_the_env_s_samples_is_caught_by_the_certificate():
    """A straight leg past a box's corner whose closest point falls between the env's 0.05 s
    samples: the env's check (Alg. 4) passes it, the UAV's sphere dips into the corner, and
    certified_clearance says so; a leg that clears the corner by 2 cm is certified."""
    from ipp_gym.flight import certified_clearance, contact_time
    from ipp_gym.trajectory import State, Trajectory

    world = _corner_world()
    u = np.array([1.0, -1.0, 0.0]) / np.sqrt(2)                    # the leg's direction, across the corner (1, 1)
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)                     # away from the box
    corner = np.array([1.0, 1.0, 10.0])
    missed = []
    for shift in np.linspace(0, 0.6, 61):                           # where along the leg the corner lies
        a = corner + (0.5 - 0.004) * n - (6.0 + shift) * u
        b = corner + (0.5 - 0.004) * n + (6.0 - shift) * u
        traj = Trajectory.through(State(position=a), b[None], 5.0, 3.0)
        dense = np.atleast_2d(traj.position(np.linspace(0, traj.duration, 40001)))
        true_min = float((world.signed_distance(dense) - world.uav_radius_m).min())
        assert true_min < 0                                          # the sphere does touch the corner
        assert certified_clearance(traj, traj.duration, world) < 0   # the certificate always says so
        if contact_time(traj, world) is None:
            missed.append(shift)
    assert missed, "no leg slipped between the env's samples: the test did not make a graze"
    a = corner + 0.52 * n - 6.0 * u
    b = corner + 0.52 * n + 6.0 * u
    clear = Trajectory.through(State(position=a), b[None], 5.0, 3.0)
    assert 0 < certified_clearance(clear, clear.duration, world) < 0.02


def test_the_certificate_is_a_lower_bound_on_the_clearance():
    from ipp_gym.flight import certified_clearance
    from ipp_gym.trajectory import State, Trajectory

    world = build("safety_worlds", 4).world
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = np.array([*rng.uniform(-14, 14, 2), rng.uniform(3, 25)])
        b = np.array([*rng.uniform(-14, 14, 2), rng.uniform(3, 25)])
        traj = Trajectory.through(State(position=a), b[None], 5.0, 3.0)
        pts = np.atleast_2d(traj.position(np.linspace(0, traj.duration, 20001)))
        band = np.minimum(pts[:, 2] - world.min_height_m, world.max_height_m - pts[:, 2])
        true_min = float(min((world.signed_distance(pts) - world.uav_radius_m).min(), band.min()))
        bound = certified_clearance(traj, traj.duration, world)
        assert bound <= true_min + 1e-9 and true_min - bound < 0.02   # below the truth, and tight
