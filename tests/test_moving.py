"""People who move and maps that forget (issue 30, part 1).

The maths against closed forms: the GP's predict is the separable space-time kernel
P0(x, x')·exp(-|t - t'|/tau) conditioned jointly (an independent derivation), the OG's is the
two-state Markov chain's matrix exponential; both are semigroups and return to the prior.
The walk: seeded, query-order free, at its speed, inside the field, never under a building,
the static truth at t = 0. A static scenario draws and flies as before.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.linalg import expm

import ipp_gym
from ipp_gym.config import ConfigError, load_scenario, with_overrides
from ipp_gym.envs import SearchEnv
from ipp_gym.grid import Grid
from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap, advance_to
from ipp_gym.motion import occupancy_correlation_time
from ipp_gym.scenario import build
from ipp_gym.sensors import GaussianNoise, InverseSensorModel, Measurement

MOVING = "people_scattered_moving"


def _gp(tau=5.0, n=6, **kw):
    grid = Grid.from_extent((0, n), (0, n), 1.0)
    return GaussianProcessMap(grid, noise=GaussianNoise(), time_constant_s=tau, **kw)


def _measurement(cells, values, height=5.0):
    return Measurement(np.asarray(cells), np.asarray(values, dtype=float), height)


# ---------------------------------------------------------------------------- the GP's predict
def test_gp_predict_is_the_space_time_kernel_conditioned_jointly():
    """Read cells U at t1, predict to t2 = t1 + dt: the marginal at t2 must be the joint
    GP over (x, t1) and (x, t2) with covariance P0 ⊗ [[1, a], [a, 1]] conditioned on the
    reading, a = exp(-dt/tau) (the OU time kernel): an independent derivation."""
    tau, dt = 3.0, 1.7
    gp = _gp(tau)
    mu0, p0 = gp.mean.copy(), gp.covariance
    cells = np.array([3, 4, 9, 10, 15])
    z = np.array([0.9, 0.7, 0.05, 0.3, 0.6])
    m = _measurement(cells, z)
    r = np.full(cells.size, gp.noise.variance(m.height))
    gp.update(m)
    gp.elapse(dt)

    n = mu0.size
    a = np.exp(-dt / tau)
    joint = np.kron(np.array([[1.0, a], [a, 1.0]]), p0)  # blocks (t1, t1), (t1, t2); (t2, t1), (t2, t2)
    h = np.zeros((cells.size, 2 * n))
    h[np.arange(cells.size), cells] = 1.0  # the reading is of the field at t1
    s = h @ joint @ h.T + np.diag(r)
    k = joint @ h.T @ np.linalg.inv(s)
    mean = np.concatenate([mu0, mu0]) + k @ (z - mu0[cells])
    cov = joint - k @ h @ joint
    np.testing.assert_allclose(gp.mean, mean[n:], atol=1e-10)
    np.testing.assert_allclose(gp.covariance, cov[n:, n:], atol=1e-10)
    assert gp.time_s == pytest.approx(dt)


def test_gp_predict_is_a_semigroup_and_returns_to_the_prior():
    gp = _gp(4.0)
    mu0, p0 = gp.mean.copy(), gp.covariance
    gp.update(_measurement([1, 2, 7, 8], [1.0, 0.9, 0.8, 1.0]))
    one, two = gp.copy(), gp.copy()
    one.elapse(2.5)
    two.elapse(1.0)
    two.elapse(1.5)
    np.testing.assert_allclose(one.mean, two.mean, atol=1e-12)
    np.testing.assert_allclose(one.covariance, two.covariance, atol=1e-12)
    assert gp.trace() < one.trace() < np.trace(p0)  # forgetting raises the uncertainty, toward the prior's
    far = gp.copy()
    far.elapse(1e4)
    np.testing.assert_allclose(far.mean, mu0, atol=1e-12)
    np.testing.assert_allclose(far.covariance, p0, atol=1e-12)


def test_gp_predict_keeps_buildings_pinned_and_float32_close():
    grid = Grid.from_extent((0, 6), (0, 6), 1.0)
    mask = np.zeros(grid.n, dtype=bool)
    mask[[14, 15, 20, 21]] = True
    maps = [GaussianProcessMap(grid, noise=GaussianNoise(), obstacle_mask=mask, time_constant_s=2.0, dtype=d)
            for d in ("float64", "float32")]
    for gp in maps:
        gp.update(_measurement([0, 1, 2, 14], [1.0, 1.0, 0.0, 0.0]))
        gp.elapse(60.0)  # thirty time constants: back at the pinned prior
    ref = GaussianProcessMap(grid, noise=GaussianNoise(), obstacle_mask=mask)
    np.testing.assert_allclose(maps[0].mean, ref.mean, atol=1e-9)
    assert maps[0].mean[mask].max() < 0.03  # the pinned obstacle prior (0.02), not the open field's 0.1
    np.testing.assert_allclose(maps[1].mean, maps[0].mean, atol=1e-5)
    np.testing.assert_allclose(maps[1].covariance, maps[0].covariance, atol=1e-5)


def test_gp_pickles_with_its_prior():
    import pickle

    gp = _gp(2.0)
    gp.update(_measurement([5, 6], [1.0, 1.0]))
    back = pickle.loads(pickle.dumps(gp))
    gp.elapse(1.0)
    back.elapse(1.0)
    np.testing.assert_array_equal(back.mean, gp.mean)
    np.testing.assert_allclose(back.covariance, gp.covariance, atol=1e-15)


def test_without_a_time_constant_nothing_moves():
    grid = Grid.from_extent((0, 6), (0, 6), 1.0)
    for belief in (GaussianProcessMap(grid, noise=GaussianNoise()), OccupancyGridMap(grid, InverseSensorModel())):
        belief.update(_measurement([1, 2], [1.0, 1.0]))
        mean, unc = belief.mean.copy(), belief.total_uncertainty()
        advance_to(belief, 100.0)
        belief.elapse(5.0)
        np.testing.assert_array_equal(belief.mean, mean)
        assert belief.total_uncertainty() == unc


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_elapse_refuses_a_bad_interval(bad):
    with pytest.raises(ValueError, match="dt_s"):
        _gp(2.0).elapse(bad)
    with pytest.raises(ValueError, match="dt_s"):
        OccupancyGridMap(Grid.from_extent((0, 4), (0, 4), 1.0), time_constant_s=2.0).elapse(bad)


# ---------------------------------------------------------------------------- the OG's predict
def test_og_predict_is_the_two_state_markov_chain():
    """Each cell a chain with stationary p0 and relaxation time tau: rates q01 = p0/tau,
    q10 = (1 - p0)/tau; P(occupied at t) from expm(Q t) must be what elapse gives."""
    tau, dt = 2.5, 1.3
    grid = Grid.from_extent((0, 4), (0, 4), 1.0)
    og = OccupancyGridMap(grid, InverseSensorModel(), prior_mean=0.1, time_constant_s=tau)
    og.update(_measurement([0, 1, 2], [1.0, 1.0, 0.0]))
    p_before = og.mean.copy()
    og.elapse(dt)
    p0 = 0.1
    q = np.array([[-p0, p0], [1 - p0, -(1 - p0)]]) / tau  # state 0 empty, 1 occupied
    step = expm(q * dt)
    want = (1 - p_before) * step[0, 1] + p_before * step[1, 1]
    np.testing.assert_allclose(og.mean, want, atol=1e-12)
    two = OccupancyGridMap(grid, InverseSensorModel(), prior_mean=0.1, time_constant_s=tau)
    two.update(_measurement([0, 1, 2], [1.0, 1.0, 0.0]))
    two.elapse(0.5)
    two.elapse(dt - 0.5)
    np.testing.assert_allclose(two.mean, og.mean, atol=1e-12)
    og.elapse(1e3)
    np.testing.assert_allclose(og.mean, 0.1, atol=1e-12)


# ---------------------------------------------------------------------------- the walk
def test_the_walk_is_seeded_and_query_order_free():
    a, b = build(MOVING, 3), build(MOVING, 3)
    times = [0.0, 7.3, 150.0, 12.0, 0.4]
    b.motion.centres_at(150.0)  # b asked for a far time first, then in another order
    for t in times:
        np.testing.assert_array_equal(a.motion.centres_at(t), b.motion.centres_at(t))
        np.testing.assert_array_equal(a.truth_at(t), b.truth_at(t))
    c = build(MOVING, 4)
    assert not np.array_equal(c.motion.centres_at(20.0), a.motion.centres_at(20.0))


def test_the_walk_keeps_its_speed_the_field_and_off_buildings():
    inst = build(MOVING, 0)
    walk = inst.motion
    cfg = inst.config.target_motion
    step = cfg.speed_mps * cfg.step_s
    moved = refused = 0
    prev = walk.centres_at(0.0)
    for k in range(1, 400):
        now = walk.centres_at(k * cfg.step_s)
        d = np.linalg.norm(now - prev, axis=1)
        assert np.all(np.isclose(d, step) | (d == 0.0))  # a step at the speed, or a refused one
        moved += int(np.count_nonzero(d > 0))
        refused += int(np.count_nonzero(d == 0))
        cells = walk.cells_at(k * cfg.step_s)
        for c in cells:
            assert c.size and not inst.obstacle_mask[c].any()
        truth = walk.truth_at(k * cfg.step_s)
        np.testing.assert_array_equal(np.flatnonzero(truth), np.unique(np.concatenate(cells)))
        prev = now
    g = inst.grid
    assert (prev[:, 0] > g.x_min).all() and (prev[:, 0] < g.x_max).all()
    assert moved > 10 * refused > 0  # they walk, and turn at walls and the building


def test_the_truth_at_the_start_is_the_static_one_and_static_draws_are_unchanged():
    static = load_scenario("people_scattered")
    moving = with_overrides(static, {"target_motion": {"speed_mps": 1.0}})
    a, b = build(static, 5), build(moving, 5)
    np.testing.assert_array_equal(a.truth, b.truth_at(0.0))
    assert [c.tolist() for c in a.target_cells] == [c.tolist() for c in b.targets_at(0.0)]
    assert a.motion is None and a.truth_at(99.0) is a.truth
    # a random scenario: every earlier draw is the same with and without the walk
    proc = load_scenario("procedural_search")
    pa, pb = build(proc, 11), build(with_overrides(proc, {"target_motion": {}}), 11)
    assert pa.world.obstacles == pb.world.obstacles
    np.testing.assert_array_equal(pa.start_m, pb.start_m)
    np.testing.assert_array_equal(pa.truth, pb.truth_at(0.0))


def test_a_static_dump_has_no_new_keys():
    """Fingerprints of static scenarios are what they were: the new fields leave the dump at None."""
    d = load_scenario("people_scattered").model_dump()
    assert "target_motion" not in d and "time_constant_s" not in d["map"]
    m = load_scenario(MOVING).model_dump()
    assert m["target_motion"]["speed_mps"] == 0.5 and m["map"]["time_constant_s"] == 2.4


@pytest.mark.parametrize("overrides, where", [
    ({"target_motion": {"speed_mps": -1}}, "target_motion.speed_mps"),
    ({"target_motion": {"step_s": 0}}, "target_motion.step_s"),
    ({"target_motion": {"model": "teleport"}}, "target_motion.model"),
    ({"map": {"time_constant_s": 0}}, "map.time_constant_s"),
    ({"map": {"type": "local_gp", "time_constant_s": 3.0}}, "map.time_constant_s"),
])
def test_bad_motion_configs_are_named(overrides, where):
    with pytest.raises(ConfigError, match=where.replace(".", r"\.")):
        with_overrides(load_scenario("people_scattered"), overrides)


# ---------------------------------------------------------------------------- the env
def test_the_env_reads_each_shot_at_its_time_and_scores_the_truth_now():
    env = SearchEnv(MOVING)
    _, info = env.reset(seed=2)
    inst = env.instance
    total = info["targets_total"]
    rng = np.random.default_rng(0)
    for _ in range(6):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        t = info["elapsed_s"]
        assert env._belief.time_s == pytest.approx(t)  # the map is at the decision's time
        want = inst.metrics(env._belief, t)
        assert info["rse"] == want["rse"] and info["targets_found"] == want["targets_found"]
        assert info["targets_total"] == total
        if term or trunc:
            break
    assert t > 10
    # the truth the metrics read moved with the clock
    assert not np.array_equal(inst.truth_at(0.0), inst.truth_at(t))


def test_moving_ids_are_not_thesis_ids_and_are_registered():
    assert set(ipp_gym.MOVING_ENV_IDS) <= set(ipp_gym.ENV_IDS)
    assert not set(ipp_gym.MOVING_ENV_IDS) & set(ipp_gym.THESIS_ENV_IDS)
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "out of date" warning: these are the newest versions
        env = gym.make("ipp_gym/SearchSafeMoving-v0")
    assert env.unwrapped.instance.moves


def test_a_forgetting_map_ends_uncertain_where_a_static_one_is_sure():
    """The same flight, a map that forgets against one that does not: the time model must
    leave more uncertainty at the end (what was seen long ago is no longer known)."""
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, size=(8, 6)).astype(np.float32)
    out = {}
    for tau in (None, 2.4):
        env = SearchEnv(MOVING, overrides={"map": {"time_constant_s": tau}})
        _, info = env.reset(seed=0)
        for a in actions:
            _, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        out[tau] = (info["trace"], info["elapsed_s"])
    assert out[2.4][0] > out[None][0]


def test_the_team_env_shares_the_clock():
    from ipp_gym import multi_search_moving_v0

    env = multi_search_moving_v0.parallel_env(n_uavs=2)
    obs, infos = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        acts = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, infos = env.step(acts)
        if not env.agents:
            break
    inst = env._instance
    t = env._elapsed
    assert env._belief.time_s == pytest.approx(t)
    first = next(iter(infos.values()))
    assert first["targets_found"] == len(env._found) == inst.metrics(env._belief, t, set(env._found))["targets_found"]
    assert first["rse"] == inst.metrics(env._belief, t)["rse"]  # the map against the truth now


@pytest.mark.parametrize("speed, tau", [(0.5, 2.4), (1.4, 1.0)])
def test_the_shipped_time_constants_are_the_walks_measured_correlation_time(speed, tau):
    """people_scattered_moving's 2.4 s and moving_people's 1.0 s are measurements of the walk
    (ipp_gym.motion.occupancy_correlation_time), not choices: re-measured on 10 seeds."""
    cfg = with_overrides(load_scenario(MOVING), {"target_motion": {"speed_mps": speed}})
    step = cfg.target_motion.step_s
    truths = []
    for seed in range(10):
        inst = build(cfg, seed)
        rows = np.array([inst.truth_at(k * step) for k in range(300)])
        truths.append(rows[:, ~inst.obstacle_mask])
    assert occupancy_correlation_time(truths, step) == pytest.approx(tau, rel=0.06)
    if speed == 0.5:
        assert load_scenario(MOVING).map.time_constant_s == tau
    else:
        from ipp_gym.experiments.config import load_experiment

        exp = load_experiment("moving_people")
        walk = next(s for s in exp.scenarios if getattr(s, "label", None) == "walk_1.4")
        assert walk.overrides == {"target_motion": {"speed_mps": speed}, "map": {"time_constant_s": tau}}


def test_correlation_time_of_an_ou_like_signal_is_its_tau():
    """The estimator on a signal of known correlation time: an AR(1) with e^(-dt/tau)."""
    rng = np.random.default_rng(0)
    dt, tau = 0.5, 3.0
    a = np.exp(-dt / tau)
    x = np.zeros((20000, 4))
    for k in range(1, len(x)):
        x[k] = a * x[k - 1] + np.sqrt(1 - a * a) * rng.normal(size=4)
    got = occupancy_correlation_time([x], dt, max_lag_s=30.0)
    assert got == pytest.approx(tau, rel=0.1)


def test_a_walking_person_once_located_stays_found():
    """found is monotone for walking people (the reward's found term cannot be farmed by
    losing and re-finding someone) and counts people the map located at a look."""
    env = SearchEnv(MOVING)
    _, info = env.reset(seed=0)
    from ipp_gym.agents.registry import make_agent

    agent = make_agent("coverage", altitude_m=10, passes=None, return_to_start=False)
    agent.reset(env.planning_context(), 0)
    found, obs = [], None
    obs = env._observe()
    for _ in range(60):
        obs, _, term, trunc, info = env.step(agent.act(obs, env.planning_context()))
        found.append(info["targets_found"])
        if term or trunc:
            break
    assert found == sorted(found) and found[-1] >= 3  # measured: coverage at 10 m locates 5-7 of 7
    now = env.instance.metrics(env._belief, info["elapsed_s"])["targets_found"]  # without the episode's set
    assert now <= found[-1]


def test_the_reports_prior_row_follows_the_walk(tmp_path):
    """Where people walk the map of not flying is the prior against the truth *then*: the
    report's prior row is the prior map's metric at the end of the budget on each trial's own
    walk, computed here independently from the env the harness flies."""
    from ipp_gym.experiments.config import ExperimentConfig
    from ipp_gym.experiments.harness import run_experiment
    from ipp_gym.experiments.report import _prior_values, load_results, walking_priors

    exp = ExperimentConfig.model_validate({
        "name": "walk_prior", "scenarios": [MOVING, "people_scattered"], "agents": ["random"],
        "seeds": [0, 1], "budget_s": 12, "metrics": ["rse", "targets_found"]})
    run_experiment(exp, tmp_path, workers=1, progress=False)
    res = load_results(tmp_path / "walk_prior")
    priors = _prior_values(res)
    want = []
    for seed in (0, 1):
        env = SearchEnv(MOVING, overrides={"flight": {"budget_s": 12}})
        env.reset(seed=seed)
        want.append(env.instance.metrics(env.instance.new_belief(), 12.0)["rse"])
    assert priors[(MOVING, "rse")] == pytest.approx(np.mean(want), abs=1e-12)
    assert priors[(MOVING, "rse")] != pytest.approx(res.trials[(MOVING, "random")][0].curve["rse"][0], abs=1e-6)
    assert "people_scattered" not in walking_priors(res)  # a static scenario's prior is its first row
    first = [tr.curve["rse"][0] for tr in res.trials[("people_scattered", "random")]]
    assert priors[("people_scattered", "rse")] == pytest.approx(np.mean(first))


@pytest.mark.parametrize("scenario", ["people_scattered", MOVING])
def test_hovering_reads_its_shots_on_a_static_and_a_walking_field(scenario):
    """A hover (the contact rule's, the run-time axis's) takes its shots on the sensor's
    clock: on a static field as before, on a walking one each at its time."""
    env = SearchEnv(scenario, trace_info=True)
    env.reset(seed=0)
    info = env.hover(20.0)
    assert len(info["shot_poses"]) == 3  # 0.15 Hz: shots at 6.67, 13.3 and 20 s
    assert info["elapsed_s"] == pytest.approx(20.0)
    if scenario == MOVING:
        assert env._belief.time_s == pytest.approx(20.0)


def test_looking_again_at_what_was_forgotten_is_not_farmed():
    """The search reward's information term on a map that forgets is the net drop of each
    step, forgetting included: it telescopes to the share of the prior's uncertainty the map
    holds less at the end, so a hover (which re-looks at what it forgot) earns at most its
    weight, 0.5, over an episode, and less than a lawnmower that finds people."""
    import gymnasium as gym

    from ipp_gym.experiments.yardstick import HoverAgent

    env = gym.make("ipp_gym/SearchSafeMoving-v0")
    obs, info = env.reset(seed=0)
    inner = env.unwrapped
    agent = HoverAgent()
    agent.reset(inner.planning_context(), 0)
    prior = inner._prior_uncertainty
    total, ret = 0.0, 0.0
    while True:
        obs, r, term, trunc, info = env.step(agent.act(obs, inner.planning_context()))
        total += info["reward_terms"]["information"]
        ret += r
        if term or trunc:
            break
    final = inner._belief.total_uncertainty()
    assert total == pytest.approx(0.5 * (prior - final) / prior, rel=1e-9, abs=1e-12)
    assert 0.0 <= total <= 0.5
    assert ret < 3.0  # (measured before the fix: a hover returned 7.0 here, a lawnmower 5.9)


def test_a_teams_information_is_the_steps_net_drop():
    from ipp_gym import multi_search_moving_v0

    env = multi_search_moving_v0.parallel_env(n_uavs=2)
    env.reset(seed=1)
    prior = env._prior_uncertainty
    rng = np.random.default_rng(3)
    total = 0.0
    for _ in range(4):
        before = env._belief.total_uncertainty()
        acts = {a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.agents}
        _, _, _, _, infos = env.step(acts)
        step = sum(i["reward_terms"]["information"] for i in infos.values())
        assert step == pytest.approx((before - env._belief.total_uncertainty()) / prior, rel=1e-9, abs=1e-12)
        total += step
        if not env.agents:
            break


@pytest.mark.parametrize("section", [{"random_danger_zones": {"count": 3}}, {"random_start": {}}])
def test_a_scenario_that_draws_only_zones_or_its_start_draws_them_per_seed(section):
    """ScenarioSource caches a fixed world; one that draws danger zones or its start (and
    nothing else) is not fixed: two seeds give two worlds."""
    env = SearchEnv(with_overrides(load_scenario("people_one_side"), section))
    env.reset(seed=0)
    a = (env.instance.world.obstacles, env.instance.start_m.copy())
    env.reset(seed=1)
    b = (env.instance.world.obstacles, env.instance.start_m.copy())
    assert a[0] != b[0] or not np.array_equal(a[1], b[1])
