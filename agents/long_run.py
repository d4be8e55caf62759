"""A long SB3 run in wall-clock segments (issue 29's million-step run; needs the rl extra).

A million PPO steps take hours on two cores, more than one sitting. :func:`train_segment`
trains SB3's PPO with its default hyperparameters (``MultiInputPolicy``; every other
argument SB3's default) on a registered id in ``n_envs`` ``SubprocVecEnv`` workers (one BLAS
and one torch thread each) and stops itself at a *rollout boundary* once ``segment_s`` of
wall time have passed. Called again with ``resume=True`` on the same folder it goes on from
where it stopped, until ``total_steps``. The folder holds:

``checkpoint.zip``
    the model after its last completed update (SB3's ``save``: the parameters, Adam's
    state, ``num_timesteps``), written atomically at the start of a rollout, every
    ``checkpoint_s`` and at the segment's end. A killed segment loses at most
    ``checkpoint_s`` of work, never the run.
``curve.csv``
    one row per rollout: ``timesteps``, the training wall time so far, and the mean return,
    people found (``targets_found``), final RSE, length and share of episodes that ended in
    a contact over the last 100 training episodes (SB3's ``ep_info_buffer``, filled by the
    ``Monitor`` wrapper). On resume the rows past the checkpoint are dropped, so the curve
    and the checkpoint always agree.
``record.json``
    what was run and on what: the id, the algorithm, the seed, the versions, and one entry
    per segment (its first and last step, wall time, steps per second, the git commit, the
    date). ``complete`` turns true when ``total_steps`` are reached, and ``model.zip`` is
    then written beside the checkpoint.

What a segmented run is not: bit-for-bit the same as one uninterrupted run. A resumed
segment starts fresh episodes (the env workers' seeds are ``seed + n_envs * segment``, all
training seeds) and reseeds torch with the same rule, so its random stream differs from the
one an unbroken run would have drawn; the optimiser state, the parameters and the step
count carry over exactly, and PPO's defaults have a constant learning rate and clip range,
so no schedule depends on where the run was cut. The record says how many segments made it.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from ipp_gym.agents.rl import require_rl
from ipp_gym.parallel import single_threaded_workers

__all__ = ["train_segment", "read_curve", "export_policy", "native_action_settings", "CURVE_FIELDS", "RunFolderError"]

#: the columns of ``curve.csv``
CURVE_FIELDS = ("timesteps", "wall_s", "episodes", "return_mean", "found_mean", "rse_mean", "length_mean",
                "contact_share")
#: the info keys each finished episode's Monitor record carries (the env's step info)
EPISODE_KEYS = ("targets_found", "rse", "collisions")


class RunFolderError(ValueError):
    """A run folder that cannot be started or resumed as asked (it names the folder and why)."""


def read_curve(out: str | os.PathLike[str]) -> list[dict]:
    """The rows of ``out/curve.csv`` as dicts of floats (``[]`` when there is none)."""
    path = Path(out) / "curve.csv"
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _write_curve(out: Path, rows: list[dict]) -> None:
    tmp = out / "curve.csv.tmp"
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CURVE_FIELDS)
        w.writeheader()
        for row in rows:
            w.writerow({k: int(row[k]) if k in ("timesteps", "episodes") else row[k] for k in CURVE_FIELDS})
    os.replace(tmp, out / "curve.csv")


def _git_commit() -> str | None:
    """HEAD of the checkout this module runs from, with ``-dirty`` when its tracked files
    differ from it (``None`` outside a git checkout, e.g. an installed wheel)."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=here).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, check=True, cwd=here).stdout.strip()
    except Exception:
        return None
    return (head + "-dirty" if dirty else head) or None


def _episode_summary(buffer) -> dict:
    """Means over SB3's ``ep_info_buffer`` (the last 100 training episodes)."""
    eps = list(buffer)
    if not eps:
        return {"episodes": 0, "return_mean": float("nan"), "found_mean": float("nan"), "rse_mean": float("nan"),
                "length_mean": float("nan"), "contact_share": float("nan")}

    def mean(key):
        return float(np.mean([float(e[key]) for e in eps if key in e])) if any(key in e for e in eps) else float("nan")

    return {"episodes": len(eps), "return_mean": mean("r"), "found_mean": mean("targets_found"),
            "rse_mean": mean("rse"), "length_mean": mean("l"),
            "contact_share": float(np.mean([float(e.get("collisions", 0)) > 0 for e in eps]))}


def native_action_settings(env_id: str) -> dict:
    """What the project's SB3 agents need to fly a policy of ``env_id``: the env's own action
    in its frame (``ipp_gym.agents.rl``; a relative-frame policy flown in an absolute-frame
    env is converted)."""
    import gymnasium as gym

    return {"action": "native", "min_leg_m": 0.0, "env_id": env_id,
            "frame": gym.spec(env_id).kwargs.get("action_frame", "absolute")}


def export_policy(out: str | os.PathLike[str], dest: str | os.PathLike[str]) -> dict:
    """The run's latest checkpoint as a policy file the project's agents fly (``--ppo
    ID=dest`` in the yardstick, agent type ``ppo``): a run not yet complete can be evaluated
    where it stands. Returns ``{"timesteps", "path"}``."""
    require_rl()
    from stable_baselines3 import PPO

    out = Path(out)
    ckpt = out / "checkpoint.zip"
    if not ckpt.is_file():
        raise RunFolderError(f"{out}: no {ckpt.name} to export")
    record = json.loads((out / "record.json").read_text())
    model = PPO.load(ckpt, device="cpu")
    model.ipp_gym_action = native_action_settings(record["env_id"])
    Path(dest).parent.mkdir(parents=True, exist_ok=True)
    model.save(dest)
    return {"timesteps": int(model.num_timesteps), "path": str(dest)}


def _save_atomic(model, path: Path) -> None:
    tmp = path.with_name(path.stem + ".tmp.zip")
    model.save(tmp)
    os.replace(tmp, path)


def train_segment(env_id: str, out: str | os.PathLike[str], total_steps: int, *, algo: str = "ppo",
                  n_envs: int = 2, seed: int | None = None, segment_s: float | None = None,
                  checkpoint_s: float = 600.0, resume: bool = False, command: str | None = None,
                  ppo_kwargs: dict | None = None, log=print) -> dict:
    """Train (or, with ``resume``, go on training) SB3's ``algo`` with its defaults on
    ``env_id`` toward ``total_steps`` in ``out``, for at most ``segment_s`` of wall time
    (``None``: to the end), stopping at a rollout boundary. Returns the record.
    ``ppo_kwargs`` overrides PPO's defaults (the tests' short rollouts); the record then
    names them instead of "SB3 defaults"."""
    require_rl()
    import gymnasium as gym
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    import ipp_gym

    if algo != "ppo":
        # SAC's replay buffer is not in SB3's save: a resumed SAC would start with an empty one
        raise RunFolderError(f"algo must be 'ppo' (an on-policy run resumes exactly; SAC's replay buffer "
                             f"is not checkpointed), got {algo!r}")
    if int(total_steps) < 1 or int(n_envs) < 1:
        raise RunFolderError(f"total_steps and n_envs must be positive, got {total_steps}, {n_envs}")
    if segment_s is not None and not (np.isfinite(segment_s) and segment_s > 0):
        raise RunFolderError(f"segment_s must be a positive number of seconds, got {segment_s!r}")
    if env_id not in ipp_gym.ENV_IDS:
        raise RunFolderError(f"unknown env id {env_id!r}")
    seed = ipp_gym.TRAIN_SEED_START if seed is None else int(seed)
    out = Path(out)
    ckpt = out / "checkpoint.zip"
    rec_path = out / "record.json"
    if ckpt.exists() and not resume:
        raise RunFolderError(f"{out} already holds a run ({ckpt.name}); pass resume to go on with it, "
                             "or choose another folder")
    if resume and not ckpt.exists():
        raise RunFolderError(f"{out}: nothing to resume (no {ckpt.name})")
    record: dict[str, Any]
    if resume:
        record = json.loads(rec_path.read_text())
        asked = {"env_id": env_id, "algo": algo, "n_envs": int(n_envs), "seed": seed, "total_steps": int(total_steps),
                 "hyperparameters": dict(ppo_kwargs) if ppo_kwargs else "SB3 defaults"}
        differ = {k: (record.get(k), v) for k, v in asked.items() if record.get(k) != v}
        if differ:
            raise RunFolderError(f"{out}: the run was started with other settings: "
                                 + ", ".join(f"{k} {a!r} (asked {b!r})" for k, (a, b) in differ.items()))
        if record.get("complete"):
            log(f"{out}: complete at {record['timesteps']} steps; nothing to do")
            return record
    else:
        out.mkdir(parents=True, exist_ok=True)
        record = {"env_id": env_id, "algo": algo, "policy": "MultiInputPolicy",
                  "hyperparameters": dict(ppo_kwargs) if ppo_kwargs else "SB3 defaults",
                  "n_envs": int(n_envs), "vec_env": "SubprocVecEnv", "seed": seed, "total_steps": int(total_steps),
                  "timesteps": 0, "wall_s": 0.0, "complete": False, "segments": [],
                  "command": command,
                  "versions": {"ipp_gym": ipp_gym.__version__, "stable_baselines3": sb3.__version__,
                               "torch": torch.__version__, "gymnasium": gym.__version__,
                               "python": platform.python_version()}}
    k = len(record["segments"])
    seg_seed = seed + int(n_envs) * k
    torch.set_num_threads(1)
    cls = sb3.PPO
    with single_threaded_workers():
        venv = make_vec_env(env_id if ":" in env_id else f"ipp_gym:{env_id}", n_envs=int(n_envs), seed=seg_seed,
                            vec_env_cls=SubprocVecEnv, monitor_kwargs={"info_keywords": EPISODE_KEYS})
    rows = read_curve(out) if resume else []
    try:
        if resume:
            model = cls.load(ckpt, env=venv, device="cpu")
            model.set_random_seed(seg_seed)
            rows = [r for r in rows if r["timesteps"] <= model.num_timesteps]
        else:
            model = cls("MultiInputPolicy", venv, seed=seed, device="cpu", verbose=0, **(ppo_kwargs or {}))
        model.ipp_gym_action = native_action_settings(env_id)  # every checkpoint flies as the env's own action
        start_steps = int(model.num_timesteps)
        commit = _git_commit()  # the code this sitting runs (HEAD may move while it trains)
        wall_before = float(record["wall_s"])
        t0 = time.perf_counter()
        deadline = None if segment_s is None else t0 + float(segment_s)

        class _Segment(BaseCallback):
            """Saves at rollout starts (after each update), logs each rollout's curve row, and
            stops the run at the first rollout start past the deadline."""

            def __init__(self) -> None:
                super().__init__()
                self.last_save = time.perf_counter()
                self.stop = False
                self.saved_steps = start_steps

            def _on_rollout_start(self) -> None:
                now = time.perf_counter()
                steps = int(self.model.num_timesteps)
                if steps > start_steps:
                    row = {"timesteps": steps, "wall_s": wall_before + now - t0,
                           **_episode_summary(self.model.ep_info_buffer)}
                    rows.append(row)
                    log(f"  {steps:>9,} steps  return {row['return_mean']:.3f}  found {row['found_mean']:.2f}  "
                        f"rse {row['rse_mean']:.3f}  {(steps - start_steps) / (now - t0):.1f} steps/s")
                past = deadline is not None and now >= deadline
                if steps > start_steps and (past or now - self.last_save >= checkpoint_s):
                    self.checkpoint(steps, now)
                self.stop = past and steps > start_steps  # a sitting always does one rollout and its update

            def checkpoint(self, steps: int, now: float) -> None:
                _save_atomic(self.model, ckpt)
                _write_curve(out, rows)
                self.saved_steps = steps
                self.last_save = now
                _write_record(steps, now, complete=False)

            def _on_step(self) -> bool:
                return not self.stop

        def _write_record(steps: int, now: float, complete: bool) -> None:
            seg = {"segment": k, "first_step": start_steps, "last_step": steps, "wall_s": now - t0,
                   "steps_per_s": (steps - start_steps) / max(now - t0, 1e-9), "worker_seed": seg_seed,
                   "git_commit": commit, "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                   "host_cpus": os.cpu_count(), "command": command}
            segs = record["segments"][:k] + [seg]
            record.update(segments=segs, timesteps=int(steps), wall_s=wall_before + now - t0, complete=complete,
                          steps_per_s=int(steps) / max(wall_before + now - t0, 1e-9))
            tmp = rec_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(record, indent=1) + "\n")
            os.replace(tmp, rec_path)

        cb = _Segment()
        if start_steps == 0:
            _save_atomic(model, ckpt)  # the run exists from its first second
            _write_curve(out, rows)
            _write_record(0, time.perf_counter(), complete=False)
        model.learn(total_timesteps=int(total_steps) - start_steps, callback=cb, reset_num_timesteps=False)
        now = time.perf_counter()
        steps = int(model.num_timesteps)
        if not cb.stop:
            # learn ran to total_steps: the last update is done and it is the final model
            rows.append({"timesteps": steps, "wall_s": wall_before + now - t0,
                         **_episode_summary(model.ep_info_buffer)})
            _save_atomic(model, ckpt)
            _write_curve(out, rows)
            model.save(out / "model.zip")
            _write_record(steps, now, complete=True)
            log(f"{out}: complete at {steps:,} steps")
        else:
            log(f"{out}: segment {k} stopped at {cb.saved_steps:,} of {int(total_steps):,} steps "
                "(resume to go on)")
    finally:
        venv.close()
    return json.loads(rec_path.read_text())
