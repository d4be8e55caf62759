"""The shared-parameter team policy (issue 7): SuperSuit + SB3 on the multi-UAV env."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("supersuit")
pytest.importorskip("stable_baselines3")

from pettingzoo.test import parallel_api_test  # noqa: E402

from ipp_gym.agents.rl_team import TeamTrainingEnv, nearest_teammate, team_observation  # noqa: E402

SHIPPED_SINGLE = "models/ppo_people_one_side.zip"


def test_nearest_teammate_is_the_closest_offset_halved():
    pose = np.array([0.0, 0.0, 0.0])
    mates = np.array([[0.8, 0.0, 0.0], [0.0, -0.4, 0.2], [-1.0, -1.0, -1.0]])
    np.testing.assert_allclose(nearest_teammate(pose, mates), [0.0, -0.2, 0.1, 1.0], atol=1e-7)
    assert nearest_teammate(pose, np.zeros((0, 3))).tolist() == [0.0] * 4
    assert nearest_teammate(pose, None).tolist() == [0.0] * 4
    # a single UAV's SearchEnv observation has no teammates: the feature is absent (zeros)
    obs = {"belief": np.zeros((2, 2, 3), np.uint8), "pose": np.ones(3, np.float32), "budget": np.ones(1, np.float32)}
    assert team_observation(obs)["nearest"].tolist() == [0.0] * 4


def test_team_training_env_passes_the_parallel_api_and_ends_together():
    parallel_api_test(TeamTrainingEnv("green_blobs", 2, overrides={"flight": {"budget_s": 20}}, threads=None),
                      num_cycles=20)
    env = TeamTrainingEnv("green_blobs", 2, overrides={"flight": {"budget_s": 30}}, threads=None)
    obs, _ = env.reset(seed=3)
    total = {a: 0.0 for a in env.possible_agents}
    rse0 = env._rse
    while env.agents:
        acts = {a: np.array([-0.8, -0.6 if a == "uav_0" else 0.6, 0.1], np.float32) for a in env.agents}
        obs, rew, terms, truncs, infos = env.step(acts)
        for a in rew:
            total[a] += rew[a]
        assert set(terms) == set(env.possible_agents) and len(set(terms.values())) == 1  # one end for the team
    # the shared reward sums to the team map's RSE drop for every UAV (no contact on these legs)
    final = infos["uav_0"]["rse"]
    assert not any(i["contact"] for i in infos.values())
    for a in total:
        assert total[a] == pytest.approx(rse0 - final, abs=1e-9)


def test_training_episode_seeds_follow_the_schedule():
    env = TeamTrainingEnv("green_blobs", 2, overrides={"flight": {"budget_s": 5}}, seed_start=500, seed_stride=3,
                          index=2, threads=None)
    seeds = []
    for _ in range(3):
        env.reset(seed=0)  # ignored on purpose
        seeds.append(env.last_seed)
    assert seeds == [502, 505, 508]


def _tiny_config(tmp_path, steps=64):
    path = tmp_path / "ppo_team_tiny.yaml"
    path.write_text(f"""
kind: agent
name: ppo_team_tiny
type: ppo_team
params:
  checkpoint: {tmp_path / 'run' / 'model.zip'}
  train:
    scenario: people_one_side
    overrides: {{flight: {{budget_s: 20}}}}
    n_uavs: 2
    init_from: {SHIPPED_SINGLE}
    min_leg_m: 4.0
    n_envs: 2
    vec_env: subproc
    total_timesteps: {steps}
    eval_seeds: [1000]
    eval_freq: 0
    checkpoint_freq: 32
    n_steps: 16
    batch_size: 32
    n_epochs: 1
    tensorboard: true
    progress_bar: false
    policy: {{log_std_init: -1.0}}
""")
    return path


def test_warm_start_makes_the_team_policy_the_single_policy_without_a_teammate(tmp_path):
    from stable_baselines3.common.utils import obs_as_tensor  # noqa: F401 - SB3 present

    from ipp_gym.agents.rl import load_model
    from ipp_gym.agents.rl_team import TeamPPOParams, make_team_vec_env, warm_start
    from ipp_gym.agents.rl_train import build_model, load_train_settings

    _, _, ts = load_train_settings(_tiny_config(tmp_path))
    assert isinstance(TeamPPOParams(train=ts.model_dump()).train, type(ts))
    venv = make_team_vec_env(ts.model_copy(update={"vec_env": "dummy"}))
    try:
        model = build_model(ts, venv, None, 0)
        report = warm_start(model, SHIPPED_SINGLE)
    finally:
        venv.close()
    assert report["kept"] == [] and any("vec.0.weight" in k for k in report["padded"])
    single = load_model("ppo", SHIPPED_SINGLE)
    env = TeamTrainingEnv("people_one_side", 2, threads=None)
    obs, _ = env.reset(seed=11)
    o = obs["uav_1"]
    alone = {k: o[k] for k in ("belief", "pose", "budget")}
    a_single, _ = single.predict(alone, deterministic=True)
    a_team, _ = model.predict({**o, "nearest": np.zeros(4, np.float32)}, deterministic=True)
    np.testing.assert_allclose(a_team, a_single, atol=1e-6)
    # with a teammate present the inputs differ but the zero weights ignore them, until training
    a_mate, _ = model.predict(o, deterministic=True)
    np.testing.assert_allclose(a_mate, a_single, atol=1e-6)


def test_team_training_writes_checkpoints_that_fly_a_team_and_a_single_uav(tmp_path):
    import subprocess
    import sys

    from ipp_gym.agents.registry import make_agent
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.agents.team import TeamAgent, run_team_episode
    from ipp_gym import multi_search_v0
    from ipp_gym.envs import SearchEnv

    cfg = _tiny_config(tmp_path)
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "train", str(cfg), "--out", str(tmp_path / "run"),
                          "--no-progress"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    run = tmp_path / "run"
    assert (run / "model.zip").is_file() and (run / "best_model.zip").is_file() and (run / "train.json").is_file()
    assert list((run / "checkpoints").glob("model_*_steps.zip")) and list((run / "tb").rglob("events.*"))
    import json

    summary = json.loads((run / "train.json").read_text())
    assert summary["team"] and summary["n_uavs"] == 2 and summary["total_timesteps"] >= 64
    assert summary["warm_start"]["from"] == SHIPPED_SINGLE
    env = multi_search_v0.parallel_env(scenario="people_one_side", n_uavs=2, overrides={"flight": {"budget_s": 15}})
    res = run_team_episode(env, TeamAgent("ppo_team", 2, checkpoint=str(run / "model.zip")), seed=0)
    assert res["steps"] >= 1 and res["curve"][-1]["t_s"] > 0
    agent = make_agent("ppo_team", checkpoint=str(run / "model.zip"))
    single = run_episode(SearchEnv("people_one_side", overrides={"flight": {"budget_s": 15}}), agent, seed=0)
    assert single["steps"] >= 1


def test_the_shield_turns_legs_that_would_meet_a_teammate():
    # crossing legs: uav_0 (y = 0) to y = +8.6, uav_1 (y = 3) to y = -8.6 meet on the way
    acts = {"uav_0": np.array([-0.8, 0.6, 0.1], np.float32), "uav_1": np.array([-0.8, -0.6, 0.1], np.float32)}
    bare = TeamTrainingEnv("green_blobs", 2, overrides={"flight": {"budget_s": 30}}, threads=None, shield=False)
    bare.reset(seed=0)
    _, rew, _, _, infos = bare.step(acts)
    assert all(i["contact"] for i in infos.values()) and rew["uav_0"] < 0
    safe = TeamTrainingEnv("green_blobs", 2, overrides={"flight": {"budget_s": 30}}, threads=None, shield=True)
    safe.reset(seed=0)
    _, _, _, _, infos = safe.step(acts)
    assert not any(i["contact"] for i in infos.values()) and safe.shielded >= 1
    assert infos["uav_0"]["min_separation_m"] >= 1.0


def test_the_shield_keeps_a_safe_leg_and_avoids_the_building():
    from ipp_gym.agents.rl_team import shielded_action
    from ipp_gym.envs import SearchEnv

    env = SearchEnv("people_one_side")
    env.reset(seed=0)
    ctx = env.planning_context()
    m = ctx.mapping
    # away from the building (it stands at x = 0): kept as the plain straight leg
    away = np.array([-0.9, -0.5, 0.0], np.float32)
    action, replaced = shielded_action(ctx, away, 4.0)
    assert not replaced
    # straight through the building at flight height: replaced by a leg that does not touch it
    through = m.to_action(np.array([[12.0, 0.0, 8.0]])).reshape(3)
    action, replaced = shielded_action(ctx, through, 4.0)
    assert replaced
    traj = ctx.plan(m.to_waypoints(action))
    assert ctx.first_contact(traj) is None
    plain = ctx.plan(m.to_waypoints(np.clip(np.tile(through, ctx.n_waypoints), -1, 1)))
    assert ctx.first_contact(plain) is not None


def test_shipped_team_policy_is_small_documented_and_flies_a_team_without_contact():
    import hashlib
    import json
    from pathlib import Path

    from ipp_gym.agents.config import load_agent_config
    from ipp_gym.agents.team import TeamAgent, run_team_episode
    from ipp_gym import multi_search_v0

    root = Path(__file__).resolve().parents[1]
    shipped = root / "models" / "ppo_team_people_one_side.zip"
    assert shipped.is_file() and shipped.stat().st_size < 5 * 2**20
    meta = json.loads(shipped.with_suffix(".json").read_text())
    assert meta["command"] == "ipp-gym train configs/agents/ppo_team.yaml" and meta["seed"] == 0
    assert meta["sha256"] == hashlib.sha256(shipped.read_bytes()).hexdigest()
    assert "ppo_team_people_one_side.zip" in (root / "models" / "README.md").read_text()
    cfg = load_agent_config("ppo_team")
    assert cfg.params["checkpoint"] == "models/ppo_team_people_one_side.zip"
    env = multi_search_v0.parallel_env(scenario="people_one_side_v1", n_uavs=2, overrides={"flight": {"budget_s": 60}})
    res = run_team_episode(env, TeamAgent("ppo_team", 2, **cfg.params), seed=0)
    assert not res["collided"] and res["min_separation_m"] >= 1.0
    assert res["curve"][-1]["t_s"] == pytest.approx(60.0) and res["curve"][-1]["rse"] < res["curve"][0]["rse"]


def test_team_training_is_reproducible(tmp_path):
    import torch

    from ipp_gym.agents.rl import load_model
    from ipp_gym.agents.training import train

    cfg = _tiny_config(tmp_path, steps=64)
    a = train(cfg, output_dir=tmp_path / "a", progress_bar=False, log=lambda _: None)
    b = train(cfg, output_dir=tmp_path / "b", progress_bar=False, log=lambda _: None)
    pa = load_model("ppo", a["files"]["last"]).policy.state_dict()
    pb = load_model("ppo", b["files"]["last"]).policy.state_dict()
    assert all(torch.equal(pa[k], pb[k]) for k in pa)
    # and training moved them away from the warm start
    w = load_model("ppo", SHIPPED_SINGLE).policy.state_dict()
    assert not all(torch.equal(pa[k], w[k]) for k in w if k in pa and pa[k].shape == w[k].shape)
