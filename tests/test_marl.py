"""multi_search_v0 as MARL libraries take it (issue 13): PettingZoo's own tests, unmodified
and with their default arguments, on the default env; SuperSuit → SB3 without the
project's wrappers; the options that make that possible."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, render_test  # noqa: E402

from ipp_gym import multi_search_moving_v0, multi_search_unknown_v0, multi_search_v0  # noqa: E402
from ipp_gym.envs.multi import MultiSearchEnv  # noqa: E402


#: the PettingZoo ids: the default one, people who walk and obstacles found in flight (issue 30)
MODULES = [multi_search_v0, multi_search_moving_v0, multi_search_unknown_v0]
IDS = [m.__name__.rsplit(".", 1)[1] for m in MODULES]


@pytest.mark.parametrize("mod", MODULES, ids=IDS)
def test_pettingzoo_parallel_api_test_default_env(mod):
    parallel_api_test(mod.parallel_env())


@pytest.mark.parametrize("mod", MODULES, ids=IDS)
def test_pettingzoo_parallel_seed_test_default_env(mod):
    parallel_seed_test(mod.parallel_env)


@pytest.mark.parametrize("mod", MODULES, ids=IDS)
def test_pettingzoo_max_cycles_test_default_env(mod):
    max_cycles_test(mod)


@pytest.mark.parametrize("mod", MODULES, ids=IDS)
def test_pettingzoo_render_test_default_env(mod):
    import matplotlib

    matplotlib.use("Agg")  # "human" draws into a figure without a screen
    render_test(mod.env)


@pytest.mark.parametrize("mod", MODULES, ids=IDS)
def test_pettingzoo_aec_api_test_default_env(mod):
    api_test(mod.env())


def test_default_team_lives_to_the_budget_together():
    """With the module's defaults (contact stop) random UAVs touch things, but nobody ends
    before the others: every UAV is truncated at the same step, none terminated."""
    env = multi_search_v0.parallel_env(n_uavs=3)
    obs, _ = env.reset(seed=0)
    for i, a in enumerate(env.possible_agents):
        env.action_space(a).seed(i)
    contacts = 0
    while env.agents:
        assert env.agents == env.possible_agents
        obs, rew, term, trunc, info = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert not any(term.values())
        contacts += sum(i["contact"] for i in info.values())
    assert all(trunc.values()) and contacts > 0
    assert info["uav_0"]["remaining_s"] == pytest.approx(0.0, abs=1e-9)


def test_team_end_together_ends_everyone_at_a_contact():
    env = MultiSearchEnv("people_one_side", n_uavs=2, n_waypoints=1, team_end="together")
    env.reset(seed=0)
    m = env.mapping
    into = m.to_action(np.array([[0.0, 0.0, 10.0]]))  # the central building
    away = m.to_action((env.position("uav_1") + [0.0, 3.0, 0.0])[None])
    obs, rew, term, trunc, info = env.step({"uav_0": into, "uav_1": away})
    assert term == {"uav_0": True, "uav_1": True} and env.agents == []
    assert info["uav_0"]["contact"] and not info["uav_1"]["contact"]
    assert info["uav_1"]["reward_terms"]["collision"] == 0.0  # the other ends without a penalty


def test_box_observations_for_mlp_policies():
    env = multi_search_v0.parallel_env(observation="box")
    obs, _ = env.reset(seed=0)
    sp = env.observation_space("uav_0")
    assert sp.shape == (40 * 40 * 3 + 3 * 2 + 1,) and all(sp.contains(o) for o in obs.values())
    d = multi_search_v0.parallel_env()
    od, _ = d.reset(seed=0)
    np.testing.assert_allclose(obs["uav_1"][:4800], od["uav_1"]["belief"].reshape(-1) / 255.0, atol=1e-7)
    np.testing.assert_allclose(obs["uav_1"][4800:], np.concatenate(
        [od["uav_1"]["pose"], od["uav_1"]["teammates"].reshape(-1), od["uav_1"]["budget"]]))


@pytest.mark.parametrize("make", [lambda: multi_search_v0.parallel_env(scenario="people_one_side_og", observation="box"),
                                  lambda: multi_search_moving_v0.parallel_env(observation="box")],
                         ids=["multi_search_v0_og", "multi_search_moving_v0"])
def test_supersuit_to_sb3_ppo_trains_without_project_wrappers(make):
    ss = pytest.importorskip("supersuit")
    sb3 = pytest.importorskip("stable_baselines3")
    venv = ss.pettingzoo_env_to_vec_env_v1(make())
    venv = ss.concat_vec_envs_v1(venv, 1, num_cpus=0, base_class="stable_baselines3")
    # SuperSuit's ConcatVecEnv has no seed(): seed torch and numpy through SB3, not PPO(seed=)
    from stable_baselines3.common.utils import set_random_seed

    set_random_seed(0)
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, verbose=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    obs = venv.reset()
    act, _ = model.predict(obs, deterministic=True)
    assert act.shape == (2, 6)  # two UAVs, two waypoints each
    venv.close()


def test_supersuit_to_sb3_ppo_takes_a_seed():
    """SB3's PPO(..., seed=) on SuperSuit's vector env: through ipp_gym.agents.rl_team.sb3_vec_env
    it works, and the same seed trains the same policy (issue 26)."""
    pytest.importorskip("supersuit")
    sb3 = pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.rl_team import sb3_vec_env

    params = []
    for _ in range(2):
        venv = sb3_vec_env(scenario="people_one_side_og")
        model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, verbose=0)
        model.learn(total_timesteps=64)
        obs = venv.reset()
        act, _ = model.predict(obs, deterministic=True)
        assert act.shape == (2, 6)
        params.append(np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()]))
        venv.close()
    np.testing.assert_array_equal(params[0], params[1])
    # the seed reaches the envs: the next reset draws the seed's world (people redrawn per seed)
    venv = sb3_vec_env(scenario="people_random_side")
    par = venv.venv.vec_envs[0].par_env

    def people(seed):
        venv.seed(seed)
        venv.reset()
        return [c.tolist() for c in par._instance.target_cells]

    assert people(5) == people(5) != people(6)
    venv.close()


def test_starts_leave_the_line_only_where_a_random_world_blocks_it():
    """Seed 180 of the unknown-obstacles team env blocks every place on the start's y line
    (PettingZoo's render_test, which resets unseeded, once drew it and failed); its second
    UAV goes on the first ring instead. Worlds whose line has room keep their starts."""
    env = multi_search_unknown_v0.parallel_env()
    u = env.unwrapped
    for seed in (180, 0, 1, 2):
        env.reset(seed=seed)
        inst = u._instance
        p = np.array([u._states[a].position for a in u.possible_agents])
        assert np.allclose(p[0], inst.start_m)
        assert np.linalg.norm(p[1] - p[0]) >= u.start_spacing_m - 1e-9
        assert (inst.world.signed_distance(p) >= inst.world.uav_radius_m + 0.1).all()
        if seed == 180:
            line = [inst.start_m + np.array([0.0, k * u.start_spacing_m, 0.0]) for k in (1, -1, 2, -2, 3, -3, 4, -4)]
            assert (inst.world.signed_distance(np.array(line)) < inst.world.uav_radius_m + 0.1).all()
            assert p[1][0] != pytest.approx(p[0][0])  # off the line x = x0
        else:
            assert p[1] == pytest.approx(p[0] + np.array([0.0, u.start_spacing_m, 0.0]))
