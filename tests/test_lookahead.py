"""The reference planner (issue 28): its look model against closed forms, its shot clock
against the env's, and its flights (collision-free, deterministic)."""

from __future__ import annotations

import numpy as np
import pytest

from ipp_gym.agents.lookahead import (LookaheadPlanner, _profile, classification_gain, detection_rates,
                                      height_ladder, look_heights, look_quality, squared_error_fall)
from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.envs import SearchEnv
from ipp_gym.scenario import build
from ipp_gym.trajectory import measurement_times

V1_ENV = dict(contact="terminate", reward="search", budget_end="terminated", min_leg_m=1.0, action_frame="relative")


def test_the_rest_to_rest_profile_is_the_septic_smoothstep():
    tau = np.linspace(0, 1, 1001)
    s = _profile(tau)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0)
    ds = np.gradient(s, tau)
    assert abs(ds[0]) < 1e-6 and abs(ds[-1]) < 1e-3 and ds.min() >= -1e-9   # at rest at both ends, monotone
    assert s[500] == pytest.approx(0.5)                                       # symmetric


def test_look_quality_is_the_recall_over_one_plus_the_false_boxes_and_zero_when_blind():
    sensor = build("people_one_side", 0).sensor
    det = sensor.objects
    hs = np.array([4.0, 10.0, 15.0, det.h_sat_m, 24.0])
    q = look_quality(sensor, hs)
    want = [float(det.recall(h)) / (1 + float(det.false_rate(h))) for h in hs]
    assert np.allclose(q, want)
    assert q[3] == 0 and q[4] == 0                                           # from h_sat up it sees nothing
    search, confirm = look_heights(sensor, 2.05, 25.95, 1.0)
    assert confirm < search < det.h_sat_m                                     # the sweep height is above the recall peak
    assert confirm == pytest.approx(det.h_opt_m, abs=1.0)


def test_the_height_ladder_runs_from_the_confirm_to_the_search_height_in_steps():
    assert height_ladder(17.05, 10.05, 1.0) == pytest.approx([10.05 + k for k in range(8)])
    assert height_ladder(12.0, 10.0, 0.5) == pytest.approx([10.0, 10.5, 11.0, 11.5, 12.0])
    assert height_ladder(11.0, 10.0, 3.0) == pytest.approx([10.0, 11.0])       # the two ends are always rungs
    assert height_ladder(9.0, 12.0, None) == [9.0, 12.0]                          # null: choices 1-4's two heights
    assert height_ladder(10.0, 10.0, 1.0) == [10.0]
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    ctx = env.planning_context()
    h_sat = build("people_one_side", 0).sensor.objects.h_sat_m
    var0 = float(np.max(ctx.belief.uncertainty))
    search, confirm = look_heights(ctx.sensor, ctx.mapping.low[2], ctx.mapping.high[2], var0)
    two, ladder = make_agent("lookahead", height_step_m=None), make_agent("lookahead")
    two.reset(ctx, 0)
    ladder.reset(ctx, 0)
    assert list(two._heights) == sorted([search, confirm])
    assert ladder._heights[0] == confirm and ladder._heights[-1] == search and len(ladder._heights) == 8
    assert np.all(np.diff(ladder._heights) > 0) and ladder._heights.max() < h_sat
    assert set(np.unique(ladder._lattice[:, 3]).astype(int)) == set(range(8))    # every rung has viewpoints


def _planner(scenario="people_one_side", seed=0, **kw):
    env = SearchEnv(scenario, **kw)
    env.reset(seed=seed)
    agent = make_agent("lookahead")
    ctx = env.planning_context()
    agent.reset(ctx, seed)
    return env, agent, ctx


def _random_map_and_look(agent, ctx, seed, node):
    """A random map (variance below the prior, mean in [0, 1]), the lattice pose at fraction
    ``node`` of the planner's lattice, its look height index and the cells inside its camera
    rectangle (the obstacle mask's left out)."""
    rng = np.random.default_rng(seed)
    var = np.asarray(ctx.belief.uncertainty, dtype=float) * rng.uniform(0.2, 1.0, ctx.grid.n)
    mean = rng.uniform(0, 1, ctx.grid.n)
    pose = agent._lattice[int(len(agent._lattice) * node), :3]
    k = int(np.abs(agent._heights - pose[2]).argmin())
    hx, hy = ctx.sensor.camera.half_extent(agent._heights[k])
    c = ctx.grid.centers
    inside = ((np.abs(c[:, 0] - pose[0]) <= hx) & (np.abs(c[:, 1] - pose[1]) <= hy)
              & ~np.asarray(ctx.obstacle_mask, bool))
    return var, mean, pose, k, inside


def test_a_look_is_valued_as_the_closed_form_over_its_exact_footprint():
    env, agent, ctx = _planner()
    agent.params = agent.params.model_copy(update={"found_weight": 0.0})     # choices 1-2's value alone
    agent._setup(ctx)
    var = np.asarray(ctx.belief.uncertainty, dtype=float).copy()
    rng = np.random.default_rng(1)
    var *= rng.uniform(0.2, 1.0, var.size)
    mean = rng.uniform(0, 1, var.size)
    weight = 1.0 + 4.0 * mean
    key = int(agent._snap(agent._lattice[len(agent._lattice) // 2, None, :3])[0])
    pose, k = agent._node(key)
    cells = ctx.sensor.shot(pose, ctx.grid, ctx.world, ctx.obstacle_mask).cells
    r2 = float(ctx.sensor.noise.variance(pose[2]))
    q = float(look_quality(ctx.sensor, np.array([pose[2]]))[0])
    want = float(np.sum(q * weight[cells] * var[cells] ** 2 / (var[cells] + r2)))
    got = agent._look_values(ctx, var, agent._cell_terms(mean), pose[None])[0]          # footprints: exact
    assert 0 <= k < len(agent._heights) and got == pytest.approx(want, rel=1e-12)
    # footprints: rectangle (the default): the same sum over the camera rectangle at the pose,
    # the obstacle mask's cells excluded, through the integral image
    hx, hy = ctx.sensor.camera.half_extent(agent._heights[k])
    c = ctx.grid.centers
    inside = ((np.abs(c[:, 0] - pose[0]) <= hx) & (np.abs(c[:, 1] - pose[1]) <= hy)
              & ~np.asarray(ctx.obstacle_mask, bool))
    q_k = agent._quality[k]
    r2_k = agent._r2[k]
    want_rect = float(np.sum(q_k * weight[inside] * var[inside] ** 2 / (var[inside] + r2_k)))
    assert agent._rect_values(ctx, var, agent._cell_terms(mean), pose[None])[0] == pytest.approx(want_rect, rel=1e-9)
    agent.params = agent.params.model_copy(update={"footprints": "exact"})
    after = agent._apply_looks(ctx, var, pose[None])
    assert np.allclose(after[cells], var[cells] * r2 / (var[cells] + r2))   # the diagonal Kalman update
    untouched = np.setdiff1d(np.arange(var.size), cells)
    assert np.array_equal(after[untouched], var[untouched])


def test_the_squared_error_fall_is_the_expectation_over_truth_and_reading():
    rng = np.random.default_rng(7)
    mu, k = rng.uniform(-0.1, 1.1, 200), rng.uniform(0, 1, 200)
    rec, fal, z0 = rng.uniform(0, 1, 200), rng.uniform(0, 0.3, 200), 12 / 255
    got = squared_error_fall(mu, k, rec, fal, 1.0, z0)
    p = np.clip(mu, 0, 1)
    want = np.zeros_like(mu)
    for t, pt in ((1.0, p), (0.0, 1 - p)):                      # every (truth, reading) case, enumerated
        for z, pz in ((1.0, rec if t else fal), (z0, 1 - rec if t else 1 - fal)):
            post = mu + k * (z - mu)                            # the Kalman update of the cell
            want += pt * pz * ((mu - t) ** 2 - (post - t) ** 2)
    assert np.allclose(got, want, atol=1e-12)
    assert np.allclose(squared_error_fall(mu, 0.0, rec, fal, 1.0, z0), 0.0)             # no gain, no change
    m = np.clip(mu, 0, 1)
    assert np.allclose(squared_error_fall(m, k, 1.0, 0.0, 1.0, 0.0), (2 * k - k * k) * m * (1 - m))
    assert np.all(squared_error_fall(m, k, 0.0, 1.0, 1.0, 0.0) <= 1e-12)                # a look that lies


def test_the_squared_error_value_counts_the_detector_s_rates_over_the_footprint():
    env, agent, ctx = _planner()
    agent.params = agent.params.model_copy(update={"value": "squared_error"})
    agent._setup(ctx)
    det = ctx.sensor.objects
    rec, fal, z1, z0 = detection_rates(ctx.sensor, agent._heights)
    assert np.allclose(rec, [det.recall(h) for h in agent._heights]) and z1 == 1 and z0 == ctx.sensor.miss_reading
    area = np.prod(2 * agent._half, axis=1)
    assert np.allclose(fal, det.false_boxes_per_image * 0.75 * 2.0 / area)            # one person-sized box a picture
    assert detection_rates(ctx.sensor, np.array([det.h_sat_m]))[0][0] == 0           # blind from h_sat up
    var, mean, pose, k, inside = _random_map_and_look(agent, ctx, seed=2, node=1 / 3)
    gain = var[inside] / (var[inside] + agent._r2[k])
    want = float(np.sum(squared_error_fall(mean[inside], gain, rec[k], fal[k], 1.0, z0)))
    assert agent._rect_values(ctx, var, agent._cell_terms(mean), pose[None])[0] == pytest.approx(want, rel=1e-9)
    # a cell already seen that may hold a person is worth more than a fresh one at the prior
    # (the variance value says the opposite: σ⁴/(σ² + r²) falls with σ²)
    fresh = squared_error_fall(0.1, 1.82 / (1.82 + agent._r2[k]), rec[k], fal[k], 1.0, z0)
    seen = squared_error_fall(0.4, 0.5 / (0.5 + agent._r2[k]), rec[k], fal[k], 1.0, z0)
    assert seen > 1.5 * fresh


def _enumerated_gain(mu, k, rec, fal, z0, th, p):
    """The expected change in the right found / not-found call, every (truth, reading) case
    enumerated, for a chance of a person p."""
    want = np.zeros_like(mu)
    for t, pt in ((1, p), (0, 1 - p)):
        for z, pz in ((1.0, rec if t else fal), (z0, 1 - rec if t else 1 - fal)):
            post = mu + k * (z - mu)
            right_after = (post >= th) == bool(t)               # the call after the look is right
            right_now = (mu >= th) == bool(t)
            want += pt * pz * (right_after.astype(float) - right_now.astype(float))
    return want


def test_the_classification_gain_is_the_expectation_over_truth_and_reading():
    rng = np.random.default_rng(8)
    mu, k = rng.uniform(-0.1, 1.1, 400), rng.uniform(0, 1, 400)
    rec, fal, z0, th = rng.uniform(0, 1, 400), rng.uniform(0, 0.3, 400), 12 / 255, 0.5
    got = classification_gain(mu, k, rec, fal, 1.0, z0, th)
    assert np.allclose(got, _enumerated_gain(mu, k, rec, fal, z0, th, np.clip(mu, 0, 1)), atol=1e-12)
    # choice 8: a cell the map calls a person is one (p = 1 there), the rest as before
    called = classification_gain(mu, k, rec, fal, 1.0, z0, th, called_is_person=True)
    p8 = np.where(mu >= th, 1.0, np.clip(mu, 0, 1))
    assert np.allclose(called, _enumerated_gain(mu, k, rec, fal, z0, th, p8), atol=1e-12)
    assert np.array_equal(called[mu < th], got[mu < th]) and (called[mu >= th] <= 0).all()
    # a called cell a miss drops: −(1 − R), whatever its mean
    assert classification_gain(0.6, 0.5, 0.9, 0.01, 1.0, 0.0, 0.5, True) == pytest.approx(-0.1)
    assert np.allclose(classification_gain(mu, 0.0, rec, fal, 1.0, z0, th), 0.0)      # no gain, no change
    # a cell below the threshold that a hit lifts and a miss leaves: p·R − (1 − p)·F
    assert classification_gain(0.4, 0.5, 0.9, 0.01, 1.0, 0.0, 0.5) == pytest.approx(0.4 * 0.9 - 0.6 * 0.01)
    # a cell above it that a miss drops: −p(1 − R) + (1 − p)(1 − F)
    assert classification_gain(0.6, 0.5, 0.9, 0.01, 1.0, 0.0, 0.5) == pytest.approx(-0.6 * 0.1 + 0.4 * 0.99)


def test_the_found_weight_adds_the_classification_gain_over_the_footprint():
    env, agent, ctx = _planner()
    agent.params = agent.params.model_copy(update={"found_weight": 2.0, "found_heights": "all"})   # choice 7
    agent._setup(ctx)
    rec, fal, z1, z0 = agent._rates
    var, mean, pose, k, inside = _random_map_and_look(agent, ctx, seed=3, node=1 / 2)
    v, m = var[inside], mean[inside]
    want = float(np.sum(agent._quality[k] * (1 + 4.0 * m) * v * v / (v + agent._r2[k])
                        + 2.0 * classification_gain(m, v / (v + agent._r2[k]), rec[k], fal[k], z1, z0, 0.5)))
    assert agent._rect_values(ctx, var, agent._cell_terms(mean), pose[None])[0] == pytest.approx(want, rel=1e-9)
    # footprints: exact, the same sum over the exact look of the node the pose snaps to
    key = int(agent._snap(pose[None])[0])
    node, kn = agent._node(key)
    cells = ctx.sensor.shot(node, ctx.grid, ctx.world, ctx.obstacle_mask).cells
    v, m, r2 = var[cells], mean[cells], agent._r2[kn]
    want_exact = float(np.sum(agent._quality[kn] * (1 + 4.0 * m) * v * v / (v + r2)
                              + 2.0 * classification_gain(m, v / (v + r2), rec[kn], fal[kn], z1, z0, 0.5)))
    got = agent._look_values(ctx, var, agent._cell_terms(mean), node[None])[0]
    assert got == pytest.approx(want_exact, rel=1e-12)
    # the design note's figures at the confirm height: a possible person (μ 0.4, σ² 0.3) gains
    # about 0.36 a unit weight, a fresh cell at the prior (μ 0.1, σ² 1.82) about 0.09
    k0 = int(np.argmax(agent._quality))
    seen = classification_gain(0.4, 0.3 / (0.3 + agent._r2[k0]), rec[k0], fal[k0], z1, z0, 0.5)
    fresh = classification_gain(0.1, 1.82 / (1.82 + agent._r2[k0]), rec[k0], fal[k0], z1, z0, 0.5)
    assert seen == pytest.approx(0.36, abs=0.01) and fresh == pytest.approx(0.09, abs=0.01)
    # choice 8 (person_chance: called): the same sum with p = 1 on the cells called people
    agent.params = agent.params.model_copy(update={"person_chance": "called"})
    agent._setup(ctx)
    want8 = float(np.sum(agent._quality[kn] * (1 + 4.0 * m) * v * v / (v + r2)
                         + 2.0 * classification_gain(m, v / (v + r2), rec[kn], fal[kn], z1, z0, 0.5, True)))
    assert agent._look_values(ctx, var, agent._cell_terms(mean), node[None])[0] == pytest.approx(want8, rel=1e-12)
    assert (m >= 0.5).any() and want8 < want_exact     # the footprint holds called cells, now worth less
    # choice 9 (found_heights: confirm): the found term at the confirm height alone
    agent.params = agent.params.model_copy(update={"person_chance": "mean", "found_heights": "confirm"})
    agent._setup(ctx)
    k0 = int(np.argmax(agent._quality))
    assert agent._found_on.tolist() == [float(i == k0) for i in range(len(agent._heights))]
    for kk in range(len(agent._heights)):
        g = agent._cell_gain(kk, v, agent._cell_terms(m))
        base = agent._quality[kk] * (1 + 4.0 * m) * v * v / (v + agent._r2[kk])
        found = 2.0 * classification_gain(m, v / (v + agent._r2[kk]), rec[kk], fal[kk], z1, z0, 0.5)
        assert np.allclose(g, base + (found if kk == k0 else 0.0), rtol=1e-12, atol=0)
    # weight 0 is choices 1-6 exactly
    agent.params = agent.params.model_copy(update={"found_weight": 0.0})
    agent._setup(ctx)
    w = agent._cell_terms(mean)
    assert w.ndim == 1 and np.array_equal(w, 1.0 + 4.0 * np.clip(mean, 0, 1))


def test_the_legs_shoot_on_the_env_s_clock():
    env, agent, ctx = _planner()
    start = np.asarray(ctx.position, dtype=float)
    phase = 2.5
    ends, dur, shots, leg_of, nphase, hops = agent._legs(ctx, start, phase, 150.0)
    assert len(ends) > 10
    f = ctx.sensor.frequency_hz
    for j in range(0, len(ends), max(len(ends) // 10, 1)):
        times, next_phase = measurement_times(float(dur[j]), f, phase)
        assert np.count_nonzero(leg_of == j) == len(times)
        assert nphase[j] == pytest.approx(next_phase)
        expect = start + _profile(times / dur[j])[:, None] * (ends[j] - start)
        assert np.allclose(shots[leg_of == j], expect)


def test_every_leg_it_flies_is_clear_and_it_plans_the_same_way_twice():
    env = SearchEnv("procedural_search", n_waypoints=1, **V1_ENV)
    a = run_episode(env, make_agent("lookahead"), seed=3)
    b = run_episode(env, make_agent("lookahead"), seed=3)
    assert a["curve"][-1]["collisions"] == 0
    assert [r["rse"] for r in a["curve"]] == [r["rse"] for r in b["curve"]]
    assert a["curve"][-1]["rse"] < a["curve"][0]["rse"]                         # it ends better than the prior
    assert float(np.max(a["shot_poses"][:, 2])) < build("procedural_search", 3).sensor.objects.h_sat_m


def test_parameters_are_validated():
    with pytest.raises(Exception, match="depth"):
        make_agent("lookahead", depth=0)
    with pytest.raises(Exception, match="value"):
        make_agent("lookahead", value="entropy")
    with pytest.raises(Exception, match="found_weight"):
        make_agent("lookahead", found_weight=-1)
    with pytest.raises(Exception, match="person_chance"):
        make_agent("lookahead", person_chance="posterior")
    with pytest.raises(Exception, match="found_heights"):
        make_agent("lookahead", found_heights="low")
    with pytest.raises(Exception, match="found_threshold"):
        make_agent("lookahead", found_threshold=1.5)
    with pytest.raises(Exception, match="height_step_m"):
        make_agent("lookahead", height_step_m=0)
    assert isinstance(make_agent("lookahead", footprints="rectangle"), LookaheadPlanner)


def _boxed_in():
    """random_tall_15 seed 1005 at the pose where choice 9 looped (README, choice 10): most
    of the lattice within reach is hidden behind the tall obstacles."""
    env, agent, ctx = _planner("random_tall_15", seed=1005)
    start = np.array([10.57707796, -6.07430735, 10.04999997])
    return env, agent, ctx, start


def test_segments_flyable_is_points_visible_from_per_origin():
    env, agent, ctx, start = _boxed_in()
    world = ctx.world
    rng = np.random.default_rng(0)
    lat = agent._lattice[:, :3]
    origins = np.vstack([start, lat[rng.choice(len(lat), 4, replace=False)]])
    pts = lat[rng.choice(len(lat), 40, replace=False)]
    batched = world.segments_flyable(np.repeat(origins, len(pts), axis=0), np.tile(pts, (len(origins), 1)))
    per_origin = np.concatenate([world.points_visible_from(o, pts) for o in origins])
    assert np.array_equal(batched, per_origin)
    assert batched.any() and not batched.all()        # the test sees both answers
    assert np.array_equal(world.segments_flyable(start, pts), world.points_visible_from(start, pts))
    with pytest.raises(ValueError, match="3 starts for 2 ends"):
        world.segments_flyable(origins[:3], pts[:2])


def test_routes_reach_hidden_nodes_through_a_visible_end_and_shoot_on_the_clock():
    env, agent, ctx, start = _boxed_in()
    phase, f = 2.5, ctx.sensor.frequency_hz
    world = ctx.world
    straight = agent._legs(ctx, start, phase, 300.0)
    agent.params = agent.params.model_copy(update={"routes": True})
    routed = agent._legs(ctx, start, phase, 300.0)
    n = len(straight[0])
    # the straight legs are unchanged, first and in order; each is its own first segment
    for a, b in zip(straight[:5], routed[:5]):
        if a.ndim and len(a) == n:
            assert np.array_equal(a, b[:n])
    assert np.array_equal(routed[5][:n], straight[0])
    shots_straight = np.count_nonzero(straight[3] < n)
    assert np.array_equal(routed[2][:shots_straight], straight[2])
    ends, dur, shots, leg_of, nphase, hops = routed
    extra = np.arange(n, len(ends))
    assert n == 10 and extra.size == 6                  # 6 of the 181 hidden nodes reached around the obstacles
    assert not world.points_visible_from(start, ends[extra]).any()
    assert world.segments_flyable(hops[extra], ends[extra]).all()
    assert all(any(np.array_equal(h, e) for e in straight[0]) for h in hops[extra])   # through a visible end
    reach = agent.params.max_leg_periods * ctx.speed_mps / f
    d1 = np.linalg.norm(hops[extra] - start, axis=1)
    total = d1 + np.linalg.norm(ends[extra] - hops[extra], axis=1)
    assert (total <= reach + 1e-9).all()
    # the shortest such path: no other visible end gives a shorter flyable one
    for j in extra[:: max(extra.size // 8, 1)]:
        via = straight[0]
        ok = world.segments_flyable(via, np.repeat(ends[j][None], len(via), axis=0))
        alt = np.linalg.norm(via - start, axis=1) + np.linalg.norm(ends[j] - via, axis=1)
        assert total[j - n] <= alt[ok].min() + 1e-9
    # shots on the sensor's clock along the two segments
    for j in extra[:: max(extra.size // 8, 1)]:
        times, next_phase = measurement_times(float(dur[j]), f, phase)
        mine = shots[leg_of == j]
        assert len(mine) == len(times) and nphase[j] == pytest.approx(next_phase)
        for p in mine:
            on = [np.linalg.norm(np.cross(b - a, p - a)) / np.linalg.norm(b - a) < 1e-6
                  and -1e-9 <= np.dot(p - a, b - a) <= np.dot(b - a, b - a) + 1e-9
                  for a, b in ((start, hops[j]), (hops[j], ends[j]))]
            assert any(on)


def test_with_routes_every_leg_it_flies_is_clear():
    env = SearchEnv("random_tall_15", n_waypoints=1, overrides={"flight": {"budget_s": 90.0}})
    out = run_episode(env, make_agent("lookahead", routes=True), seed=1005)
    assert out["curve"][-1]["collisions"] == 0
    assert out["curve"][-1]["rse"] < out["curve"][0]["rse"]
