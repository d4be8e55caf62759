"""The learnable ids' search task (issue 26): a reward that pays the search, episodes that end
right, a minimum leg, procedural worlds, reward kinds as registered terms."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import ipp_gym
from ipp_gym.envs import SearchEnv
from ipp_gym.envs.rewards import REWARD_TERMS, REWARDS, register_reward_term
from ipp_gym.envs.search import WaypointMapping
from ipp_gym.experiments import yardstick as ys
from ipp_gym.metrics import false_alarms
from ipp_gym.scenario import build

SEARCH_IDS = ["ipp_gym/SearchSafe-v2", "ipp_gym/SearchSafeOG-v1", "ipp_gym/SearchSafeRandomPeople-v2",
              "ipp_gym/SearchSafeProcedural-v0", "ipp_gym/SearchSafeProcedural-v1"]
HELD_OUT = tuple(ipp_gym.TEST_SEEDS[:5])


def _mean_return(env_id, name, **kw):
    return float(np.mean([e.ret for e in ys.evaluate(env_id, lambda: ys.policy(name, **kw), HELD_OUT)]))


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["ipp_gym/SearchSafe-v2", "ipp_gym/SearchSafeProcedural-v0",
                                    "ipp_gym/SearchSafeProcedural-v1"])
def test_search_reward_ranks_hand_made_policies_by_how_they_search(env_id):
    """Expected return on held-out seeds: the lawnmower at the detector's best height (h_opt
    10 m, Fig. 3.13) > the same lawnmower above h_sat, blind > hovering in place; and the
    lawnmower > uniform random actions. The order the thesis's task asks of a reward (the
    normalised reward paid the blind flight more than the one that found everyone)."""
    best = _mean_return(env_id, "coverage", height_m=10.0)
    blind = _mean_return(env_id, "blind_lawnmower")
    hover = _mean_return(env_id, "hover")
    rand = _mean_return(env_id, "uniform_random")
    assert best > blind > hover, (best, blind, hover)
    assert best > rand, (best, rand)


def test_found_false_alarm_and_information_terms_telescope_to_the_episode():
    """Each weighted term is the change of an episode quantity: summed over an episode it is
    that quantity's final value less its first, whatever happened between."""
    env = gym.make("ipp_gym/SearchSafe-v2", reward_weights={"rse": 1.0})
    obs, info0 = env.reset(seed=2)
    agent = ys.policy("coverage", height_m=10.0)
    agent.reset(env.unwrapped.planning_context(), 2)
    sums = dict.fromkeys(info0["reward_terms"], 0.0)
    total = 0.0
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(agent.act(obs, env.unwrapped.planning_context()))
        for k, v in info["reward_terms"].items():
            sums[k] += v
        total += r
        done = term or trunc or agent.finished
    w = env.unwrapped.instance.config.reward
    assert info["targets_found"] > 0
    assert sums["found"] == pytest.approx(w.found * (info["targets_found"] - info0["targets_found"]))
    assert sums["false_alarm"] == pytest.approx(-w.false_alarm * (info["false_alarms"] - info0["false_alarms"]))
    assert sums["rse"] == pytest.approx(info0["rse"] - info["rse"])
    assert sums["information"] == pytest.approx(w.information * (1 - info["trace"] / info0["trace"]), rel=1e-4)
    assert total == pytest.approx(sum(sums.values()))


def test_false_alarms_are_positive_regions_without_a_person():
    mean = np.zeros((5, 6))
    mean[0, 0:2] = 0.9          # region A, holds the target at (0, 1)
    mean[2:4, 3] = 0.6          # region B, empty
    mean[4, 5] = 0.5            # region C, empty (the threshold counts)
    mean[1, 4] = 0.49           # below the threshold: nothing
    targets = [np.array([1]), np.array([25])]   # (0, 1) and (4, 1): the second is not believed
    assert false_alarms(mean.reshape(-1), targets, (5, 6)) == 2
    assert false_alarms(np.zeros(30), targets, (5, 6)) == 0


def test_spent_budget_terminates_and_the_step_limit_never_binds():
    """The remaining budget is in the observation: its end is terminal, not a truncation. Even
    the hovering policy spends the budget in well under the 200-step TimeLimit."""
    for env_id in ("ipp_gym/SearchSafe-v2", "ipp_gym/SearchSafeProcedural-v0"):
        env = gym.make(env_id)  # with Gymnasium's TimeLimit
        obs, info = env.reset(seed=0)
        agent = ys.HoverAgent()
        agent.reset(None, 0)
        steps, term, trunc = 0, False, False
        while not (term or trunc):
            obs, r, term, trunc, info = env.step(agent.act(obs, env.unwrapped.planning_context()))
            steps += 1
        assert term and not trunc
        assert info["remaining_s"] == pytest.approx(0.0, abs=1e-9)
        assert steps < ipp_gym.MAX_EPISODE_STEPS[env_id] / 2
    # the ids registered before keep their signal (their training records depend on it)
    env = gym.make("ipp_gym/SearchSafe-v1")
    env.reset(seed=0)
    env.action_space.seed(0)
    term = trunc = False
    while not (term or trunc):
        _, _, term, trunc, info = env.step(env.action_space.sample())
    assert trunc and not term and info["remaining_s"] == pytest.approx(0.0, abs=1e-9)


def test_a_leg_is_never_shorter_than_the_minimum():
    """A policy pointing where it already is cannot spin through 0.1 s steps: each leg is at
    least min_leg_m long and takes seconds."""
    env = gym.make("ipp_gym/SearchSafe-v2")
    min_leg = ipp_gym.ENV_IDS["ipp_gym/SearchSafe-v2"]["min_leg_m"]
    obs, info = env.reset(seed=0)
    for _ in range(12):
        base = env.unwrapped
        before, t0 = np.asarray(base.planning_context().position), info["elapsed_s"]
        a = base.planning_context().mapping.to_action(before[None, :])
        obs, r, term, trunc, info = env.step(a)
        assert not info["contact"]
        assert np.linalg.norm(info["position"] - before) >= min_leg - 1e-6
        assert info["elapsed_s"] - t0 > 1.0
    # without the option the same action is a 0.1 s step
    env = gym.make("ipp_gym/SearchSafe-v2", min_leg_m=0.0)
    _, info = env.reset(seed=0)
    a = env.unwrapped.planning_context().mapping.to_action(np.asarray(info["position"])[None, :])
    _, _, _, _, info = env.step(a)
    assert info["elapsed_s"] < 0.2


def test_min_leg_geometry():
    m = WaypointMapping(np.array([0.0, 0.0, 2.0]), np.array([10.0, 10.0, 20.0]))
    start = np.array([5.0, 5.0, 10.0])
    # no direction: straight up
    np.testing.assert_allclose(m.with_min_leg(start, start[None, :], 2.0), [[5, 5, 12]])
    # along the leg's direction
    np.testing.assert_allclose(m.with_min_leg(start, np.array([[5.5, 5.0, 10.0]]), 2.0), [[7, 5, 10]])
    # at the ceiling, up is blocked: down instead
    top = np.array([5.0, 5.0, 20.0])
    np.testing.assert_allclose(m.with_min_leg(top, top[None, :], 2.0), [[5, 5, 18]])
    # long enough already: untouched (the same array)
    wps = np.array([[8.0, 5.0, 10.0]])
    assert m.with_min_leg(start, wps, 2.0) is wps
    # a polyline: the first waypoints stay, the last one makes up the length
    out = m.with_min_leg(start, np.array([[5.5, 5.0, 10.0], [5.5, 5.2, 10.0]]), 2.0)
    np.testing.assert_allclose(out[0], [5.5, 5.0, 10.0])
    assert 0.5 + np.linalg.norm(out[1] - out[0]) == pytest.approx(2.0)
    assert m.with_min_leg(start, start[None, :], 0.0) is not None


def test_procedural_id_draws_people_and_buildings_per_seed():
    """A seed draws the buildings (low ones the UAV can overfly among tall ones it cannot) and
    the people; the same seed draws the same world."""
    env = gym.make("ipp_gym/SearchSafeProcedural-v0")
    worlds = []
    for seed in (0, 1, 0):
        env.reset(seed=seed)
        inst = env.unwrapped.instance
        boxes = sorted((tuple(np.round(o.center_m, 6)), float(o.size_m[2])) for o in inst.world.obstacles)
        people = sorted(tuple(c.tolist()) for c in inst.target_cells)
        worlds.append((boxes, people))
        heights = {h for _, h in boxes}
        top = inst.world.max_height_m
        assert any(h < top - 2 for h in heights) and any(h >= top for h in heights)
        assert len(inst.target_cells) == 7 and not inst.obstacle_mask[np.concatenate(inst.target_cells)].any()
    assert worlds[0][0] != worlds[1][0] and worlds[0][1] != worlds[1][1]
    assert worlds[0] == worlds[2]


def test_reward_kinds_and_terms_are_registered_and_checked():
    assert {"thesis", "normalised", "search"} <= set(REWARDS.names())
    assert {"found", "false_alarm", "rse", "information", "contact", "time"} <= set(REWARD_TERMS.names())
    with pytest.raises(ValueError, match="unknown reward term 'people'.*found"):
        SearchEnv(reward="search", reward_weights={"people": 1.0})
    with pytest.raises(ValueError, match="reward weight 'found' must be a finite number >= 0"):
        SearchEnv(reward="search", reward_weights={"found": float("nan")})
    with pytest.raises(ValueError, match="not to 'thesis'"):
        SearchEnv(reward="thesis", reward_weights={"found": 1.0})
    with pytest.raises(ValueError, match="reward must be one of"):
        SearchEnv(reward="people")
    with pytest.raises(ValueError, match="budget_end must be one of"):
        SearchEnv(budget_end="never")
    with pytest.raises(ValueError, match="min_leg_m must be"):
        SearchEnv(min_leg_m=-1)


def test_a_users_reward_term_is_weighed_without_touching_the_env():
    register_reward_term("altitude_test", lambda o: float(o.flight.end_state.position[2]), "end height [m]",)
    try:
        env = gym.make("ipp_gym/SearchSafe-v2", reward_weights={"altitude_test": 0.5, "found": 0.0,
                                                                "information": 0.0, "contact": 0.0,
                                                                "false_alarm": 0.0})
        env.reset(seed=0)
        _, r, _, _, info = env.step(np.zeros(3, dtype=np.float32))
        assert info["reward_terms"]["altitude_test"] == pytest.approx(0.5 * info["position"][2])
        assert r == pytest.approx(0.5 * info["position"][2])
    finally:
        REWARD_TERMS.unregister("altitude_test")


def test_scenario_reward_section_weighs_the_search_reward():
    env = gym.make("ipp_gym/SearchSafe-v2", overrides={"reward": {"found": 3.0, "information": 0.0}})
    env.reset(seed=0)
    assert env.unwrapped.instance.config.reward.found == 3.0
    with pytest.raises(Exception, match="reward.found"):
        gym.make("ipp_gym/SearchSafe-v2", overrides={"reward": {"found": -1}})


def test_search_step_reads_as_orchestration():
    """Reward kinds and contact modes are data and registered objects: the step has no branch
    on either (issue 26; it had grown to 47 lines of them)."""
    import inspect

    src = inspect.getsource(SearchEnv._step)
    assert "opts.reward ==" not in src and "opts.contact ==" not in src and '"normalised"' not in src
    assert len(src.splitlines()) <= 32


def test_false_alarms_fast_paths_agree_with_labelling():
    """The shortcuts (every positive cell a person's, or touching one) give what labelling
    the positive regions gives, on random maps and targets."""
    from scipy import ndimage

    rng = np.random.default_rng(0)
    for _ in range(2000):
        shape = (int(rng.integers(2, 9)), int(rng.integers(2, 9)))
        n = shape[0] * shape[1]
        mean = rng.random(n) * (rng.random() + 0.3)
        targets = [rng.choice(n, size=int(rng.integers(1, 4)), replace=False) for _ in range(int(rng.integers(0, 4)))]
        labels, count = ndimage.label((mean >= 0.5).reshape(shape))
        held = {int(labels.reshape(-1)[c]) for t in targets for c in t} - {0}
        assert false_alarms(mean, targets, shape) == count - len(held)


def test_yardstick_cli_writes_the_table(tmp_path, capsys):
    out = tmp_path / "yardstick.md"
    js = tmp_path / "yardstick.json"
    assert ys.main(["--ids", "ipp_gym/SearchSafeOG-v1", "--seeds", "2", "--markdown", str(out), "--json", str(js)]) == 0
    text = out.read_text()
    for name in ("*prior* (no flight)", "uniform_random", "hover", "blind_lawnmower", "coverage_"):
        assert f"| {name}" in text
    import json

    res = json.loads(js.read_text())["ipp_gym/SearchSafeOG-v1"]
    # the prior row is each seed's map at reset: where every flown episode of that seed starts
    assert len(res["prior_rse"]) == 2 and f"| {np.mean(res['prior_rse']):.2f} ± " in text
    assert res["seeds"] == [0, 1] and res["coverage_height_m"] in ys.COVERAGE_HEIGHTS_M
    assert set(res["selection"]) == {f"{h:g}" for h in ys.COVERAGE_HEIGHTS_M}
    for bad, msg in ((["--seeds", "1"], "at least 2"), (["--ids", "ipp_gym/Nope-v0"], "unknown env ids"),
                     (["--ppo", "x"], "ID=PATH"), (["--train", "ppo"], "--train needs --out")):
        with pytest.raises(SystemExit):
            ys.main(bad)
        assert msg in capsys.readouterr().err


def test_the_prior_row_is_the_map_the_flights_start_from():
    """prior_rse reads the same seeded world the yardstick's policies fly: the first curve
    row of an episode on that seed; and a procedural id's priors differ by seed."""
    import gymnasium as gym

    from ipp_gym.agents.rollout import run_episode

    env_id = "ipp_gym/SearchSafeProcedural-v2"
    priors = ys.prior_rse(env_id, [0, 1, 2])
    env = gym.make(env_id)
    try:
        starts = [run_episode(env, ys.policy("hover"), s, max_steps=1)["curve"][0]["rse"] for s in (0, 1, 2)]
    finally:
        env.close()
    assert starts == pytest.approx(priors, abs=0, rel=0)
    assert len(set(np.round(priors, 6))) == 3


def test_search_ids_state_a_reward_threshold_from_the_yardstick():
    """reward_threshold is the lawnmower's mean return at its best height (the yardstick's
    rule, README): set on the search ids only, and above what hovering and a blind flight earn."""
    for env_id, thr in ipp_gym.REWARD_THRESHOLDS.items():
        assert gym.spec(env_id).reward_threshold == thr
    assert gym.spec("ipp_gym/SearchSafe-v1").reward_threshold is None
    env_id = "ipp_gym/SearchSafe-v2"
    thr = ipp_gym.REWARD_THRESHOLDS[env_id]
    assert _mean_return(env_id, "blind_lawnmower") < thr and _mean_return(env_id, "hover") < thr


def test_relative_frame_maps_every_reachable_point_and_inverts():
    """The relative frame: x, y a displacement from the origin (each later waypoint from the
    one before) scaled by the reachable span, z absolute; to_action inverts to_waypoints
    from anywhere, a zero action stays put, and +1 on x reaches the far wall from anywhere."""
    m = WaypointMapping(np.array([1.0, 2.0, 1.0]), np.array([29.0, 22.0, 25.0]), "relative")
    rng = np.random.default_rng(3)
    for _ in range(200):
        pos = rng.uniform(m.low, m.high)
        w = rng.uniform(m.low, m.high, (3, 3))
        a = m.at(pos).to_action(w)
        assert np.all(np.abs(a) <= 1.0 + 1e-6)
        np.testing.assert_allclose(m.at(pos).to_waypoints(a), w, atol=1e-4)
        stay = m.at(pos).to_waypoints(np.array([0.0, 0.0, 0.5], np.float32))[0]
        np.testing.assert_allclose(stay[:2], pos[:2])
        assert stay[2] == pytest.approx(m.low[2] + 0.75 * (m.high[2] - m.low[2]))
        assert m.at(pos).to_waypoints(np.array([1.0, 0.0, 0.0]))[0, 0] == pytest.approx(m.high[0])
    # the absolute frame is unchanged by an origin
    ab = WaypointMapping(m.low, m.high)
    np.testing.assert_allclose(ab.at(np.zeros(3)).to_waypoints(np.zeros(3)), ab.to_waypoints(np.zeros(3)))
    with pytest.raises(ValueError, match="relative action frame needs"):
        m.to_waypoints(np.zeros(3))
    with pytest.raises(ValueError, match="action frame must be one of"):
        WaypointMapping(m.low, m.high, "polar")
    with pytest.raises(ValueError, match="action_frame must be one of"):
        SearchEnv("procedural_search", n_waypoints=1, action_frame="polar")


def test_procedural_v1_ends_at_contact_and_reads_moves_from_the_uav():
    """SearchSafeProcedural-v1: the same worlds as v0; a contact terminates with the contact
    cost; the same action flies to a different point from a different position (relative),
    and the planning context's mapping turns a waypoint into the action that flies there."""
    env = gym.make("ipp_gym/SearchSafeProcedural-v1")
    v0 = gym.make("ipp_gym/SearchSafeProcedural-v0")
    _, info = env.reset(seed=7)
    _, info0 = v0.reset(seed=7)
    np.testing.assert_array_equal(env.unwrapped.instance.obstacle_mask, v0.unwrapped.instance.obstacle_mask)
    ctx = env.unwrapped.planning_context()
    assert ctx.mapping.frame == "relative"
    target = ctx.position + np.array([2.0, 0.0, 0.0])
    target[2] = 12.0
    if ctx.flight(target[None, :]).terminated:
        target[0] -= 4.0
    _, r, term, trunc, info = env.step(ctx.mapping.to_action(target[None, :]))
    np.testing.assert_allclose(info["position"], target, atol=1e-6)
    # drive into the tallest building: the episode ends there, with the contact cost
    env.reset(seed=7)
    tall = max(env.unwrapped.instance.world.obstacles, key=lambda b: b.center_m[2] + b.size_m[2] / 2)
    for _ in range(60):
        ctx = env.unwrapped.planning_context()
        goal = np.clip([tall.center_m[0], tall.center_m[1], 8.0], ctx.mapping.low, ctx.mapping.high)
        _, r, term, trunc, info = env.step(ctx.mapping.to_action(goal[None, :]))
        if info["contact"] or term or trunc:
            break
    assert info["contact"] and term and not trunc
    assert info["reward_terms"]["contact"] == pytest.approx(-0.5)
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(env.action_space.sample())
