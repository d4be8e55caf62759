"""The coverage planner flies its lawnmower once and returns to the start, as the thesis did.

Thesis 6.5.2 (thesis.txt l. 1753-1755): "The start and end locations of the UAV are set to
be (−10m,0m,h) for both the cases"; the released code (tmplanner.cpp ``createNewPlan``,
coverage_goals.yaml) flies the coverage path once with goal = start. What is asserted:

* by default (``passes=1``, ``return_to_start=True``) every coverage leg of the planned
  pass is flown once: the route's legs along the tracks appear once in the flown
  waypoints, and in the flight the length flown along each track is that track's planned
  length (not 2x, as a repeated pass would give); the flight ends at (x0, y0, h) =
  (−10, 0, h) within 1e-6 m, hovers there until the budget ends, and never collides
  (people_one_side with its central building, and the same field without obstacles);
* ``passes=2`` flies the coverage part twice (the second time reversed), then returns;
* ``passes=None`` flies exactly what the previous planner flew: the same route, and the
  leg targets of the previous ping-pong order (forward, then back and forth) — compared
  over the first two repetitions;
* where the point above the start is blocked at the altitude, the route returns to where
  it reached the altitude instead.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.baselines.random_sampling import hover_action
from ipp_gym.envs.search import PlanningContext, SearchEnv, WaypointMapping
from ipp_gym.scenario import build
from ipp_gym.trajectory import State

from test_baselines import context_for as baseline_context  # noqa: E402  (tests/ is on sys.path)

NO_OBSTACLES = {"obstacles": []}
# a box right under the start whose top is the 10 m altitude (as in test_baselines)
BLOCKED_START = {"obstacles": [
    {"type": "box", "center_m": [0, 0, 13], "size_m": [10, 4, 26]},
    {"type": "box", "center_m": [-10, 0, 5], "size_m": [4, 4, 10]},
]}
CASES = [("people_one_side", None), ("people_one_side", NO_OBSTACLES)]

_ENVS: dict = {}
_RUNS: dict = {}


def env_for(overrides: dict | None) -> SearchEnv:
    key = repr(overrides)
    if key not in _ENVS:
        _ENVS[key] = SearchEnv("people_one_side", overrides=overrides)
    return _ENVS[key]


def context_for(overrides: dict | None) -> PlanningContext:
    return baseline_context("people_one_side", 0, overrides)


def planned(overrides: dict | None = None, **params):
    ctx = context_for(overrides)
    agent = make_agent("coverage", **params)
    agent.reset(ctx, 0)
    return agent, ctx


def flown(overrides: dict | None, budget_s: float, **params) -> dict:
    key = (repr(overrides), budget_s, tuple(sorted(params.items())))
    if key not in _RUNS:
        env = env_for(overrides)
        agent = make_agent("coverage", **params)
        run = run_episode(env, agent, 0, options={"flight": {"budget_s": budget_s}})
        run["agent"], run["world"] = agent, env.instance.world
        _RUNS[key] = run
    return _RUNS[key]


def track_legs(points: np.ndarray, track_x: np.ndarray, h: float) -> list[tuple[float, float, float]]:
    """The legs of the polyline ``points`` that run along a track (x, y_from, y_to)."""
    out = []
    for a, b in zip(points[:-1], points[1:]):
        on = np.abs(track_x - a[0]) < 1e-9
        if on.any() and abs(b[0] - a[0]) < 1e-9 and abs(a[2] - h) < 1e-9 and abs(b[2] - h) < 1e-9 \
                and abs(b[1] - a[1]) > 1e-6:
            out.append((round(float(a[0]), 6), round(float(a[1]), 6), round(float(b[1]), 6)))
    return out


def length_along_tracks(path: np.ndarray, track_x: np.ndarray, h: float) -> np.ndarray:
    """(T,): the length flown along each track: consecutive path samples both on it."""
    out = np.zeros(len(track_x))
    for i, x in enumerate(track_x):
        on = (np.abs(path[:, 0] - x) < 1e-3) & (np.abs(path[:, 2] - h) < 1e-3)
        both = on[:-1] & on[1:]
        out[i] = np.abs(np.diff(path[:, 1]))[both].sum()
    return out


def planned_length_per_track(route: np.ndarray, track_x: np.ndarray, h: float) -> np.ndarray:
    out = np.zeros(len(track_x))
    for x, y0, y1 in track_legs(route, track_x, h):
        out[int(np.argmin(np.abs(track_x - x)))] += abs(y1 - y0)
    return out


def assert_legs_clear(points: np.ndarray, world, step: float = 0.1) -> None:
    for a, b in zip(points[:-1], points[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        p = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        assert world.signed_distance(p).min() >= world.uav_radius_m - 1e-9


def assert_safe(run: dict) -> None:
    assert not run["terminated"] and (run["truncated"] or run["landed"])
    assert all(row["collisions"] == 0 for row in run["curve"])
    world = run["world"]
    assert world.signed_distance(run["path"]).min() >= world.uav_radius_m - 1e-9
    assert run["agent"].n_unsafe == 0


def old_order(route: np.ndarray, k0: int, n_targets: int) -> list[int]:
    """The previous planner's leg targets: the route forward, then the coverage part
    back in reverse and forward again, repeated (its ``_order`` and ``_cycle``)."""
    n = len(route)
    forward = list(range(1, n))
    cycle = list(range(n - 2, k0 - 1, -1)) + list(range(k0 + 1, n))
    seq = list(forward)
    while len(seq) < n_targets:
        seq.extend(cycle)
    return seq[:n_targets]


# --------------------------------------------------------------------------- the planned route
@pytest.mark.parametrize("scenario, overrides", CASES)
@pytest.mark.parametrize("h", [10.0, 20.0])
def test_default_route_is_one_pass_then_back_to_start(scenario, overrides, h):
    agent, ctx = planned(overrides, altitude_m=h)
    assert agent.params.passes == 1 and agent.params.return_to_start
    route, wps = agent.route, agent.waypoints
    x0, y0 = ctx.position[:2]
    assert (x0, y0) == (-10.0, 0.0)
    # the flown waypoints begin with the planned route (way up + one pass) ...
    assert np.array_equal(wps[:len(route)], route)
    assert agent.pass_end == len(route) - 1
    # ... every track is covered, and each coverage leg is flown exactly once
    legs = track_legs(route, agent.track_x, h)
    assert {x for x, _, _ in legs} == {round(float(x), 6) for x in agent.track_x}
    assert sorted(track_legs(wps, agent.track_x, h)) == sorted(legs)
    assert len(set(legs)) == len(legs)
    # ... then the way back, at the altitude, to (x0, y0, h)
    back = wps[len(route) - 1:]
    assert len(back) >= 2 and np.allclose(back[:, 2], h)
    assert track_legs(back, agent.track_x, h) == []
    assert np.allclose(wps[-1], [x0, y0, h], atol=1e-6, rtol=0)
    assert np.allclose(agent.goal, [x0, y0, h], atol=1e-6, rtol=0)
    assert_legs_clear(wps, ctx.world)


def test_return_goes_around_the_building_at_20m():
    agent, ctx = planned(None, altitude_m=20)
    back = agent.waypoints[agent.pass_end:]
    assert len(back) >= 3  # a detour, not the straight line through the 26 m building
    straight_ok = ctx.world.points_visible_from(back[0], back[-1][None])[0]
    assert not straight_ok
    assert_legs_clear(back, ctx.world)


def test_two_passes_fly_the_coverage_part_twice():
    one, ctx = planned(None, altitude_m=20)
    two, _ = planned(None, altitude_m=20, passes=2)
    k0, n = two.coverage_start, len(two.route)
    assert np.array_equal(two.route, one.route)
    part = two.route[k0:]
    wps = two.waypoints
    assert np.array_equal(wps[:n], two.route)
    assert np.array_equal(wps[n - 1:n - 1 + len(part)], part[::-1])  # the second pass, reversed
    legs = track_legs(two.route, two.track_x, 20.0)
    assert len(track_legs(wps, two.track_x, 20.0)) == 2 * len(legs)
    assert np.allclose(wps[-1], [-10.0, 0.0, 20.0], atol=1e-6, rtol=0)
    three, _ = planned(None, altitude_m=20, passes=3)
    assert len(track_legs(three.waypoints, three.track_x, 20.0)) == 3 * len(legs)


def test_repeat_until_budget_keeps_the_previous_route():
    for h in (10.0, 20.0):
        new, _ = planned(None, altitude_m=h)
        old, _ = planned(None, altitude_m=h, passes=None)
        assert np.array_equal(old.route, new.route)
        assert np.array_equal(old.waypoints, old.route)  # no way back: ping-pong on the route
        assert old.goal is None


def test_blocked_point_above_the_start_returns_to_where_the_route_reached_the_altitude():
    agent, ctx = planned(BLOCKED_START, altitude_m=10)
    start = ctx.position
    assert not ctx.world.points_visible_from(start, np.array([[start[0], start[1], 10.0]]))[0]
    first_at_h = agent.route[int(np.argmax(np.abs(agent.route[:, 2] - 10.0) < 1e-9))]
    assert not np.allclose(first_at_h[:2], start[:2])
    assert np.allclose(agent.goal, first_at_h) and np.allclose(agent.waypoints[-1], first_at_h)
    assert_legs_clear(agent.waypoints, ctx.world)


def test_no_return_ends_at_the_end_of_the_pass():
    agent, _ = planned(None, altitude_m=20, return_to_start=False)
    assert np.array_equal(agent.waypoints, agent.route) and agent.goal is None


# --------------------------------------------------------------------------- the flight
@pytest.mark.parametrize("overrides, h, budget", [
    (None, 20.0, 150.0),
    (NO_OBSTACLES, 20.0, 150.0),
    (None, 10.0, 300.0),  # the 10 m pass takes about the thesis's 150 s: more budget to see the end
])
def test_default_flight_covers_once_returns_and_hovers(overrides, h, budget):
    """With ``land=False`` the UAV holds the end point until the budget ends."""
    run = flown(overrides, budget, altitude_m=h, land=False)
    assert_safe(run)
    agent, path = run["agent"], run["path"]
    goal = np.array([-10.0, 0.0, h])
    # each track flown once: the length along it is its planned length, not twice that
    along = length_along_tracks(path, agent.track_x, h)
    plan = planned_length_per_track(agent.route, agent.track_x, h)
    assert np.all(plan > 0)
    assert np.all(along <= plan * 1.02 + 1e-6) and np.all(along >= 0.9 * plan), (along, plan)
    # it flies its waypoints, ends at (x0, y0, h) and hovers there for the rest of the budget
    d = np.linalg.norm(path - goal, axis=1)
    assert d[-1] < 1e-6
    t_arrive = int(np.flatnonzero(d >= 1e-6)[-1]) + 1  # the last arrival (the way up passes it too)
    assert t_arrive < len(path) - 1  # then it holds the point until the budget ends
    assert np.allclose(length_along_tracks(path[:t_arrive], agent.track_x, h), along)  # after the pass
    # the shots after arriving are all taken from the end point (the camera keeps shooting)
    shots = run["shot_poses"]
    at_goal = np.linalg.norm(shots - goal, axis=1) < 1e-6
    assert at_goal.any() and np.all(at_goal[int(np.argmax(at_goal)):])


@pytest.mark.parametrize("overrides, h, budget", [(None, 20.0, 150.0), (NO_OBSTACLES, 20.0, 150.0),
                                                 (None, 10.0, 300.0)])
def test_default_flight_lands_at_the_end_point(overrides, h, budget):
    """The default lands once back at (x0, y0, h): the episode ends before the budget, and
    no picture is taken at the end point after the route (the thesis's coverage planner
    lacks repeated looks)."""
    run = flown(overrides, budget, altitude_m=h)
    assert_safe(run)
    assert run["landed"] and not run["truncated"] and run["agent"].finished
    goal = np.array([-10.0, 0.0, h])
    assert np.linalg.norm(run["path"][-1] - goal) < 1e-6
    t_end = run["curve"][-1]["t_s"]
    assert t_end < budget
    hover = flown(overrides, budget, altitude_m=h, land=False)
    n_at_goal = int((np.linalg.norm(hover["shot_poses"] - goal, axis=1) < 1e-6).sum())
    assert n_at_goal > 0
    assert len(run["shot_poses"]) <= len(hover["shot_poses"]) - n_at_goal + 1
    # the landed run is the hovering run cut where the route ends
    assert np.allclose(run["path"], hover["path"][:len(run["path"])])


def test_the_repeating_route_never_lands():
    run = flown(None, 150.0, altitude_m=20, passes=None)
    assert run["truncated"] and not run["landed"] and not run["agent"].finished


def test_two_passes_flight_flies_each_track_twice():
    run = flown(None, 150.0, altitude_m=20, passes=2)
    assert_safe(run)
    agent = run["agent"]
    along = length_along_tracks(run["path"], agent.track_x, 20.0)
    plan = planned_length_per_track(agent.route, agent.track_x, 20.0)
    assert np.all(along >= 1.8 * plan) and np.all(along <= 2.02 * plan + 1e-6), (along, plan)
    assert np.linalg.norm(run["path"][-1] - [-10.0, 0.0, 20.0]) < 1e-6


def test_after_the_route_it_hovers():
    run = flown(None, 150.0, altitude_m=20, land=False)
    agent = run["agent"]
    assert agent._target_index() is None  # the route is done
    ctx = dataclasses.replace(context_for(None), state=State(position=agent.goal.copy()))
    assert np.array_equal(agent.act(None, ctx), hover_action(ctx))


@pytest.mark.parametrize("h, budget", [(20.0, 300.0), (10.0, 150.0)])
def test_repeat_until_budget_flies_the_previous_order(h, budget):
    """``passes=None``: the leg targets are the previous planner's, over at least its
    first two repetitions of the coverage part where the budget allows."""
    env = env_for(None)
    agent = make_agent("coverage", altitude_m=h, passes=None)
    obs, _ = env.reset(seed=0, options={"flight": {"budget_s": budget}})
    agent.reset(env.planning_context(), 0)
    targets, done = [], False
    while not done:
        ctx = env.planning_context()
        action = agent.act(obs, ctx)
        wps = ctx.mapping.to_waypoints(action)
        if np.linalg.norm(wps[-1] - ctx.position) > 1e-3:  # a leg, not a hover
            targets.append(wps[-1])
        obs, _, term, trunc, _ = env.step(action)
        done = term or trunc
    assert not term
    route, k0 = agent.route, agent.coverage_start
    n_cycle = 2 * (len(route) - 1 - k0)
    if h == 20.0:
        assert len(targets) >= (len(route) - 1) + 2 * n_cycle  # forward, then two back-and-forths
    expected = route[old_order(route, k0, len(targets))]
    assert np.allclose(np.array(targets), expected, atol=1e-3)
