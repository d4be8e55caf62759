import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from ipp_gym.agents.team import TeamAgent, run_team_episode  # noqa: E402
from ipp_gym import multi_search_v0  # noqa: E402


@pytest.mark.parametrize("spec", ["random", "coverage", "ipp"])
def test_teams_fly_without_collisions(spec):
    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=3, overrides={"flight": {"budget_s": 30}})
    res = run_team_episode(env, TeamAgent(spec, 3), seed=0)
    assert not res["collided"] and res["min_separation_m"] >= 1.0
    assert res["curve"][-1]["t_s"] == pytest.approx(30.0)
    if spec != "random":  # random sampling may well make a 30 s map worse (low, noisy looks)
        assert res["curve"][-1]["rse"] < res["curve"][0]["rse"]


def test_coverage_team_divides_the_field():
    env = multi_search_v0.parallel_env(scenario="scattered_people", n_uavs=2, overrides={"flight": {"budget_s": 10}})
    env.reset(seed=0)
    team = TeamAgent("coverage", 2)
    team.reset(env, 0)
    xs = [m.route[m.coverage_start:, 0] for m in team.members.values()]
    assert xs[0].max() <= 0.0 + 1e-9 and xs[1].min() >= 0.0 - 1e-9


def test_sequential_allocation_sees_teammates_looks():
    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=2)
    obs, _ = env.reset(seed=1)
    team = TeamAgent("ipp", 2)
    team.reset(env, 1)
    acts = team.act(obs, env)
    assert set(acts) == {"uav_0", "uav_1"}
    # the second UAV's plan keeps twice the radius from the first's planned flight
    c0 = env.planning_context("uav_0")
    t0 = c0.plan(c0.mapping.to_waypoints(acts["uav_0"]))
    c1 = env.planning_context("uav_1", teammates=(t0,))
    t1 = c1.plan(c1.mapping.to_waypoints(acts["uav_1"]))
    times = np.linspace(0, max(t0.duration, t1.duration), 400)
    assert np.linalg.norm(t0.position(times) - t1.position(times), axis=1).min() >= 2 * 0.5
