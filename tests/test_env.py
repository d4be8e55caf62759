import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import ipp_gym
from ipp_gym.envs import SearchEnv

ENV_IDS = sorted(ipp_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, render_mode="rgb_array").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=env_id != "ipp_gym/Search-v0")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_env_checker_without_warnings(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(env, warn=True)


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f")
    return a == b


def _episode(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [(obs, None, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", ["ipp_gym/Search-v0", "ipp_gym/SearchOG-v0", "ipp_gym/SearchRandom-v0"])
def test_same_seed_same_episode(env_id):
    rng = np.random.default_rng(0)
    # a gentle policy (waypoints near the current height band) so episodes last a while
    actions = rng.uniform(-1, 1, size=(40, 3 * ipp_gym.ENV_IDS[env_id]["n_waypoints"])).astype(np.float32)
    for seed in (3, 4):
        a = _episode(gym.make(env_id), seed, actions)
        b = _episode(gym.make(env_id), seed, actions)
        assert len(a) == len(b) and len(a) >= 2
        for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
            assert _same(oa, ob) and ra == rb and _same(ia, ib)


def test_different_seeds_differ_in_readings_and_worlds():
    env = gym.make("ipp_gym/SearchRandom-v0").unwrapped
    env.reset(seed=1)
    w1 = env.instance.world.obstacles
    env.reset(seed=2)
    assert env.instance.world.obstacles != w1
    env.reset(seed=1)
    assert env.instance.world.obstacles == w1


def test_env_pickles_and_continues_identically():
    env = SearchEnv("people_one_side")
    env.reset(seed=5)
    env.step(np.array([-0.8, 0.8, 0.0, -0.8, -0.8, 0.2], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    act = np.array([-0.9, 0.9, 0.1, 0.9, 0.9, 0.1], dtype=np.float32)
    r1 = env.step(act)
    r2 = clone.step(act)
    assert _same(r1[0], r2[0]) and r1[1:4] == r2[1:4] and _same(r1[4], r2[4])


@pytest.mark.parametrize("bad", [np.full(6, np.nan), np.array([0, 0, 0, 0, 0, np.inf]), np.zeros(5), np.zeros((2, 3)), "up"])
def test_bad_actions_raise_before_any_state_changes(bad):
    env = SearchEnv("people_one_side")
    obs0, _ = env.reset(seed=0)
    ctx0 = env.planning_context()
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    ctx1 = env.planning_context()
    assert ctx1.elapsed_s == ctx0.elapsed_s and np.array_equal(ctx1.belief.mean, ctx0.belief.mean)
    assert np.array_equal(ctx1.position, ctx0.position) and ctx1.sensor_phase_s == ctx0.sensor_phase_s
    # and the env still works
    env.step(np.array([-0.9, 0.5, 0.0, -0.9, 0.9, 0.0], dtype=np.float32))


def test_out_of_box_actions_are_clipped_and_flagged():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([-3.0, 0.5, 0.0, -0.9, 0.9, 0.0], dtype=np.float32))
    assert info["action_clipped"] is True
    assert info["waypoints"][0, 0] == pytest.approx(env.planning_context().mapping.low[0])
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([-0.9, 0.5, 0.0, -0.9, 0.9, 0.0], dtype=np.float32))
    assert info["action_clipped"] is False


def test_action_mapping_round_trip_and_bounds():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    m = env.planning_context().mapping
    w = m.to_waypoints(np.array([-1, -1, -1, 1, 1, 1.0]))
    w_world = env.instance.world
    assert w[0, 2] == pytest.approx(w_world.min_height_m + 0.05) and w[1, 2] == pytest.approx(w_world.max_height_m - 0.05)
    assert w[0, 0] == pytest.approx(w_world.bounds.x_min + w_world.uav_radius_m + 0.1)
    a = np.array([0.3, -0.2, 0.7, -0.5, 0.1, 0.0], dtype=np.float32)
    np.testing.assert_allclose(m.to_action(m.to_waypoints(a)), a, atol=1e-6)


def test_scripted_flight_in_two_buildings_keeps_clear():
    env = SearchEnv("two_buildings", n_waypoints=2)
    obs, info = env.reset(seed=0)
    ctx = env.planning_context()
    world = ctx.world
    # around the buildings at 10-14 m, then through the 6 m gap between them; each plan flies
    # one leg through its midpoint, so the minimum-snap path stays on the straight leg
    route = [(-10, -10, 12), (10, -10, 14), (10, 10, 12), (-10, 10, 14), (-10, 0, 12), (10, 0, 12), (10, -10, 10)]
    done = False
    k = 0
    min_clear = np.inf
    here = ctx.position.copy()
    while not done:
        end = np.array(route[k % len(route)], dtype=float)
        k += 1
        wps = np.array([(here + end) / 2, end])
        traj = env.planning_context().plan(wps)
        _, samples = traj.sample(0.02)
        obs, r, term, trunc, info = env.step(ctx.mapping.to_action(wps))
        flown = samples[: max(2, int(info["reward_terms"]["flight_time"] / 0.02))]
        min_clear = min(min_clear, world.signed_distance(flown).min())
        assert not term, f"scripted flight touched something at {info['position']}"
        here = env.planning_context().position.copy()
        done = trunc
    assert min_clear >= world.uav_radius_m
    assert info["remaining_s"] == 0.0 and info["elapsed_s"] == pytest.approx(env.instance.budget_s)
    assert info["collisions"] == 0


def test_plan_into_a_building_stops_at_contact():
    env = SearchEnv("one_building", n_waypoints=1, trace_info=True)
    env.reset(seed=0)
    ctx = env.planning_context()
    world = ctx.world
    start = ctx.position.copy()
    target = np.array([10.0, start[1], start[2]])  # straight through the building at x in [-5, 5]
    obs, r, term, trunc, info = env.step(ctx.mapping.to_action(target[None]))
    assert term and not trunc
    end = info["path"][-1]
    clearance = world.signed_distance(end[None])[0]
    assert abs(clearance - world.uav_radius_m) <= 0.01  # stopped at the contact point (on its safe side)
    assert end[0] < -5.0 + 1e-9  # nothing passes through walls
    assert info["reward_terms"]["collision"] == -1.0 and r < 0
    assert info["collisions"] == 1
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3, dtype=np.float32))


def test_reset_options_override_the_scenario():
    env = SearchEnv("people_one_side")
    _, info = env.reset(seed=0, options={"flight": {"budget_s": 30}})
    assert info["remaining_s"] == 30
    _, info = env.reset(seed=0)
    assert info["remaining_s"] == 150
    _, info = env.reset(seed=0, options={"scenario": "scattered_people"})
    assert env.instance.config.name == "scattered_people"
    from ipp_gym.config import ConfigError

    with pytest.raises(ConfigError, match="budget_s"):
        env.reset(seed=0, options={"flight": {"budget_s": -1}})
    with pytest.raises(ValueError, match="grid"):
        env.reset(seed=0, options={"scenario": "lab"})


def test_planning_context_belief_is_a_copy():
    env = SearchEnv("people_one_side", trace_info=True)
    env.reset(seed=0)
    ctx = env.planning_context()
    from ipp_gym.sensors import Measurement

    ctx.belief.update(Measurement(np.arange(100), np.ones(100), 5.0, noise=ctx.sensor.noise))
    assert np.allclose(env.planning_context().belief.mean[:100], ctx.belief.mean[:100]) is False
    # the context predicts exactly what the env flies
    wps = np.array([[-12.0, 8.0, 12.0], [-8.0, 12.0, 14.0]])
    traj = ctx.plan(wps)
    times = ctx.shot_times(traj)
    _, _, _, _, info = env.step(ctx.mapping.to_action(wps))
    np.testing.assert_allclose(info["shot_poses"], np.atleast_2d(traj.position(times)).reshape(-1, 3))


def test_reward_terms_combine_as_5_1():
    env = SearchEnv("people_one_side", overrides={"objective": {"type": "variance"}})
    env.reset(seed=0)
    ctx = env.planning_context()
    trace0 = ctx.belief.trace()
    wps = np.array([[-12.0, 8.0, 12.0], [-8.0, 12.0, 14.0]])
    _, r, term, _, info = env.step(ctx.mapping.to_action(wps))
    t = info["reward_terms"]
    assert not term and t["collision"] == 0.0
    assert t["information"] == pytest.approx(trace0 - info["trace"])
    assert r == pytest.approx(t["information"] / max(t["flight_time"], 1.0))


def test_measurement_phase_is_carried_across_steps():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    ctx = env.planning_context()
    times = []
    for wps in ([[-12, 8, 12], [-8, 12, 14]], [[-12, 12, 12], [-12, 6, 10]], [[-8, 10, 14], [-12, 4, 12]]):
        elapsed = env.planning_context().elapsed_s
        wps = np.array(wps, dtype=float)
        traj = env.planning_context().plan(wps)
        t_shots = env.planning_context().shot_times(traj)
        env.step(ctx.mapping.to_action(wps))
        times.extend(elapsed + t_shots)
    period = 1 / 0.15
    np.testing.assert_allclose(np.diff(times), period, rtol=1e-9)
    assert times[0] == pytest.approx(period)


def test_render_frame_shows_belief_uncertainty_path_and_shots(tmp_path):
    env = gym.make("ipp_gym/Search-v0", render_mode="rgb_array")
    env.reset(seed=0)
    blank = env.render()
    env.step(np.array([-0.9, 0.6, 0.0, -0.6, 0.9, 0.2], dtype=np.float32))
    img = env.render()
    # two panels of the 30 m field at FRAME_PX_PER_M, side by side under a title strip
    from ipp_gym.render import FRAME_PX_PER_M

    side = int(round(30 * FRAME_PX_PER_M))
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.shape[1] >= 2 * side and img.shape[0] >= side and img.shape[0] % 2 == 0 == img.shape[1] % 2
    assert img.std() > 10  # not a blank canvas
    assert blank.shape == img.shape and np.abs(img.astype(int) - blank.astype(int)).sum() > 0  # the path is drawn
    # the path's red line runs through the frame where the UAV flew: at the start position's pixel
    grid = env.unwrapped.instance.grid
    start = env.unwrapped.instance.start_m
    u = int(round((start[0] - grid.x_min) * FRAME_PX_PER_M))
    v = 24 + int(round((grid.y_max - start[1]) * FRAME_PX_PER_M))
    patch = img[v - 3:v + 4, u - 3:u + 4].reshape(-1, 3).astype(int)
    assert ((patch[:, 0] > 150) & (patch[:, 1] < 120)).any() or ((patch == 255).all(axis=1)).any()
    import matplotlib.pyplot as plt

    plt.imsave(tmp_path / "frame.png", img)
    assert (tmp_path / "frame.png").stat().st_size > 10_000


def test_action_space_seed_survives_reset():
    """Spaces are built once: a seed given to the action space holds across resets, so two
    processes with the same seeds draw the same random actions (issue 11, point 6)."""
    import subprocess
    import sys

    code = ("import gymnasium as gym, ipp_gym\n"
            "env = gym.make('ipp_gym/SearchOG-v0')\n"
            "space = env.action_space\n"
            "env.action_space.seed(5)\n"
            "draws = []\n"
            "for seed in (0, 1):\n"
            "    env.reset(seed=seed)\n"
            "    draws.append(env.action_space.sample())\n"
            "assert env.action_space is space\n"
            "print(' '.join(f'{x:.6f}' for d in draws for x in d))\n")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
            for _ in range(2)]
    assert runs[0] == runs[1] and runs[0].strip()
    ref = gym_space_draws(5, 2)
    np.testing.assert_allclose(np.array(runs[0].split(), dtype=float), ref, atol=1e-6)


def gym_space_draws(seed: int, n: int) -> np.ndarray:
    from gymnasium import spaces

    sp = spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
    sp.seed(seed)
    return np.concatenate([sp.sample() for _ in range(n)])


def test_env_path_is_every_steps_flown_path_in_order_drawn_or_not():
    """env.path (drawn when read, without trace_info) is the start then every step's
    flown positions: the same array as the steps' ``info["path"]`` with ``trace_info``,
    whenever it is read, and across a pickle."""
    lazy = SearchEnv("people_one_side_og", n_waypoints=1, contact="stop", reward="normalised")
    eager = SearchEnv("people_one_side_og", n_waypoints=1, contact="stop", reward="normalised", trace_info=True)
    _, i0 = eager.reset(seed=5)
    lazy.reset(seed=5)
    rng = np.random.default_rng(5)
    steps = [i0["path"]]
    for k in range(12):
        a = rng.uniform(-1, 1, 3).astype(np.float32)
        lazy.step(a)
        steps.append(eager.step(a)[4]["path"][1:])
        if k == 4:
            np.testing.assert_array_equal(lazy.path, np.concatenate(steps))
        if k == 7:
            lazy = pickle.loads(pickle.dumps(lazy))
    np.testing.assert_array_equal(lazy.path, np.concatenate(steps))
    np.testing.assert_array_equal(lazy.path, eager.path)


def test_complex_actions_and_non_mapping_reset_options_are_clear_errors():
    """Issue 27: complex actions were accepted with numpy's ComplexWarning (the imaginary part
    dropped) and non-mapping reset options raised raw errors from deep inside."""
    import warnings

    env = gym.make("ipp_gym/Search-v1")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bad in (np.zeros(6, complex), [0.5j] * 6):
            with pytest.raises(ValueError, match="must be real"):
                env.unwrapped.step(bad)
        with pytest.raises(ValueError, match="numeric array"):
            env.unwrapped.step(["0.1"] * 6)
    for bad in ([1, 2], "flight", 5):
        with pytest.raises(ValueError, match="reset options must be a mapping"):
            env.reset(options=bad)
    env.reset(seed=0, options={})  # an empty mapping is fine
    assert np.isfinite(env.unwrapped.step(np.zeros(6, np.float32))[1])
