"""Learned policies (issue 6): training, the agent, the shipped policy, the torch-free core."""

import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from ipp_gym.agents.rl_env import leg_action, make_training_env

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "ppo_people_one_side.zip"


def test_core_imports_without_torch():
    """The core install does not need torch: with torch and SB3 unimportable, the package,
    the envs, the registry and the baselines import, RL configs validate, and building an RL
    agent fails with an error that says how to install the extra."""
    code = textwrap.dedent("""
        import sys
        sys.modules["torch"] = None
        sys.modules["stable_baselines3"] = None
        import ipp_gym, ipp_gym.envs, ipp_gym.agents.registry, baselines
        import gymnasium as gym
        env = gym.make("ipp_gym/Search-v0"); env.reset(seed=0)
        from ipp_gym.agents.config import load_agent_config
        cfg = load_agent_config("ppo")
        assert cfg.type == "ppo", cfg
        from ipp_gym.agents.registry import make_agent
        try:
            make_agent("ppo", checkpoint="models/ppo_people_one_side.zip")
        except ImportError as exc:
            assert "rl extra" in str(exc), exc
        else:
            raise AssertionError("an RL agent was built without torch")
        assert sys.modules["torch"] is None
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


# --------------------------------------------------------------------------- pieces, no torch


def test_leg_action_flies_a_straight_leg():
    low, high = np.array([-14.0, -14.0, 2.0]), np.array([14.0, 14.0, 26.0])
    pos = np.array([-10.0, 0.0, 13.0])
    target = np.array([0.5, -0.25, 0.3])
    end = low + (target + 1) / 2 * (high - low)
    one = leg_action(pos, target, low, high, 1)
    assert np.allclose(one, target, atol=1e-6)
    three = leg_action(pos, target, low, high, 3).reshape(3, 3)
    wps = low + (three + 1) / 2 * (high - low)
    assert np.allclose(wps[-1], end, atol=1e-5)
    assert np.allclose(wps, pos + np.array([[1 / 3], [2 / 3], [1.0]]) * (end - pos), atol=1e-5)


def test_training_env_wrappers():
    env = make_training_env("ipp_gym/SearchOG-v0", {"overrides": {"flight": {"budget_s": 25}}}, "waypoint",
                            {"kind": "rse", "scale": 2.0, "collision_penalty": 0.5}, seed_start=500, seed_stride=3,
                            threads=None)
    assert env.action_space.shape == (3,)
    seeds, total = [], 0.0
    for _ in range(2):
        obs, info = env.reset(seed=7)  # ignored: the wrapper's own sequence wins
        seeds.append(env.get_wrapper_attr("last_seed"))
        rse0 = info["rse"]
        done = False
        total = 0.0
        k = 0
        while not done:  # back and forth on the start's side of the building
            k += 1
            obs, r, term, trunc, info = env.step(np.array([-0.6, 0.6 * (-1) ** k, 0.2], dtype=np.float32))
            total += r
            done = term or trunc
        # the spent budget is terminal, never truncated; rewards telescope to the RSE drop
        assert term and not trunc and info.get("budget_spent") and info["collisions"] == 0
        assert total == pytest.approx(2.0 * (rse0 - info["rse"]), abs=1e-9)
    assert seeds == [500, 503]


def test_training_reward_charges_a_contact_that_cuts_a_learnable_leg():
    # a learnable id goes on after a contact (its leg is cut): the RSE reward still charges it
    env = make_training_env("ipp_gym/SearchSafeOG-v0", {}, "native",
                            {"kind": "rse", "scale": 2.0, "collision_penalty": 0.5}, threads=None)
    _, info = env.reset(seed=0)
    rse0 = info["rse"]
    # the all-zeros action is the field's centre at mid-height: inside the central building
    _, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert info["contact"] and not term and not trunc
    assert r == pytest.approx(2.0 * (rse0 - info["rse"]) - 0.5, abs=1e-9)
    _, r, *_, info = env.step(np.array([-0.6, 0.6, 0.2], dtype=np.float32))  # away from it
    assert not info["contact"]


def test_training_reward_env_kind_scales_the_env_reward():
    env = make_training_env("ipp_gym/SearchOG-v0", {"overrides": {"objective": {"per_second": False}}}, "native",
                            {"kind": "env", "scale": 0.5}, threads=None)
    env.reset(seed=0)
    _, r, *_, info = env.step(env.action_space.sample())
    assert r == pytest.approx(0.5 * info["env_reward"])


def test_train_settings_validation():
    from ipp_gym.agents.rl import PPOAgent, SACAgent, TrainSettings

    with pytest.raises(ValidationError, match="n_steps applies to ppo/a2c"):
        TrainSettings(algo="sac", total_timesteps=10, n_steps=8)
    with pytest.raises(ValidationError, match="below train_seed_start"):
        TrainSettings(algo="ppo", total_timesteps=10, eval_seeds=(5, 100_000))
    with pytest.raises(ValidationError, match="batch_size 7 must divide"):
        TrainSettings(algo="ppo", total_timesteps=10, n_steps=8, n_envs=2, batch_size=7)
    with pytest.raises(ValidationError, match="extra"):
        TrainSettings(algo="ppo", total_timesteps=10, lr=0.1)
    # the agent type sets the algorithm; a contradicting one is an error
    assert PPOAgent.Params(train={"total_timesteps": 5}).train.algo == "ppo"
    with pytest.raises(ValidationError, match="trains 'sac'"):
        SACAgent.Params(train={"algo": "ppo", "total_timesteps": 5})


def test_agent_config_errors_name_the_field(tmp_path):
    from ipp_gym.agents.config import load_agent_config
    from ipp_gym.config import ConfigError

    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: agent\nname: x\ntype: ppo\nparams: {train: {total_timesteps: 10, n_envs: 0}}\n")
    with pytest.raises(ConfigError, match=r"params\.train\.n_envs"):
        load_agent_config(bad)


# --------------------------------------------------------------------------- with torch

TINY = """
kind: agent
name: tiny_{algo}
type: {algo}
params:
  checkpoint: {out}/best_model.zip
  train:
    env_id: ipp_gym/SearchOG-v0
    overrides: {{flight: {{budget_s: 30}}, objective: {{per_second: false, penalty_aggregate: worst, penalty_weight: 10}}}}
    reward: {{kind: env, scale: 0.05}}
    min_leg_m: 3.0
    n_envs: 2
    vec_env: {vec}
    total_timesteps: {steps}
    seed: 3
    eval_seeds: [1000, 1001]
    eval_freq: 64
    checkpoint_freq: 64
    output_dir: {out}
    progress_bar: false
{extra}
"""

EXTRA = {
    "ppo": "    n_steps: 32\n    batch_size: 32\n    n_epochs: 2\n",
    "a2c": "    n_steps: 8\n",
    "sac": "    learning_starts: 16\n    batch_size: 16\n    buffer_size: 1000\n",
    "td3": "    learning_starts: 16\n    batch_size: 16\n    buffer_size: 1000\n    action_noise_std: 0.2\n",
}


def _tiny(tmp_path, algo="ppo", vec="subproc", steps=128, name=None):
    out = tmp_path / (name or f"run_{algo}")
    cfg = tmp_path / f"{name or algo}.yaml"
    cfg.write_text(TINY.format(algo=algo, out=out, vec=vec, steps=steps, extra=EXTRA[algo]))
    return cfg, out


def _params(path):
    from stable_baselines3 import PPO

    model = PPO.load(str(path), device="cpu")
    return {k: v.detach().numpy().copy() for k, v in model.policy.state_dict().items()}


def test_train_cli_writes_checkpoints_that_load_and_act(tmp_path):
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.envs import SearchEnv

    cfg, out = _tiny(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "train", str(cfg), "--no-progress"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "best model:" in proc.stdout
    for f in ("model.zip", "best_model.zip", "train.json", "checkpoints/model_64_steps.zip",
              "checkpoints/model_128_steps.zip"):
        assert (out / f).is_file(), f
    assert list((out / "tb").rglob("events.out.tfevents.*")), "no TensorBoard log"
    summary = json.loads((out / "train.json").read_text())
    assert summary["total_timesteps"] == 128 and summary["seeds"]["eval"] == [1000, 1001]
    assert [r["timesteps"] for r in summary["eval_history"]] == [0, 64, 128]
    assert summary["versions"]["torch"] and summary["git"]["commit"] is not None

    # the checkpoint behind the Agent interface, in an env with 2 waypoints per action
    agent = agent_from_config(load_agent_config(cfg))
    assert agent.action_settings["min_leg_m"] == 3.0  # travelled inside the checkpoint
    env2 = SearchEnv("people_one_side_og", overrides={"flight": {"budget_s": 30}})
    res = run_episode(env2, agent, seed=5)
    assert res["steps"] >= 1 and len(res["curve"]) == res["steps"] + 1
    obs, _ = env2.reset(seed=5)
    ctx = env2.planning_context()
    a = agent.act(obs, ctx)
    assert a.shape == (6,)
    wps = ctx.mapping.to_waypoints(a)
    assert np.allclose(wps[0], (ctx.position + wps[1]) / 2, atol=1e-4)  # a straight leg
    assert np.array_equal(a, agent.act(obs, ctx))  # deterministic
    # the intermediate checkpoint loads as well
    from ipp_gym.agents.registry import make_agent

    mid = make_agent("ppo", checkpoint=str(out / "checkpoints" / "model_64_steps.zip"))
    assert mid.act(obs, None).shape == (3,)


def test_training_is_reproducible_and_a_prefix_of_a_longer_run(tmp_path):
    """The same config gives the same parameters bit for bit, and a shorter run is the same
    run's prefix (how the shipped policy's reproduction was checked)."""
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.training import train

    cfg, out_a = _tiny(tmp_path, vec="dummy", steps=64, name="a")
    sa = train(cfg, output_dir=out_a, progress_bar=False, log=lambda m: None)
    out_b = tmp_path / "b"
    sb = train(cfg, output_dir=out_b, progress_bar=False, log=lambda m: None)
    cfg_long, out_c = _tiny(tmp_path, vec="dummy", steps=128, name="c")
    sc = train(cfg_long, output_dir=out_c, progress_bar=False, log=lambda m: None)
    a, b = _params(out_a / "model.zip"), _params(out_b / "model.zip")
    assert a.keys() == b.keys()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    # a 64-step run (one update) is the 128-step run up to its second rollout
    c128 = _params(out_c / "checkpoints" / "model_128_steps.zip")
    assert all(np.array_equal(a[k], c128[k]) for k in a)
    assert not all(np.array_equal(a[k], v) for k, v in _params(out_c / "model.zip").items())
    assert [e["rse"] for e in sa["eval_history"][0]["episodes"]] == [e["rse"] for e in sc["eval_history"][0]["episodes"]]
    assert sa["eval_history"] and [r["rse_mean"] for r in sa["eval_history"]] == [r["rse_mean"] for r in sb["eval_history"]]


@pytest.mark.parametrize("algo", ["sac", "a2c", "td3"])
def test_other_algorithms_train_and_act(tmp_path, algo):
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.registry import make_agent
    from ipp_gym.agents.training import train
    from ipp_gym.envs import SearchEnv

    cfg, out = _tiny(tmp_path, algo=algo, vec="dummy", steps=48)
    summary = train(cfg, output_dir=out, progress_bar=False, log=lambda m: None)
    assert summary["algo"] == algo and summary["total_timesteps"] >= 48
    agent = make_agent(algo, checkpoint=str(out / "model.zip"))
    env = SearchEnv("people_one_side_og")
    obs, _ = env.reset(seed=0)
    a = agent.act(obs, env.planning_context())
    assert a.shape == (6,) and np.all(np.abs(a) <= 1)


def test_extractor_sees_channels_first_belief_in_0_1():
    pytest.importorskip("stable_baselines3")
    import torch
    from gymnasium import spaces

    from ipp_gym.agents.rl_policy import BeliefExtractor

    space = spaces.Dict({"belief": spaces.Box(0, 255, (3, 40, 40), np.uint8),
                         "pose": spaces.Box(-1, 1, (3,), np.float32), "budget": spaces.Box(0, 1, (1,), np.float32)})
    ext = BeliefExtractor(space, channels=(8, 8), cnn_features=16, vector_features=4)
    assert ext.features_dim == 20
    obs = {"belief": torch.rand(2, 3, 40, 40), "pose": torch.zeros(2, 3), "budget": torch.ones(2, 1)}
    assert ext(obs).shape == (2, 20)


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.registry import AgentSpecError, make_agent

    # refused while the params are checked (issue 27: at validate, not at run time)
    with pytest.raises(AgentSpecError, match=r"checkpoint '.*nope\.zip' not found"):
        make_agent("ppo", checkpoint=str(tmp_path / "nope.zip"))
    with pytest.raises(ValueError, match="needs params.checkpoint"):
        make_agent("sac")


# --------------------------------------------------------------------------- the shipped policy


def test_shipped_policy_is_small_documented_and_flies():
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.envs import SearchEnv

    assert SHIPPED.is_file()
    assert SHIPPED.stat().st_size < 5 * 2**20
    meta = json.loads(SHIPPED.with_suffix(".json").read_text())
    assert meta["command"].startswith("ipp-gym train configs/agents/ppo.yaml")
    assert meta["seed"] == 0 and meta["versions"]["stable_baselines3"] and meta["versions"]["torch"]
    agent = agent_from_config(load_agent_config("ppo"))
    res = run_episode(SearchEnv("people_one_side_v1"), agent, seed=0)  # the world it was trained on
    # it flies the whole budget without contact and ends below random sampling's mean final
    # RSE (4.79 over seeds 0-19 in rl_default; this policy: 4.00 on seed 0, 4.12 on average)
    assert res["truncated"] and not res["terminated"] and res["curve"][-1]["collisions"] == 0
    assert res["curve"][-1]["rse"] < 4.6
    assert res["steps"] == 16 and all(r["plan_s"] < 0.5 for r in res["curve"])


@pytest.mark.parametrize("config,file", [("ppo_random_side", "ppo_people_random_side.zip"),
                                         ("sac_random_side", "sac_people_random_side.zip")])
def test_the_chapter_2_policies_are_shipped_recorded_and_fly_an_unseen_world(config, file):
    """Issue 13, point 6: each shipped policy is the file its record hashes, its config
    loads it, models/README states it, and it flies a test world of rl_random_side
    (people redrawn per seed) for the whole budget without contact."""
    pytest.importorskip("stable_baselines3")
    import hashlib

    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.envs import SearchEnv

    root = Path(__file__).resolve().parents[1]
    path = root / "models" / file
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert meta["command"] == f"ipp-gym train configs/agents/{config}.yaml" and meta["seed"] == 0
    assert file in (root / "models" / "README.md").read_text()
    cfg = load_agent_config(config)
    assert cfg.params["checkpoint"] == f"models/{file}"
    from ipp_gym import PRE_DETECTOR_PIN

    # rl_random_side's world: the training id's (SearchSafeRandomPeople-v0 pins the per-cell detector)
    res = run_episode(SearchEnv("people_random_side", scenario_pin=PRE_DETECTOR_PIN), agent_from_config(cfg), seed=0)
    assert res["truncated"] and not res["terminated"] and res["curve"][-1]["collisions"] == 0
    # seed 0 of rl_random_side: both end below random sampling's mean final RSE there (7.63)
    assert res["curve"][-1]["rse"] < 7.0


def _check_shipped_policy(root: Path, stem: str, env_id: str, config: str, frame: str) -> dict:
    """What every shipped search policy must hold: the file its record hashes, the command
    that made it, the held-out evaluation's seeds and tests, its name in models/README, and
    its agent config flying seed 0 of its env in its frame. Returns the record."""
    import hashlib

    import gymnasium as gym

    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.agents.rollout import run_episode

    path = root / "models" / f"{stem}.zip"
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert meta["command"].startswith(f"python -m ipp_gym.experiments.yardstick --train ppo --ids {env_id}")
    assert meta["hyperparameters"] == "SB3 defaults"
    ev = meta["evaluation"]
    assert ev["seeds"] == list(range(10)) and set(ev["tests"]) == {"ppo finds more people than uniform_random",
                                                                  "ppo finds more people than hover"}
    assert f"{stem}.zip" in (root / "models" / "README.md").read_text()
    agent = agent_from_config(load_agent_config(config))
    assert agent.action_settings["action"] == "native"
    assert agent.action_settings.get("frame", "absolute") == frame
    env = gym.make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # v0 is out of date, on purpose
            res = run_episode(env, agent, seed=0)
    finally:
        env.close()
    assert res["terminated"] and res["steps"] < 200
    return meta


def test_the_default_ppo_search_policy_is_shipped_with_its_record():
    """Issue 26, point 5: SB3's default PPO, 200k steps on the procedural search ids, is
    shipped with its record: the file its record hashes, the command that made it, the
    held-out evaluation the README quotes; each flies a held-out world through its agent
    config (``ppo_search``: v1, the env's own relative action; ``ppo_search_v0``: v0)."""
    pytest.importorskip("stable_baselines3")
    root = Path(__file__).resolve().parents[1]
    for stem, env_id, config, frame in (("ppo_search_procedural_v1", "ipp_gym/SearchSafeProcedural-v1", "ppo_search",
                                         "relative"),
                                        ("ppo_search_procedural", "ipp_gym/SearchSafeProcedural-v0", "ppo_search_v0",
                                         "absolute")):
        meta = _check_shipped_policy(root, stem, env_id, config, frame)
        assert meta["total_timesteps"] == 200_000
    v1 = json.loads((root / "models" / "ppo_search_procedural_v1.json").read_text())["evaluation"]
    assert all(t["holds"] for t in v1["tests"].values()) and v1["ppo_rank_by_return"] == v1["ppo_rank_by_found"]


def test_the_million_step_policy_is_shipped_with_its_record():
    """Issue 29, point 3: the million-step PPO run on the learning id is shipped with its
    record (as the 200k policies above), one contiguous run of sittings to at least 10^6
    steps with SB3's defaults in 2 workers, and the curve of every rollout up to the
    shipped model."""
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.long_run import read_curve

    root = Path(__file__).resolve().parents[1]
    env_id = "ipp_gym/SearchSafeProcedural-v2"
    meta = _check_shipped_policy(root, "ppo_search_procedural_v2_1m", env_id, "ppo_search_v2", "relative")
    assert meta["command"].startswith(f"python -m ipp_gym.experiments.yardstick --train ppo --ids {env_id} "
                                      "--steps 1000000 --envs 2")
    assert meta["env_id"] == env_id and meta["n_envs"] == 2
    assert meta["complete"] and meta["timesteps"] >= 1_000_000 and meta["total_steps"] == 1_000_000
    segs = meta["segments"]
    assert segs[0]["first_step"] == 0 and segs[-1]["last_step"] == meta["timesteps"]
    assert all(a["last_step"] == b["first_step"] for a, b in zip(segs, segs[1:]))
    assert abs(sum(sg["wall_s"] for sg in segs) - meta["wall_s"]) < 1.0
    curve = read_curve(root / "models" / "training" / "ppo_search_procedural_v2_1m")
    steps = [row["timesteps"] for row in curve]
    assert steps[-1] == meta["timesteps"] and np.all(np.diff(steps) == 4096)   # one row per rollout of 2 x 2,048


def test_a_policy_flies_the_same_waypoints_in_either_action_frame():
    """A native-action SB3 policy carries its training env's action frame in the checkpoint
    (``ipp_gym_action["frame"]``); flown in an env of the other frame, the agent converts,
    so the same observation gives the same waypoints in both."""
    pytest.importorskip("stable_baselines3")
    from ipp_gym.agents.config import agent_from_config, load_agent_config
    from ipp_gym.envs import SearchEnv

    agent = agent_from_config(load_agent_config("ppo_search"))
    opts = {"contact": "stop", "reward": "search", "budget_end": "terminated", "min_leg_m": 1.0}
    envs = {f: SearchEnv("procedural_search", n_waypoints=1, action_frame=f, **opts) for f in ("absolute", "relative")}
    trained = agent.action_settings.get("frame", "absolute")
    for seed in (0, 1):
        wps = {}
        for frame, env in envs.items():
            obs, _ = env.reset(seed=seed)
            for _ in range(3):  # a few steps in, so the UAV is not at the start
                ctx = env.planning_context()
                a = agent.act(obs, ctx)
                wps.setdefault(frame, []).append(ctx.mapping.to_waypoints(a))
                obs, *_ = env.step(a)
        np.testing.assert_allclose(np.array(wps["absolute"]), np.array(wps["relative"]), atol=1e-4)
    assert trained in ("absolute", "relative")
