"""Training learned policies: ``ipp-gym train CONFIG`` (stable-baselines3; needs the rl extra).

:func:`train` reads an agent config's ``params.train`` (:class:`ipp_gym.agents.rl.TrainSettings`) and

* builds ``n_envs`` training envs (:func:`ipp_gym.agents.rl_env.make_training_env`) in worker
  processes (``SubprocVecEnv``; one BLAS and one torch thread each, set before they start),
  every episode reset with a seed of its own from ``train_seed_start`` on;
* trains PPO, SAC, A2C or TD3 with ``MultiInputPolicy`` and the belief CNN
  (:class:`ipp_gym.agents.rl_policy.BeliefExtractor`), SB3 transposing the image channels-first;
* saves checkpoints every ``checkpoint_freq`` steps (``CheckpointCallback``), logs to
  TensorBoard (``<out>/tb``), shows SB3's progress bar;
* evaluates the deterministic policy on the held-out ``eval_seeds`` every ``eval_freq`` steps
  and at the start and the end (:class:`HeldOutEval`: mean final RSE, return, contacts),
  keeping the best by mean final RSE as ``best_model.zip``;
* writes ``model.zip`` (the last), ``best_model.zip``, ``train.json`` (the resolved config,
  seeds, versions, git commit, wall time, steps per second, the evaluation history).

Everything random is seeded (``set_random_seed(seed)``, the model's seed, the episode
seeds), and every process computes on one thread, so the same command gives the same
parameters, bit for bit, on the same machine and versions.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ipp_gym.agents.rl import ALGORITHMS, ON_POLICY, SB3Params, TeamTrainSettings, TrainSettings, require_rl, resolve_path
from ipp_gym.agents.config import AgentConfig, load_agent_config
from ipp_gym.agents.registry import resolve_agent_class
from ipp_gym.configio import ConfigError
from ipp_gym.agents.rl_env import make_training_env, set_worker_threads
from ipp_gym.parallel import THREAD_ENV, single_threaded_workers

__all__ = ["train_single", "build_model", "prepare_run", "run_training", "load_train_settings", "HeldOutEval", "evaluate_policy_rse", "measure_train_steps_per_s", "measure_ppo_defaults_steps_per_s",
           "THREAD_ENV"]



def load_train_settings(config: str | os.PathLike[str] | Any) -> tuple[Any, SB3Params, TrainSettings]:
    """(agent config, validated params, train settings) of an agent config name, path or object."""

    cfg = config if isinstance(config, AgentConfig) else load_agent_config(config)
    cls = resolve_agent_class(cfg.type)
    model = getattr(cls, "Params", None)
    if model is None or not issubclass(model, SB3Params):
        raise ConfigError([f"type: {cfg.type!r} is not a learned policy (one of {', '.join(ALGORITHMS)})"])
    params = model(**cfg.params)
    if params.train is None:
        raise ConfigError([f"{cfg.name}: params.train is missing (what `ipp-gym train` should do)"])
    return cfg, params, params.train


def _versions() -> dict:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for mod in ("ipp_gym", "torch", "stable_baselines3", "gymnasium", "numpy", "scipy"):
        try:
            out[mod] = getattr(__import__(mod), "__version__", None)
        except Exception:  # pragma: no cover
            out[mod] = None
    return out


def _git() -> dict:
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
        return {"commit": head.stdout.strip() or None, "dirty_files": dirty.stdout.split("\n")[:50] if dirty.stdout.strip() else []}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty_files": None}


def _policy_kwargs(ts: TrainSettings) -> dict:
    from torch import nn

    from ipp_gym.agents.rl_policy import BeliefExtractor

    p = ts.policy
    kw: dict[str, Any] = {
        "features_extractor_class": BeliefExtractor,
        "features_extractor_kwargs": {"channels": tuple(p.cnn_channels), "cnn_features": p.cnn_features,
                                      "vector_features": p.vector_features},
        "activation_fn": {"relu": nn.ReLU, "tanh": nn.Tanh}[p.activation],
        "normalize_images": True,
    }
    arch = list(p.net_arch)
    kw["net_arch"] = dict(pi=arch, vf=arch) if ts.algo in ON_POLICY else dict(pi=arch, qf=arch)
    if p.share_features_extractor is not None:
        kw["share_features_extractor"] = p.share_features_extractor
    if p.log_std_init is not None:
        kw["log_std_init"] = p.log_std_init
    return kw


def _algo_kwargs(ts: TrainSettings, action_dim: int) -> dict:
    kw: dict[str, Any] = {"learning_rate": ts.learning_rate, "gamma": ts.gamma}
    for field in ("batch_size", "n_steps", "n_epochs", "gae_lambda", "ent_coef", "buffer_size", "learning_starts",
                  "gradient_steps"):
        v = getattr(ts, field)
        if v is not None:
            kw[field] = v
    if ts.train_freq is not None:
        kw["train_freq"] = (ts.train_freq, "step")
    if ts.action_noise_std:
        from stable_baselines3.common.noise import NormalActionNoise

        kw["action_noise"] = NormalActionNoise(np.zeros(action_dim), ts.action_noise_std * np.ones(action_dim))
    kw.update(ts.algo_kwargs)
    return kw


def evaluate_policy_rse(model, env, seeds, deterministic: bool = True) -> list[dict]:
    """Fly ``model`` in ``env`` (a training env, not vectorised) once per seed; per episode:
    final RSE, learner's and env's return, contact, steps."""
    out = []
    for s in seeds:
        obs, info = env.reset(seed=int(s))
        rse0 = float(info["rse"])
        ret = env_ret = 0.0
        steps = 0
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=deterministic)
            obs, r, terminated, truncated, info = env.step(action)
            ret += float(r)
            env_ret += float(info.get("env_reward", r))
            steps += 1
            done = terminated or truncated
        out.append({"seed": int(s), "rse0": rse0, "rse": float(info["rse"]), "return": ret, "env_return": env_ret,
                    "collided": bool(info.get("collisions", 0)), "steps": steps,
                    "targets_found": info.get("targets_found")})
    return out


def _callbacks():
    from stable_baselines3.common.callbacks import BaseCallback

    class HeldOutEval(BaseCallback):
        """Evaluate on held-out seeds every ``every`` env steps; keep the best by final RSE."""

        def __init__(self, make_env: Callable[[], Any], seeds, every: int, out_dir: Path, log: Callable[[str], None],
                     evaluate_fn: Callable[..., list[dict]] | None = None):
            super().__init__(verbose=0)
            self.evaluate_fn = evaluate_fn or evaluate_policy_rse
            self.make_env = make_env
            self.seeds = tuple(seeds)
            self.every = int(every)
            self.out_dir = Path(out_dir)
            self.say = log
            self.history: list[dict] = []
            self.best: dict | None = None
            self._env = None
            self._next = 0

        def _on_training_start(self) -> None:
            if self.seeds:
                self._env = self.make_env()
                self.evaluate()
                self._next = self.every if self.every > 0 else float("inf")

        def _on_step(self) -> bool:
            if self._env is not None and self.num_timesteps >= self._next:
                self.evaluate()
                while self._next <= self.num_timesteps:
                    self._next += self.every
            return True

        def evaluate(self) -> dict:
            t0 = time.perf_counter()
            eps = self.evaluate_fn(self.model, self._env, self.seeds)
            rse = np.array([e["rse"] for e in eps])
            row = {"timesteps": int(self.num_timesteps), "rse_mean": float(rse.mean()), "rse_std": float(rse.std()),
                   "return_mean": float(np.mean([e["return"] for e in eps])),
                   "env_return_mean": float(np.mean([e["env_return"] for e in eps])),
                   "collisions": int(sum(e["collided"] for e in eps)),
                   "steps_mean": float(np.mean([e["steps"] for e in eps])),
                   "wall_s": time.perf_counter() - t0, "episodes": eps}
            self.history.append(row)
            for key in ("rse_mean", "rse_std", "return_mean", "env_return_mean", "collisions", "steps_mean"):
                self.logger.record(f"eval/{key}", row[key])
            self.logger.dump(self.num_timesteps)
            if self.best is None or row["rse_mean"] < self.best["rse_mean"]:
                self.best = {k: v for k, v in row.items() if k != "episodes"}
                self.model.save(self.out_dir / "best_model.zip")
            self.say(f"eval @ {row['timesteps']:>7d} steps: final RSE {row['rse_mean']:.3f} ± {row['rse_std']:.3f} "
                     f"(seeds {self.seeds[0]}..{self.seeds[-1]}), return {row['return_mean']:.2f}, "
                     f"contacts {row['collisions']}/{len(eps)}, {row['steps_mean']:.1f} steps, "
                     f"{row['wall_s']:.0f} s")
            return row

        def close(self) -> None:
            if self._env is not None:
                self._env.close()

    return HeldOutEval


def HeldOutEval(*args, **kwargs):  # noqa: N802 - the class is built on first use (SB3 import)
    return _callbacks()(*args, **kwargs)


def _vec_env(ts: TrainSettings, n_envs: int, vec_env: str | None = None, seed_start: int | None = None):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    reward = ts.reward.model_dump()
    start = ts.train_seed_start if seed_start is None else seed_start
    fns = [partial(make_training_env, ts.env_id, ts.env_kwargs(), ts.action, reward,
                   seed_start=start + i, seed_stride=n_envs, threads=1, min_leg_m=ts.min_leg_m) for i in range(n_envs)]
    kind = vec_env or ts.vec_env
    with single_threaded_workers():  # inherited by the workers before they import numpy/torch
        venv = SubprocVecEnv(fns) if kind == "subproc" else DummyVecEnv(fns)
    return VecMonitor(venv)


def build_model(ts: TrainSettings, venv, out: Path | None, seed: int):
    from stable_baselines3 import A2C, PPO, SAC, TD3

    cls = {"ppo": PPO, "sac": SAC, "a2c": A2C, "td3": TD3}[ts.algo]
    action_dim = int(np.prod(venv.action_space.shape))
    model = cls("MultiInputPolicy", venv, policy_kwargs=_policy_kwargs(ts), seed=seed, device="cpu", verbose=0,
                tensorboard_log=str(out / "tb") if (ts.tensorboard and out is not None) else None,
                **_algo_kwargs(ts, action_dim))
    # saved with the model (SB3 saves the instance's attributes): the agent maps actions alike
    model.ipp_gym_action = {"action": ts.action, "min_leg_m": ts.min_leg_m, "env_id": ts.env_id}
    return model


def train_single(config: str | os.PathLike[str] | Any, output_dir: str | os.PathLike[str] | None = None,
          total_timesteps: int | None = None, progress_bar: bool | None = None,
          log: Callable[[str], None] | None = None) -> dict:
    """Train the single-UAV policy of agent config ``config`` (name, path or AgentConfig).

    Args:
        output_dir: where to write (default ``params.train.output_dir`` or ``out/train/<name>``).
        total_timesteps: override of ``params.train.total_timesteps`` (a shorter run is the
            same run's prefix: the same seeds, the same updates).
        progress_bar: override of ``params.train.progress_bar``.

    Returns:
        The summary written to ``<out>/train.json``.
    """
    require_rl()
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    cfg, params, ts = load_train_settings(config)
    if isinstance(ts, TeamTrainSettings):
        raise TypeError(f"{cfg.name}: a team policy config (type ppo_team): train it with "
                        "ipp_gym.agents.rl_team.train_team, or ipp_gym.agents.training.train for either kind")
    steps, out, bar = prepare_run(cfg, ts, output_dir, total_timesteps, progress_bar)
    say(f"train {cfg.name}: {ts.algo.upper()} on {ts.env_id} ({ts.scenario or 'its scenario'}), {steps} steps, "
        f"{ts.n_envs} {ts.vec_env} env(s), seed {ts.seed}, reward {ts.reward.kind}; writing {out}")
    venv = _vec_env(ts, ts.n_envs)
    try:
        model = build_model(ts, venv, out, ts.seed)
    except BaseException:
        venv.close()
        raise
    make_eval = partial(make_training_env, ts.env_id, ts.env_kwargs(), ts.action, ts.reward.model_dump(),
                        threads=None, min_leg_m=ts.min_leg_m)
    return run_training(model, venv, cfg, ts, out, steps, bar, say, make_eval)


def prepare_run(cfg, ts: TrainSettings, output_dir, total_timesteps: int | None, progress_bar: bool | None
                ) -> tuple[int, Path, bool]:
    """(steps, output folder, progress bar) of a run, with the learner's threads and seeds set."""
    import torch
    from stable_baselines3.common.utils import set_random_seed

    steps = int(total_timesteps or ts.total_timesteps)
    out = Path(output_dir or ts.output_dir or Path("out") / "train" / cfg.name)
    out.mkdir(parents=True, exist_ok=True)
    bar = ts.progress_bar if progress_bar is None else progress_bar
    set_worker_threads(ts.torch_threads)
    torch.set_num_threads(ts.torch_threads)
    set_random_seed(ts.seed)
    return steps, out, bar


def run_training(model, venv, cfg, ts: TrainSettings, out: Path, steps: int, progress_bar: bool,
                 say: Callable[[str], None], make_eval_env: Callable[[], Any],
                 evaluate_fn: Callable[..., list[dict]] | None = None, extra: dict | None = None,
                 unit: str = "steps") -> dict:
    """Learn ``steps`` with checkpoints and the held-out evaluation, save ``model.zip``, write
    ``train.json`` (with ``extra`` merged in) and return it; closes ``venv``."""
    import stable_baselines3
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    git = _git()  # the code as the run starts
    try:
        callbacks = []
        if ts.checkpoint_freq > 0:
            callbacks.append(CheckpointCallback(save_freq=max(ts.checkpoint_freq // venv.num_envs, 1),
                                                save_path=str(out / "checkpoints"), name_prefix="model"))
        evaluator = HeldOutEval(make_eval_env, ts.eval_seeds, ts.eval_freq, out, say, evaluate_fn=evaluate_fn)
        callbacks.append(evaluator)
        t0 = time.perf_counter()
        model.learn(total_timesteps=steps, callback=CallbackList(callbacks), progress_bar=progress_bar,
                    tb_log_name=cfg.name)
        learn_s = time.perf_counter() - t0
        model.save(out / "model.zip")
        if evaluator._env is not None and (not evaluator.history or evaluator.history[-1]["timesteps"] != model.num_timesteps):
            evaluator.evaluate()
        evaluator.close()
    finally:
        venv.close()
    eval_s = sum(r["wall_s"] for r in evaluator.history)
    summary = {
        "agent": cfg.name, "type": cfg.type, "algo": ts.algo,
        "command": " ".join(["ipp-gym", "train", *sys.argv[2:]]) if sys.argv and "train" in sys.argv[1:2] else None,
        "config": cfg.model_dump(mode="json"),
        "train": ts.model_dump(mode="json"),
        "total_timesteps": int(model.num_timesteps),
        "learn_wall_s": learn_s, "eval_wall_s": eval_s,
        "steps_per_s": model.num_timesteps / learn_s if learn_s > 0 else None,
        "seeds": {"model": ts.seed, "train_episodes_from": ts.train_seed_start,
                  "train_episodes_stride": ts.n_envs, "eval": list(ts.eval_seeds)},
        "best": evaluator.best,
        "eval_history": evaluator.history,
        "files": {"last": str(out / "model.zip"), "best": str(out / "best_model.zip") if evaluator.best else None,
                  "checkpoints": str(out / "checkpoints"), "tensorboard": str(out / "tb") if ts.tensorboard else None},
        "versions": {**_versions(), "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
        "git": git,
        **(extra or {}),
    }
    (out / "train.json").write_text(json.dumps(summary, indent=1) + "\n")
    best = evaluator.best
    say(f"train {cfg.name}: {model.num_timesteps} {unit} in {learn_s:.0f} s ({summary['steps_per_s']:.1f} {unit}/s, "
        f"evaluation {eval_s:.0f} s of it)" + (f"; best held-out final RSE {best['rse_mean']:.3f} ± {best['rse_std']:.3f} "
                                              f"at {best['timesteps']} {unit}" if best else ""))
    return summary


def measure_train_steps_per_s(n_workers: int, steps: int = 128, env_id: str = "ipp_gym/Search-v0",
                              policy: str | os.PathLike[str] | None = "models/ppo_people_one_side.zip") -> float:
    """Training env steps per second of a short PPO run with ``n_workers`` worker processes:
    ``steps`` env steps and one update (worker start-up and loading excluded).

    ``policy``: start from this PPO checkpoint (default: the shipped one, so the episodes
    are whole 150 s flights with their shots, as in training once the policy stops flying
    into the building); None or a missing file: a fresh policy (its episodes mostly end at
    the first contact, so the figure is then mostly overhead)."""
    require_rl()
    import torch
    from stable_baselines3 import PPO


    n_steps = max(steps // n_workers, 2)
    ts = TrainSettings(algo="ppo", env_id=env_id, total_timesteps=steps, n_envs=n_workers, min_leg_m=4.0,
                       n_steps=n_steps, batch_size=n_steps * n_workers // 2, n_epochs=1, eval_seeds=(), eval_freq=0,
                       checkpoint_freq=0, tensorboard=False, progress_bar=False)
    torch.set_num_threads(1)
    venv = _vec_env(ts, n_workers, seed_start=200_000)
    try:
        path = resolve_path(policy) if policy else None
        if path is not None and path.is_file():
            from ipp_gym.agents.rl import check_shipped_model, safe_custom_objects

            check_shipped_model(path)  # a model file is data: nothing of it is unpickled
            model = PPO.load(str(path), env=venv, device="cpu", n_steps=n_steps, batch_size=ts.batch_size, n_epochs=1,
                             tensorboard_log=None, custom_objects={**safe_custom_objects(path),
                                                                   "clip_range": lambda _: 0.2})
        else:
            model = build_model(ts, venv, None, 0)
        t0 = time.perf_counter()
        model.learn(total_timesteps=n_steps * n_workers)
        dt = time.perf_counter() - t0
        return model.num_timesteps / dt
    finally:
        venv.close()


def measure_ppo_defaults_steps_per_s(env_id: str | None = None, n_envs: int = 2, rollouts: int = 1,
                                     vec_env: str = "subproc") -> dict:
    """``ppo_steps_per_s_{n}w``: SB3 PPO with its defaults (``MultiInputPolicy``: SB3's
    ``CombinedExtractor``, 2048 steps per env per rollout, 10 epochs of batches of 64) on
    ``env_id`` (default :data:`ipp_gym.LEARNING_ENV_ID`) in ``n_envs`` ``SubprocVecEnv``
    workers (one BLAS and one torch thread each, as in training), learning included:
    ``rollouts`` whole rollouts and their updates over their wall time (start-up excluded);
    ``ppo_rollout_share_{n}w`` the rollouts' share of it (SB3's own timer of collection);
    ``ppo_update_s_{n}w`` the rest (the updates) and ``ppo_update_ceiling_steps_per_s_{n}w``
    the steps over it: what the figure would be with an env that cost nothing.

    ``vec_env="dummy"``: the envs stepped in the learner's own process (SB3's
    ``DummyVecEnv``, ``make_vec_env``'s default), the keys named ``..._{n}env_dummy``."""
    require_rl()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    import ipp_gym

    env_id = env_id or ipp_gym.LEARNING_ENV_ID

    class _Clock(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rollout_s = 0.0
            self._t0 = 0.0

        def _on_rollout_start(self) -> None:
            self._t0 = time.perf_counter()

        def _on_rollout_end(self) -> None:
            self.rollout_s += time.perf_counter() - self._t0

        def _on_step(self) -> bool:
            return True

    if vec_env not in ("subproc", "dummy"):
        raise ValueError(f"vec_env must be 'subproc' or 'dummy', got {vec_env!r}")
    torch.set_num_threads(1)
    with single_threaded_workers():
        # "module:id": the workers (forkserver) import ipp_gym, which registers the ids
        venv = make_vec_env(env_id if ":" in env_id else f"ipp_gym:{env_id}", n_envs=n_envs,
                            seed=ipp_gym.TRAIN_SEED_START, vec_env_cls=SubprocVecEnv if vec_env == "subproc" else None)
    try:
        model = PPO("MultiInputPolicy", venv, seed=0, device="cpu", verbose=0)
        clock = _Clock()
        t0 = time.perf_counter()
        model.learn(total_timesteps=rollouts * model.n_steps * n_envs, callback=clock)
        dt = time.perf_counter() - t0
    finally:
        venv.close()
    update_s = max(dt - clock.rollout_s, 1e-9)
    tag = f"{n_envs}w" if vec_env == "subproc" else f"{n_envs}env_dummy"
    return {f"ppo_steps_per_s_{tag}": model.num_timesteps / dt, f"ppo_rollout_share_{tag}": clock.rollout_s / dt,
            f"ppo_wall_s_{tag}": dt, f"ppo_update_s_{tag}": update_s,
            # the rate an infinitely fast env would give: the steps over the update's time alone
            f"ppo_update_ceiling_steps_per_s_{tag}": model.num_timesteps / update_s}
