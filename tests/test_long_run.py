"""The segmented long run (ipp_gym.agents.long_run): a run cut into sittings reaches its
steps with one contiguous record, a curve that agrees with its checkpoint, and refuses to
overwrite or to mix settings."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from ipp_gym.agents.long_run import CURVE_FIELDS, RunFolderError, export_policy, read_curve, train_segment  # noqa: E402

ENV = "ipp_gym/SearchSafeProcedural-v2"
#: short rollouts (2 envs x 16 steps) so a test trains in seconds; the real run uses SB3's defaults
SMALL = {"n_steps": 16, "batch_size": 16, "n_epochs": 1}


def _quiet(*_):
    pass


def test_a_run_in_three_sittings_is_one_contiguous_run(tmp_path):
    out = tmp_path / "run"
    # segment_s tiny: each sitting stops at its first rollout boundary after one rollout
    r0 = train_segment(ENV, out, 96, n_envs=2, segment_s=1e-3, ppo_kwargs=SMALL, log=_quiet)
    assert not r0["complete"] and r0["timesteps"] == 32
    assert (out / "checkpoint.zip").is_file() and not (out / "model.zip").exists()
    r1 = train_segment(ENV, out, 96, n_envs=2, segment_s=1e-3, resume=True, ppo_kwargs=SMALL, log=_quiet)
    assert r1["timesteps"] == 64
    # a run not yet complete is flown where it stands, as the env's own relative action
    exported = export_policy(out, tmp_path / "at_64.zip")
    assert exported["timesteps"] == 64
    import gymnasium as gym

    from ipp_gym.agents.rollout import run_episode
    from ipp_gym.experiments.yardstick import policy

    agent = policy("ppo", ppo_path=exported["path"])
    env = gym.make(ENV)
    try:
        res = run_episode(env, agent, 0, max_steps=3)
    finally:
        env.close()
    assert agent.action_settings["action"] == "native" and agent.action_settings["frame"] == "relative"
    assert res["steps"] >= 1
    r2 = train_segment(ENV, out, 96, n_envs=2, resume=True, ppo_kwargs=SMALL, log=_quiet)
    assert r2["complete"] and r2["timesteps"] == 96 and (out / "model.zip").is_file()
    segs = r2["segments"]
    assert [s["segment"] for s in segs] == [0, 1, 2]
    assert [(s["first_step"], s["last_step"]) for s in segs] == [(0, 32), (32, 64), (64, 96)]
    # each sitting's workers start on fresh training seeds
    assert [s["worker_seed"] for s in segs] == [100000, 100002, 100004]
    assert r2["hyperparameters"] == SMALL
    curve = read_curve(out)
    assert [row["timesteps"] for row in curve] == [32, 64, 96]
    assert set(curve[0]) == set(CURVE_FIELDS)
    assert np.all(np.diff([row["wall_s"] for row in curve]) > 0)
    # the model continued: the step count carried over into the saved model
    from stable_baselines3 import PPO

    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == 96
    # a complete run resumed again does nothing
    assert train_segment(ENV, out, 96, n_envs=2, resume=True, ppo_kwargs=SMALL, log=_quiet)["timesteps"] == 96


def test_resume_drops_curve_rows_past_the_checkpoint(tmp_path):
    """A sitting killed after its last checkpoint leaves rows the checkpoint never saw; they
    go, so the curve and the model agree."""
    out = tmp_path / "run"
    train_segment(ENV, out, 64, n_envs=2, segment_s=1e-3, ppo_kwargs=SMALL, log=_quiet)
    text = (out / "curve.csv").read_text()
    stale = ",".join(["9999"] + ["0"] * (len(CURVE_FIELDS) - 1))
    (out / "curve.csv").write_text(text + stale + "\n")
    train_segment(ENV, out, 64, n_envs=2, resume=True, ppo_kwargs=SMALL, log=_quiet)
    assert [row["timesteps"] for row in read_curve(out)] == [32, 64]


def test_a_run_folder_is_never_overwritten_nor_mixed(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RunFolderError, match="no checkpoint.zip to export"):
        export_policy(out, tmp_path / "x.zip")
    with pytest.raises(RunFolderError, match="nothing to resume"):
        train_segment(ENV, out, 64, resume=True, ppo_kwargs=SMALL, log=_quiet)
    train_segment(ENV, out, 64, n_envs=2, segment_s=1e-3, ppo_kwargs=SMALL, log=_quiet)
    before = (out / "checkpoint.zip").read_bytes()
    with pytest.raises(RunFolderError, match="already holds a run"):
        train_segment(ENV, out, 64, n_envs=2, ppo_kwargs=SMALL, log=_quiet)
    with pytest.raises(RunFolderError, match="n_envs 2 .asked 1."):
        train_segment(ENV, out, 64, n_envs=1, resume=True, ppo_kwargs=SMALL, log=_quiet)
    with pytest.raises(RunFolderError, match="total_steps"):
        train_segment(ENV, out, 128, n_envs=2, resume=True, ppo_kwargs=SMALL, log=_quiet)
    assert (out / "checkpoint.zip").read_bytes() == before
    assert json.loads((out / "record.json").read_text())["timesteps"] == 32
    for kwargs, msg in (({"algo": "sac"}, "replay buffer"), ({"segment_s": float("nan")}, "segment_s"),
                        ({"n_envs": 0}, "positive")):
        with pytest.raises(RunFolderError, match=msg):
            train_segment(ENV, tmp_path / "other", 64, log=_quiet, **kwargs)
    with pytest.raises(RunFolderError, match="unknown env id"):
        train_segment("ipp_gym/Nope-v0", tmp_path / "other", 64, log=_quiet)
