import textwrap
from pathlib import Path

import numpy as np
import pytest

from ipp_gym.agents.base import Agent, straight_leg_action
from ipp_gym.agents.registry import AgentSpecError, make_agent
from ipp_gym.agents.rollout import run_episode
from ipp_gym.envs import SearchEnv

DOCS_EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


@pytest.mark.parametrize("spec,params", [("ipp", {}), ("ipp", {"optimizer": "bo", "max_evals": 6}), ("greedy", {})])
def test_seeded_planner_returns_the_same_waypoints(spec, params):
    env = SearchEnv("people_one_side")
    obs, _ = env.reset(seed=2)
    out = []
    for _ in range(2):
        agent = make_agent(spec, **params)
        agent.reset(env.planning_context(), seed=11)
        out.append(agent.act(obs, env.planning_context()))
    assert np.array_equal(out[0], out[1])
    other = make_agent(spec, **params)
    other.reset(env.planning_context(), seed=12)
    assert not np.array_equal(out[0], other.act(obs, env.planning_context()))


def test_ipp_plans_are_collision_free_and_use_the_budget():
    env = SearchEnv("two_buildings")
    agent = make_agent("ipp")
    res = run_episode(env, agent, seed=0)
    assert not res["terminated"] and res["truncated"]
    assert res["curve"][-1]["collisions"] == 0
    # it gathers information: the GP's uncertainty falls (whatever the readings; under the
    # default ch. 3 detector the RSE need not: docs/fidelity.md)
    assert res["curve"][-1]["trace"] < 0.8 * res["curve"][0]["trace"]
    assert agent.last_plan_info["searches"] >= 1


def test_planner_objective_override():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    ctx = env.planning_context()
    agent = make_agent("ipp", objective={"type": "variance", "penalty": "logistic"})
    obj = agent.objective_for(ctx)
    assert (obj.type, obj.penalty) == ("variance", "logistic") and ctx.objective.type == "acquisition"
    with pytest.raises(Exception, match="type"):
        make_agent("ipp", objective={"type": "nonsense"}).objective_for(ctx)


def test_registry_errors_are_clear():
    with pytest.raises(AgentSpecError, match="unknown agent 'nope'.*ipp"):
        make_agent("nope")
    with pytest.raises(AgentSpecError, match="params.max_evals"):
        make_agent("ipp", max_evals=0)
    with pytest.raises(AgentSpecError, match="params.optimiser"):
        make_agent("ipp", optimiser="bo")
    with pytest.raises(AgentSpecError, match="cannot import module"):
        make_agent("no_such_pkg.mod:Planner")


def test_docs_example_planner_runs(monkeypatch):
    monkeypatch.syspath_prepend(str(DOCS_EXAMPLES))
    agent = make_agent("best_of_n:BestOfN", n_candidates=8)
    assert isinstance(agent, Agent)
    res = run_episode(SearchEnv("people_one_side", overrides={"flight": {"budget_s": 60}}), agent, seed=1)
    assert not res["terminated"] and res["curve"][-1]["collisions"] == 0
    assert res["curve"][-1]["trace"] < res["curve"][0]["trace"]
    lines = [l for l in (DOCS_EXAMPLES / "best_of_n.py").read_text().splitlines()]
    assert len(lines) < 60


def test_entry_point_plugin_is_found(tmp_path, monkeypatch):
    pkg = tmp_path / "site"
    (pkg / "my_ipp_plugin").mkdir(parents=True)
    (pkg / "my_ipp_plugin" / "__init__.py").write_text(textwrap.dedent('''
        import numpy as np
        class Hover:
            name = "hover"
            def reset(self, context, seed=None):
                pass
            def act(self, observation, context):
                return context.mapping.to_action(np.repeat(context.position[None], context.n_waypoints, 0))
    '''))
    dist = pkg / "my_ipp_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-ipp-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[ipp_gym.agents]\nhover = my_ipp_plugin:Hover\n")
    monkeypatch.syspath_prepend(str(pkg))
    agent = make_agent("hover")
    env = SearchEnv("people_one_side")
    obs, _ = env.reset(seed=0)
    agent.reset(env.planning_context(), 0)
    _, _, term, _, info = env.step(agent.act(obs, env.planning_context()))
    assert not term and np.allclose(info["position"], env.instance.start_m, atol=1e-5)


def test_straight_leg_action_is_straight():
    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    # after a plan has been flown (the state carries no end snap into the next plan)
    env.step(straight_leg_action(env.planning_context(), np.array([-10.0, 0.0, 13.3])))
    ctx = env.planning_context()
    target = np.array([-12.0, 10.0, 20.0])
    traj = ctx.plan(ctx.mapping.to_waypoints(straight_leg_action(ctx, target)))
    _, pts = traj.sample(0.1)
    d = target - ctx.position
    rel = pts - ctx.position
    off = np.linalg.norm(rel - np.outer(rel @ d / (d @ d), d), axis=1)
    assert off.max() < 1e-4
    np.testing.assert_allclose(pts[-1], target, atol=1e-4)


@pytest.mark.slow
def test_ipp_never_collides_in_100_random_tall_worlds():
    env = SearchEnv("random_tall_15", overrides={"flight": {"budget_s": 40}})
    agent = make_agent("ipp")
    collided = []
    for seed in range(100):
        obs, _ = env.reset(seed=seed)
        agent.reset(env.planning_context(), seed)
        for _ in range(1):  # the first plan of each world: the check is over worlds
            obs, _, term, trunc, info = env.step(agent.act(obs, env.planning_context()))
            if term:
                collided.append(seed)
            if term or trunc:
                break
    assert collided == []


@pytest.mark.slow
def test_adaptive_ipp_beats_coverage_and_random_over_10_seeds():
    """Issue 4's check, on the world it was made on (people_one_side_v1: the first
    reconstruction of Fig. 5.10, a detector as good as the map assumes), GP map, 150 s, 10
    seeds each. On people_one_side as the released code has it (the ch. 3 YOLO fit as the
    detector) the verdict differs: docs/fidelity.md, Fig. 6.11."""
    env = SearchEnv("people_one_side_v1")
    finals = {}
    for spec in ("ipp", "coverage", "random"):
        finals[spec] = []
        for seed in range(10):
            res = run_episode(env, make_agent(spec), seed)
            assert not res["terminated"] and res["curve"][-1]["collisions"] == 0, (spec, seed)
            assert res["truncated"] or res["landed"]
            finals[spec].append(res["curve"][-1]["rse"])
    means = {k: float(np.mean(v)) for k, v in finals.items()}
    print("final RSE means:", means)
    assert means["ipp"] < means["coverage"] and means["ipp"] < means["random"]


def test_make_agent_takes_every_documented_form(tmp_path):
    """Issue 27: docs/adding_a_planner.md lists a shipped config's name and a YAML path as
    agent names, but ``make_agent("coverage_20m")`` and ``make_agent("x.yaml")`` failed."""
    from ipp_gym.agents.registry import make_agent

    a = make_agent("coverage_20m")
    assert a.name == "coverage_20m" and a.params.altitude_m == 20
    assert make_agent("coverage_20m", altitude_m=12.0).params.altitude_m == 12.0  # params override the config's
    path = tmp_path / "mine.yaml"
    path.write_text("kind: agent\nname: mine\ntype: coverage\nparams: {altitude_m: 7.5}\n")
    b = make_agent(str(path))
    assert b.name == "mine" and b.params.altitude_m == 7.5
    plain = make_agent("coverage")  # a type name stays the type, with its defaults
    assert plain.name == "coverage" and plain.params.altitude_m == 10.0
