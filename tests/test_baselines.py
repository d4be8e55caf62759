"""Baselines: the coverage planner (thesis 6.5.2) and random sampling (6.5.1, Alg. 7).

What is asserted:
* coverage track spacing is the footprint width 2·h·tan(θx/2) at 10 m and 20 m;
* the route covers the field: every ground cell not under an opaque obstacle lies in the
  footprint rectangle (line of sight not modelled) of some point sampled every 0.1 m
  along the route at the altitude — all of them in the fixed scenarios at 10 m and
  20 m, at least 99 % in three random 15-box worlds at 10 m (measured: 99.4–100 % over
  12 seeds; a few cells in corners walled in by boxes are seen from no reachable point);
* at 10 m the route goes around the 13 m boxes of random_small_15, at 20 m it is the
  obstacle-free route, flying over them; into a pocket walled in at 10 m it hops over
  the boxes by vertical legs;
* flights through ``run_episode`` never collide (coverage and random, fixed scenarios
  and several random worlds), coverage flies its planned polyline (one pass and the way
  back by default; ``passes=None``, the previous back and forth, still flies the route
  back when it is done — see test_coverage_pass.py for the pass count);
* both agents are seeded; random sampling lowers the RSE; bad parameters name the field.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from ipp_gym.agents.registry import AgentSpecError, make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.baselines.coverage import TIGHT_MARGIN_M, CoveragePlanner
from ipp_gym.baselines.random_sampling import RandomSampling
from ipp_gym.envs.search import PlanningContext, SearchEnv, WaypointMapping
from ipp_gym.geometry import Box
from ipp_gym.scenario import build
from ipp_gym.trajectory import State
from ipp_gym.world import World

ROOT = Path(__file__).resolve().parents[1]
TAN_HALF_X = math.tan(math.radians(22.5))  # FoV 45 deg across x


# --------------------------------------------------------------------------- helpers
_ENVS: dict = {}
_RUNS: dict = {}


def env_for(scenario: str, overrides: dict | None = None) -> SearchEnv:
    key = (scenario, repr(overrides))
    if key not in _ENVS:
        _ENVS[key] = SearchEnv(scenario, overrides=overrides)
    return _ENVS[key]


def context_for(scenario: str, seed: int = 0, overrides: dict | None = None) -> PlanningContext:
    """A planning context of a scenario instance without the env (no belief map: the
    coverage planner needs none, and a random world's GP prior takes seconds to build)."""
    cfg = env_for(scenario, overrides)._base_config
    inst = build(cfg, seed)
    fl = cfg.flight
    return PlanningContext(
        world=inst.world, grid=inst.grid, sensor=inst.sensor, objective=None, belief=None,
        state=State(position=inst.start_m.copy()), remaining_s=inst.budget_s, elapsed_s=0.0,
        sensor_phase_s=0.0, n_waypoints=2, speed_mps=fl.speed_mps, accel_mps2=fl.accel_mps2,
        mapping=WaypointMapping.for_world(inst.world), obstacle_mask=inst.obstacle_mask,
    )


def planned(scenario: str, seed: int = 0, overrides: dict | None = None, **params) -> tuple[CoveragePlanner, PlanningContext]:
    ctx = context_for(scenario, seed, overrides)
    agent = make_agent("coverage", **params)
    agent.reset(ctx, seed)
    return agent, ctx


def episode(spec: str, scenario: str, seed: int, budget_s: float | None = None, **params) -> dict:
    key = (spec, scenario, seed, budget_s, tuple(sorted(params.items())))
    if key not in _RUNS:
        agent = make_agent(spec, **params)
        options = {"flight": {"budget_s": budget_s}} if budget_s else None
        out = run_episode(env_for(scenario), agent, seed, options=options)
        out["agent"] = agent
        out["world"] = env_for(scenario).instance.world
        _RUNS[key] = out
    return _RUNS[key]


def route_samples(route: np.ndarray, altitude: float, step: float = 0.1) -> np.ndarray:
    out = []
    for a, b in zip(route[:-1], route[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        p = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        out.append(p[np.abs(p[:, 2] - altitude) < 1e-9])
    return np.concatenate(out)


def covered_fraction(agent: CoveragePlanner, ctx) -> float:
    h = agent.altitude
    hx, hy = ctx.sensor.camera.half_extent(h)
    cells = ctx.grid.centers[~ctx.obstacle_mask]
    seen = np.zeros(len(cells), dtype=bool)
    for p in route_samples(agent.route, h):
        seen |= (np.abs(cells[:, 0] - p[0]) <= hx + 1e-9) & (np.abs(cells[:, 1] - p[1]) <= hy + 1e-9)
    return float(seen.mean())


def distance_to_polyline(points: np.ndarray, route: np.ndarray) -> np.ndarray:
    a, b = route[:-1], route[1:]
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    t = np.clip(np.einsum("pij,ij->pi", points[:, None, :] - a[None], d) / dd, 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


# --------------------------------------------------------------------------- parameters, configs
def test_params_validation_names_the_field():
    with pytest.raises(AgentSpecError, match=r"params\.altitude_m"):
        make_agent("coverage", altitude_m=-1)
    with pytest.raises(AgentSpecError, match=r"params\.overlap"):
        make_agent("coverage", overlap=0.95)
    with pytest.raises(AgentSpecError, match=r"params\.altitude"):
        make_agent("coverage", altitude=10)  # unknown key
    with pytest.raises(AgentSpecError, match=r"params\.passes"):
        make_agent("coverage", passes=0)  # "repeat until the budget ends" is None, not 0
    with pytest.raises(AgentSpecError, match=r"params\.min_leg_m"):
        make_agent("random", min_leg_m=-0.5)
    assert isinstance(make_agent("coverage"), CoveragePlanner)
    assert make_agent("coverage").params.altitude_m == 10.0
    assert make_agent("coverage").params.passes == 1 and make_agent("coverage").params.return_to_start
    assert make_agent("coverage", passes=None).params.passes is None
    assert isinstance(make_agent("random"), RandomSampling)


@pytest.mark.parametrize("file, name, kind, altitude", [
    ("coverage.yaml", "coverage_10m", "coverage", 10.0),
    ("coverage_20m.yaml", "coverage_20m", "coverage", 20.0),
    ("random.yaml", "random", "random", None),
])
def test_agent_configs_build(file, name, kind, altitude):
    spec = yaml.safe_load((ROOT / "configs" / "agents" / file).read_text())
    assert spec["kind"] == "agent" and spec["name"] == name and spec["type"] == kind
    agent = make_agent(spec["type"], name=spec["name"], **spec["params"])
    assert agent.name == name
    if altitude is not None:
        assert agent.params.altitude_m == altitude
    if kind == "coverage":  # the thesis's single pass, back to the start (thesis.txt l. 1753-1755)
        assert agent.params.passes == 1 and agent.params.return_to_start is True


# --------------------------------------------------------------------------- coverage route
@pytest.mark.parametrize("h", [10.0, 20.0])
def test_track_spacing_is_the_footprint_width(h):
    spacing = 2 * h * TAN_HALF_X
    # obstacle-free: the route's points at the altitude lie exactly on the tracks
    agent, ctx = planned("people_one_side", overrides={"obstacles": []}, altitude_m=h)
    assert ctx.sensor.camera.fov_deg == (45.0, 60.0)
    pts = agent.route[agent.coverage_start:]
    assert np.allclose(pts[:, 2], h)
    xs = np.unique(np.round(pts[:, 0], 9))
    assert np.allclose(np.diff(xs), spacing, atol=1e-9)
    assert xs[0] == pytest.approx(ctx.grid.x_min + spacing / 2)
    assert xs[-1] + spacing / 2 >= ctx.grid.x_max - 1e-9  # the last footprint reaches the far edge
    assert len(xs) == math.ceil(30.0 / spacing)
    # with the building the tracks are the same
    agent_b, _ = planned("people_one_side", altitude_m=h)
    assert np.allclose(agent_b.track_x, xs) and agent_b.spacing_m == pytest.approx(spacing)


def test_overlap_narrows_the_spacing():
    agent, _ = planned("people_one_side", overrides={"obstacles": []}, altitude_m=10, overlap=0.25)
    xs = np.unique(np.round(agent.route[agent.coverage_start:, 0], 9))
    assert np.allclose(np.diff(xs), 0.75 * 20 * TAN_HALF_X, atol=1e-9)


@pytest.mark.parametrize("scenario", ["people_one_side", "two_buildings", "reactor"])
@pytest.mark.parametrize("h", [10.0, 20.0])
def test_route_covers_the_field(scenario, h):
    agent, ctx = planned(scenario, altitude_m=h)
    assert covered_fraction(agent, ctx) == 1.0
    assert agent.skipped == []
    assert np.allclose(agent.route[1:, 2], h)  # vertical leg first, then all at the altitude
    assert np.allclose(agent.route[1, :2], ctx.position[:2])


@pytest.mark.parametrize("scenario", ["random_small_15", "random_tall_15"])
def test_route_covers_random_worlds(scenario):
    for seed in (0, 2, 4):
        agent, ctx = planned(scenario, seed=seed, altitude_m=10)
        assert covered_fraction(agent, ctx) >= 0.99, (scenario, seed)


def _horizontal_clearance(p, boxes):
    """Horizontal distance of ``p`` to the nearest box footprint (0 over a box)."""
    return min(np.linalg.norm(np.maximum(np.maximum(b.lower[:2] - p[:2], p[:2] - b.upper[:2]), 0.0)) for b in boxes)


def _obstacle_free(ctx):
    world = World(ctx.world.bounds, (), ctx.world.min_height_m, ctx.world.max_height_m, ctx.world.uav_radius_m)
    return dataclasses.replace(ctx, world=world, obstacle_mask=np.zeros_like(ctx.obstacle_mask))


def test_routes_around_13m_boxes_at_10m_and_over_them_at_20m():
    seed = 0
    agent10, ctx = planned("random_small_15", seed=seed, altitude_m=10)
    boxes = [ob for ob in ctx.world.obstacles if isinstance(ob, Box)]
    assert len(boxes) == 15 and all(b.upper[2] == 13.0 for b in boxes)
    assert np.allclose(agent10.route[1:, 2], 10.0)  # all at 10 m: around, not over
    pts10 = route_samples(agent10.route, 10.0, step=0.25)
    clearance = np.array([_horizontal_clearance(p, boxes) for p in pts10])
    assert clearance.min() >= ctx.world.uav_radius_m + TIGHT_MARGIN_M - 1e-6
    free10 = make_agent("coverage", altitude_m=10)
    free10.reset(_obstacle_free(ctx), seed)
    crossing = route_samples(free10.route, 10.0, step=0.25)
    assert min(_horizontal_clearance(p, boxes) for p in crossing) == 0.0  # the plain lawnmower hits boxes
    assert len(agent10.route) > len(free10.route)  # so the route detours

    agent20, _ = planned("random_small_15", seed=seed, altitude_m=20)
    free20 = make_agent("coverage", altitude_m=20)
    free20.reset(_obstacle_free(ctx), seed)
    assert np.allclose(agent20.route, free20.route)  # the boxes don't matter at 20 m
    pts20 = route_samples(agent20.route, 20.0, step=0.25)
    assert min(_horizontal_clearance(p, boxes) for p in pts20) == 0.0  # it passes right over boxes


def test_hops_over_13m_boxes_only_into_walled_in_pockets():
    agent, ctx = planned("random_small_15", seed=1, altitude_m=10)  # a pocket walled in at 10 m
    r = agent.route[agent.coverage_start:]
    z = np.unique(np.round(r[:, 2], 9))
    hop = 13.0 + ctx.world.uav_radius_m + agent.params.margin_m + 0.05
    assert np.allclose(z, [10.0, hop])
    for a, b in zip(r[:-1], r[1:]):
        if abs(a[2] - b[2]) > 1e-9:
            assert np.allclose(a[:2], b[:2])  # height changes only by vertical legs
    assert covered_fraction(agent, ctx) >= 0.99


# A box right under the start (top at 10 m: no way straight down to 10 m) and a tree crown
# whose 10 m cross-section the tracks cross.
_BLOCKED_START = {"obstacles": [
    {"type": "box", "center_m": [0, 0, 13], "size_m": [10, 4, 26]},
    {"type": "box", "center_m": [-10, 0, 5], "size_m": [4, 4, 10]},
    {"type": "sphere", "center_m": [5.7, 8, 11], "radius_m": 2.5},
]}


def test_blocked_vertical_leg_routes_at_the_start_height_first():
    agent, ctx = planned("people_one_side", overrides=_BLOCKED_START, altitude_m=10)
    start = ctx.position
    assert not ctx.world.points_visible_from(start, np.array([[start[0], start[1], 10.0]]))[0]
    r = agent.route
    k = int(np.argmax(r[:, 2] < start[2] - 1e-9))  # first point below the start height
    assert k >= 2 and np.allclose(r[:k, 2], start[2])  # routed at 13 m first
    assert np.allclose(r[k - 1, :2], r[k, :2]) and r[k, 2] == pytest.approx(10.0)  # then straight down
    assert np.allclose(r[k:, 2], 10.0)
    sphere = ctx.world.obstacles[2]
    pts = route_samples(r, 10.0, step=0.1)
    assert sphere.signed_distance(pts).min() >= ctx.world.uav_radius_m + agent.params.margin_m - 1e-6
    assert covered_fraction(agent, ctx) == 1.0


# --------------------------------------------------------------------------- flights
def _assert_safe(run: dict) -> None:
    assert not run["terminated"]
    assert run["truncated"] or run["landed"]
    assert all(row["collisions"] == 0 for row in run["curve"])
    world = run["world"]
    assert world.signed_distance(run["path"]).min() >= world.uav_radius_m - 1e-9


@pytest.mark.parametrize("scenario, seed, budget, h", [
    ("people_one_side", 0, None, 10),
    ("two_buildings", 0, None, 10),
    ("reactor", 0, None, 10),
    ("random_tall_15", 0, 120, 10),
    ("random_tall_15", 1, 120, 10),
    ("random_tall_15", 2, 120, 20),
    ("random_small_15", 1, 120, 10),
    ("random_small_15", 1, 120, 20),
])
def test_coverage_flights_never_collide(scenario, seed, budget, h):
    run = episode("coverage", scenario, seed, budget, altitude_m=h)
    _assert_safe(run)
    agent = run["agent"]
    assert agent.n_unsafe == 0
    # it flies its planned polyline (one pass, then the way back): the legs are straight as flown
    assert distance_to_polyline(run["path"], agent.waypoints).max() < 0.05


@pytest.mark.parametrize("scenario, seed, budget", [
    ("people_one_side", 0, None),
    ("people_one_side", 1, None),
    ("people_one_side", 2, None),
    ("two_buildings", 0, None),
    ("reactor", 0, None),
    ("random_tall_15", 0, 120),
    ("random_tall_15", 1, 120),
    ("random_tall_15", 2, 120),
    ("random_small_15", 0, 120),
])
def test_random_flights_never_collide(scenario, seed, budget):
    run = episode("random", scenario, seed, budget)
    _assert_safe(run)
    assert run["agent"].n_hovers == 0
    assert run["steps"] >= 10


def test_coverage_flight_with_blocked_start_and_a_tree():
    env = env_for("people_one_side", _BLOCKED_START)
    run = run_episode(env, make_agent("coverage", altitude_m=10), 0)
    run["world"] = env.instance.world
    _assert_safe(run)


def test_coverage_repeating_until_the_budget_flies_the_route_back_when_done():
    # passes=None: the previous behaviour (the default flies one pass, see test_coverage_pass.py)
    run = episode("coverage", "people_one_side", 0, None, altitude_m=20, passes=None)  # a short route, 150 s
    _assert_safe(run)
    agent = run["agent"]
    end = agent.route[-1]
    first = agent.route[agent.coverage_start]
    path = run["path"]
    t_end = int(np.argmax(np.linalg.norm(path - end, axis=1) < 1e-6))
    assert t_end > 0
    assert np.linalg.norm(path[t_end:] - first, axis=1).min() < 1e-4  # back at the first coverage point


def test_random_sampling_lowers_the_rse():
    # with a detector as good as the ch. 6 model at every height (detection_model: null, the
    # classifier's rates); the ch. 3 YOLO fit of the default scenario makes random heights a
    # loss (false positives above ~12 m, blind from 20 m): docs/fidelity.md
    env = SearchEnv("people_one_side", overrides={"sensor": {"detection_model": None}})
    runs = [run_episode(env, make_agent("random"), s) for s in (0, 1, 2)]
    initial = runs[0]["curve"][0]["rse"]
    final = np.mean([r["curve"][-1]["rse"] for r in runs])
    assert final < initial


# --------------------------------------------------------------------------- seeding
class _Recorder:
    def __init__(self, inner):
        self.inner, self.name, self.actions = inner, inner.name, []

    def reset(self, context, seed=None):
        self.actions = []
        self.inner.reset(context, seed)

    def act(self, observation, context):
        a = self.inner.act(observation, context)
        self.actions.append(np.array(a))
        return a


@pytest.mark.parametrize("spec", ["random", "coverage"])
def test_same_seed_same_actions(spec):
    env = env_for("people_one_side")
    runs = []
    for seed in (3, 3, 4):
        rec = _Recorder(make_agent(spec))
        run_episode(env, rec, seed, options={"flight": {"budget_s": 25}})
        runs.append(np.array(rec.actions))
    assert runs[0].shape == runs[1].shape and np.array_equal(runs[0], runs[1])
    if spec == "random":  # other draws
        assert runs[0].shape != runs[2].shape or not np.array_equal(runs[0], runs[2])


# --------------------------------------------------------------------------- boxed in
def _caged(half: float):
    ctx = context_for("people_one_side")
    c = ctx.position
    t = 0.2
    walls = []
    for axis in range(3):
        for sign in (-1, 1):
            center = c.copy()
            center[axis] += sign * (half + t / 2)
            size = np.full(3, 2 * half + 2 * t)
            size[axis] = t
            walls.append(Box(center, size))
    world = World(ctx.world.bounds, tuple(walls), ctx.world.min_height_m, ctx.world.max_height_m, ctx.world.uav_radius_m)
    return dataclasses.replace(ctx, world=world)


def test_random_sampling_boxed_in_rescues_or_hovers():
    agent = make_agent("random", max_draws=512)
    ctx = _caged(1.3)  # nothing 2 m away is reachable, short legs are
    agent.reset(ctx, 0)
    wps = ctx.mapping.to_waypoints(agent.act(None, ctx))
    leg = np.linalg.norm(wps[-1] - ctx.position)
    assert 0.2 <= leg <= 3.0 and agent.n_rescues == 1
    assert ctx.world.points_visible_from(ctx.position, wps[-1][None])[0]

    ctx = _caged(0.55)  # no room at all: hover
    agent.reset(ctx, 0)
    wps = ctx.mapping.to_waypoints(agent.act(None, ctx))
    assert np.allclose(wps, ctx.position, atol=1e-5) and agent.n_hovers == 1


def test_footprint_union_on_the_lattice_is_the_pairwise_answer():
    """The coverage planner's rasterised footprint union gives exactly the pairwise
    comparison's answer: on the thesis grid (poses at random and exactly a half-width from a
    cell centre, where the 1e-9 tolerance decides) and on scattered points (its fallback)."""
    from ipp_gym.baselines.coverage import _footprint_union, _footprint_union_pairwise
    from ipp_gym.config import load_scenario
    from ipp_gym.scenario import build

    inst = build(load_scenario("people_one_side"), 0)
    cells = inst.grid.centers[~inst.obstacle_mask]
    rng = np.random.default_rng(5)
    for hx, hy in ((4.125, 3.0), (0.375, 0.375), (20.0, 0.1)):
        poses = np.c_[rng.uniform(-20, 20, 12), rng.uniform(-20, 20, 12), np.full(12, 10.0)]
        edge = cells[rng.integers(len(cells), size=6)]
        poses[:6, 0] = edge[:, 0] + rng.choice([-1.0, 1.0], 6) * hx
        poses[:6, 1] = edge[:, 1] + rng.choice([-1.0, 1.0], 6) * hy
        fast = _footprint_union(cells, poses, hx, hy)
        assert np.array_equal(fast, _footprint_union_pairwise(cells, poses, hx, hy))
        assert 0 < fast.sum() < len(cells)
    scattered = rng.uniform(-10, 10, (50, 2))
    poses = rng.uniform(-10, 10, (20, 3))
    assert np.array_equal(_footprint_union(scattered, poses, 2.0, 1.0),
                          _footprint_union_pairwise(scattered, poses, 2.0, 1.0))
    assert not _footprint_union(cells, np.empty((0, 3)), 1.0, 1.0).any()
