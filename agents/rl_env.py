"""The training env of the learned policies: SearchEnv and three wrappers (no torch here).

SB3's worker processes build their env from :func:`make_training_env`, so this module keeps
to numpy and Gymnasium (the policy and the training loop live in ``ipp_gym.agents.rl_policy`` and
``ipp_gym.agents.rl_train``). Training is the one place under ``agents/`` that touches an env: an
agent acting in the harness still sees only the observation and the context.

* :class:`WaypointActions` — the policy's action is *one* target point in the env's
  normalised action box ``[-1, 1]^3``; the wrapper flies the straight leg to it with the
  env's own number of waypoints (spread evenly along the segment, as the baselines do with
  :func:`ipp_gym.agents.base.straight_leg_action`). With ``n_waypoints = 1`` it is the identity.
  The agent applies the same map at test time (:func:`leg_action`), so the policy flies the
  same plans in training and in the harness.
* :class:`SeededEpisodes` — every episode is reset with an explicit seed from a fixed
  sequence (``start, start + stride, ...``), so the training seeds are a known set, disjoint
  from the held-out seeds of the evaluation (the env's own RNG would otherwise chain seeds).
* :class:`TrainingReward` — the reward the learner sees: the env's 5.1 reward scaled
  (``kind: env``), or the drop in RSE (``kind: rse``: ground truth, a privileged training
  signal the policy never observes) with a fixed penalty on contact.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ipp_gym.envs import WaypointMapping

__all__ = ["leg_action", "WaypointActions", "SeededEpisodes", "TrainingReward", "make_training_env",
           "set_worker_threads"]


def leg_action(position: np.ndarray, target: np.ndarray, low: np.ndarray, high: np.ndarray,
               n_waypoints: int, min_leg_m: float = 0.0) -> np.ndarray:
    """The env action that flies straight from ``position`` to the normalised ``target``.

    Args:
        position: the UAV's position [m] (3,).
        target: the policy's action, a point of ``[-1, 1]^3`` (clipped to it).
        low, high: the env's :class:`~ipp_gym.envs.WaypointMapping` bounds [m].
        n_waypoints: the env's waypoints per action.
        min_leg_m: [m] a target closer than this is pushed out along the same direction to
            this distance (then clipped to the box; straight up if it is the position itself),
            so a deterministic policy whose target is where it already is (a fixed point of
            its mean) cannot hover in 0.1 s plans for the rest of the budget.
    """
    low = np.asarray(low, dtype=float)
    high = np.asarray(high, dtype=float)
    a = np.clip(np.asarray(target, dtype=float).reshape(3), -1.0, 1.0)
    end = low + (a + 1.0) / 2.0 * (high - low)
    start = np.clip(np.asarray(position, dtype=float).reshape(3), low, high)
    if min_leg_m > 0:
        d = end - start
        n = float(np.linalg.norm(d))
        if n < min_leg_m:
            u = d / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])
            end = np.clip(start + min_leg_m * u, low, high)
    fractions = np.arange(1, n_waypoints + 1) / n_waypoints
    wps = start + fractions[:, None] * (end - start)
    wps[-1] = end
    out = 2.0 * (wps - low) / (high - low) - 1.0
    return np.clip(out, -1.0, 1.0).reshape(-1).astype(np.float32)


class WaypointActions(gym.ActionWrapper):
    """One target point per action, flown as a straight leg with the env's waypoints
    (at least ``min_leg_m`` long: see :func:`leg_action`)."""

    def __init__(self, env: gym.Env, min_leg_m: float = 0.0) -> None:
        super().__init__(env)
        self.min_leg_m = float(min_leg_m)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        base = self.env.unwrapped
        mapping = WaypointMapping.for_world(base.instance.world)
        return leg_action(base.path[-1], action, mapping.low, mapping.high, base.n_waypoints, self.min_leg_m)


class SeededEpisodes(gym.Wrapper):
    """Reset episode ``k`` with seed ``start + k·stride``, whatever seed the caller passes.

    The caller's seed is ignored on purpose: SB3 seeds a VecEnv's first reset with the model
    seed (``seed + i``), which would put small seeds — the harness's test seeds — among the
    training episodes.
    """

    def __init__(self, env: gym.Env, start: int, stride: int = 1) -> None:
        super().__init__(env)
        self.start = int(start)
        self.stride = int(stride)
        self.episode = 0
        self.last_seed: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = self.start + self.episode * self.stride
        self.episode += 1
        self.last_seed = seed
        return self.env.reset(seed=seed, options=options)


class TrainingReward(gym.Wrapper):
    """The learner's reward; the env's own reward stays in ``info["env_reward"]``.

    ``kind="env"``: ``scale · r`` with ``r`` the env's 5.1 reward (its settings come from the
    scenario and the training config's ``overrides``). ``kind="rse"``: ``scale · (RSE before
    − RSE after)`` of the step, minus ``collision_penalty`` if the step's leg touched
    something (``terminated`` in the thesis's envs, ``info["contact"]`` in the learnable
    ids, whose leg is cut there and the episode goes on); an episode's return is then
    ``scale · (RSE₀ − RSE_final)`` less the penalties.

    ``budget_end="terminal"`` reports the spent budget as ``terminated`` (the budget is part
    of the observation, so no value lies beyond it: SB3 must not bootstrap there, as it does
    on ``truncated``); ``"truncated"`` keeps the env's signal.
    """

    def __init__(self, env: gym.Env, kind: str = "env", scale: float = 1.0, collision_penalty: float = 0.0,
                 budget_end: str = "terminal") -> None:
        super().__init__(env)
        if kind not in ("env", "rse"):
            raise ValueError(f"reward kind must be 'env' or 'rse', got {kind!r}")
        if budget_end not in ("terminal", "truncated"):
            raise ValueError(f"budget_end must be 'terminal' or 'truncated', got {budget_end!r}")
        self.kind = kind
        self.scale = float(scale)
        self.collision_penalty = float(collision_penalty)
        self.budget_end = budget_end
        self._rse = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._rse = float(info["rse"])
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info)
        info["env_reward"] = float(reward)
        if self.kind == "env":
            r = self.scale * float(reward)
        else:
            rse = float(info["rse"])
            r = self.scale * (self._rse - rse)
            self._rse = rse
            if terminated or bool(info.get("contact", False)):
                r -= self.collision_penalty
        if truncated and not terminated and self.budget_end == "terminal":
            # the remaining budget is in the observation, so the end of the budget is a
            # terminal state of this MDP (nothing to bootstrap), not a time-limit cut
            info["budget_spent"] = True
            terminated, truncated = True, False
        return obs, float(r), terminated, truncated, info


def set_worker_threads(n: int = 1) -> None:
    """One BLAS (and torch, if loaded) thread in this process."""
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=n)
    except Exception:  # pragma: no cover - threadpoolctl is a core dependency
        pass
    import sys

    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)


def make_training_env(env_id: str, env_kwargs: dict[str, Any], action: str = "waypoint", reward: dict | None = None,
                      seed_start: int | None = None, seed_stride: int = 1, threads: int | None = 1,
                      min_leg_m: float = 0.0) -> gym.Env:
    """SearchEnv by id with the wrappers of this module (used in the workers and for evaluation).

    Args:
        env_id: a registered id (``ipp_gym/Search-v0`` ...).
        env_kwargs: ``scenario``, ``n_waypoints``, ``overrides`` for ``gymnasium.make``.
        action: ``"waypoint"`` (:class:`WaypointActions`) or ``"native"`` (the env's action).
        reward: :class:`TrainingReward` settings (``kind``, ``scale``, ``collision_penalty``);
            None keeps the env's reward.
        seed_start, seed_stride: :class:`SeededEpisodes` (None: no wrapper).
        threads: BLAS/torch threads of this process (None: leave them).
        min_leg_m: (waypoint) the shortest leg [m].
    """

    if threads is not None:
        set_worker_threads(threads)
    env = gym.make(env_id, **{k: v for k, v in env_kwargs.items() if v is not None})
    if action == "waypoint":
        env = WaypointActions(env, min_leg_m)
    elif action != "native":
        raise ValueError(f"action must be 'waypoint' or 'native', got {action!r}")
    if reward is not None:
        env = TrainingReward(env, **reward)
    if seed_start is not None:
        env = SeededEpisodes(env, seed_start, seed_stride)
    return env
