import types

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import max_cycles_test, parallel_api_test, parallel_seed_test, render_test  # noqa: E402

from ipp_gym.agents.registry import make_agent  # noqa: E402
from ipp_gym import multi_search_v0  # noqa: E402
from ipp_gym.envs import SearchEnv  # noqa: E402

# An obstacle-free field flown with straight single-waypoint plans: random actions do not
# crash, so PettingZoo's step-count tests see whole episodes.
SAFE = dict(scenario="green_blobs", n_uavs=2, n_waypoints=1, start_spacing_m=6.0)
# the thesis's rules (the class defaults; the module's factories default to the learnable ones)
THESIS = dict(contact="terminate", reward="thesis", trace_info=True)


def test_parallel_api():
    parallel_api_test(multi_search_v0.parallel_env(n_uavs=3), num_cycles=30)
    parallel_api_test(multi_search_v0.parallel_env(**SAFE), num_cycles=30)


def test_parallel_seed():
    parallel_seed_test(lambda: multi_search_v0.parallel_env(n_uavs=2), num_cycles=10)
    parallel_seed_test(lambda: multi_search_v0.parallel_env(scenario="random_small_15", n_uavs=2), num_cycles=10)


def test_max_cycles():
    mod = types.SimpleNamespace(
        parallel_env=lambda **kw: multi_search_v0.parallel_env(**{**SAFE, **kw}),
        env=lambda **kw: multi_search_v0.env(**{**SAFE, **kw}),
    )
    max_cycles_test(mod)


def test_render():
    # render_test builds one env with "human" only to read its metadata (rgb_array is the mode)
    render_test(lambda render_mode=None: multi_search_v0.env(
        render_mode=None if render_mode == "human" else render_mode, n_uavs=2))
    e = multi_search_v0.parallel_env(n_uavs=3, render_mode="rgb_array")
    e.reset(seed=0)
    img = e.render()
    assert img.ndim == 3 and img.dtype == np.uint8 and img.std() > 10


@pytest.mark.parametrize("scenario", ["people_one_side", "random_small_15", "people_one_side_og"])
def test_one_uav_flies_searchenvs_episode(scenario):
    for seed in (0, 1):
        single = SearchEnv(scenario, trace_info=True)
        # the class against the class: multi_search_v0's factory pins the per-cell detector (it
        # predates the object-level one), SearchEnv itself flies the scenario as it is
        multi = multi_search_v0.parallel_env(scenario=scenario, n_uavs=1, **THESIS, scenario_pin=None)
        o1, _ = single.reset(seed=seed)
        o2, _ = multi.reset(seed=seed)
        assert np.array_equal(o1["belief"], o2["uav_0"]["belief"])
        agent = make_agent("random")
        agent.reset(single.planning_context(), seed)
        steps = 0
        while True:
            a = agent.act(o1, single.planning_context())
            r1 = single.step(a)
            r2 = multi.step({"uav_0": a})
            steps += 1
            o1 = r1[0]
            for key in ("belief", "pose", "budget"):
                assert np.array_equal(r1[0][key], r2[0]["uav_0"][key])
            assert r1[1] == r2[1]["uav_0"] and r1[2] == r2[2]["uav_0"] and r1[3] == r2[3]["uav_0"]
            i1, i2 = r1[4], r2[4]["uav_0"]
            for key in ("rse", "trace", "entropy", "targets_found", "collisions", "elapsed_s", "remaining_s"):
                assert i1[key] == i2[key], key
            assert i1["reward_terms"] == i2["reward_terms"]
            assert np.array_equal(i1["shot_poses"], i2["shot_poses"]) and np.array_equal(i1["path"], i2["path"])
            if r1[2] or r1[3]:
                break
        assert steps > 5 and multi.agents == []


def test_uavs_closer_than_two_radii_collide():
    env = multi_search_v0.parallel_env(scenario="green_blobs", n_uavs=2, n_waypoints=1, start_spacing_m=6.0, **THESIS)
    env.reset(seed=0)
    m = env.planning_context("uav_0").mapping
    p0 = env.planning_context("uav_0").position
    p1 = env.planning_context("uav_1").position
    # both fly to the same point: they meet there
    meet = (p0 + p1) / 2 + np.array([3.0, 0.0, 0.0])
    obs, rew, term, trunc, info = env.step({"uav_0": m.to_action(meet[None]), "uav_1": m.to_action(meet[None])})
    assert term == {"uav_0": True, "uav_1": True}
    end0, end1 = info["uav_0"]["path"][-1], info["uav_1"]["path"][-1]
    assert np.linalg.norm(end0 - end1) == pytest.approx(2 * 0.5, abs=0.02)
    assert info["uav_0"]["reward_terms"]["collision"] == -1.0 and env.agents == []


def test_shared_belief_fuses_every_uav_and_time_is_shared():
    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=2, n_waypoints=1, **THESIS)
    obs, _ = env.reset(seed=0)
    m = env.planning_context("uav_0").mapping
    p = {a: env.planning_context(a).position for a in env.agents}
    acts = {"uav_0": m.to_action(np.array([[12.0, -12.0, 22.0]])), "uav_1": m.to_action((p["uav_1"] + [0, 2, 2])[None])}
    obs, rew, term, trunc, info = env.step(acts)
    assert info["uav_0"]["elapsed_s"] == info["uav_1"]["elapsed_s"]  # one clock
    assert len(info["uav_0"]["shot_poses"]) >= 1 and len(info["uav_1"]["shot_poses"]) >= 1  # uav_1 hovers and shoots
    assert np.array_equal(obs["uav_0"]["belief"], obs["uav_1"]["belief"])  # one belief
    np.testing.assert_allclose(obs["uav_0"]["teammates"][0], obs["uav_1"]["pose"])
