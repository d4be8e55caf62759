"""Run one agent for one episode and record what happened, step by step.

This is the loop the harness, the tests and the examples share: reset the env with a
seed, hand the agent the planning context, act, step, record the metrics after each step
against flight time. It knows the Gymnasium step API and the Agent protocol, nothing else.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ipp_gym.metrics import map_metric_names

__all__ = ["run_episode", "METRIC_KEYS", "metric_keys", "curve_row", "timed"]


def metric_keys() -> tuple[str, ...]:
    """The per-step metrics recorded from the env's info: every map metric of
    :data:`ipp_gym.metrics.METRICS` (those registered now) and ``collisions``."""
    return map_metric_names() + ("collisions",)


#: the per-step metrics of the built-in registry (see :func:`metric_keys`)
METRIC_KEYS = metric_keys()


def curve_row(info: dict, reward: float = 0.0, plan_s: float = 0.0, keys: tuple[str, ...] | None = None) -> dict:
    """One row of a metric curve: the flight time so far (``t_s``), the metrics of ``info``
    (:func:`metric_keys`), the step's ``reward`` and the decision's wall time ``plan_s``."""
    keys = metric_keys() if keys is None else keys
    return {"t_s": float(info.get("elapsed_s", 0.0)), **{k: info.get(k) for k in keys},
            "reward": float(reward), "plan_s": plan_s}


def timed(fn, *args):
    """``fn(*args)`` and its wall time [s]."""
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _context(env):
    base = getattr(env, "unwrapped", env)
    fn = getattr(base, "planning_context", None)
    return fn() if fn is not None else None


def run_episode(env, agent, seed: int, options: dict | None = None, max_steps: int = 10_000) -> dict[str, Any]:
    """Fly ``agent`` in ``env`` for one episode.

    Returns:
        A dict with ``curve`` (a list of per-step rows: ``t_s`` flight time, the metrics of
        :func:`metric_keys`, ``reward``, ``plan_s`` the agent's wall time for that decision),
        ``path`` (N, 3), ``shot_poses`` (M, 3), ``terminated``, ``truncated``, ``steps``,
        ``return``, ``plan_s_total``.
    """
    obs, info = env.reset(seed=seed, options=options)
    agent.reset(_context(env), seed)
    keys = metric_keys()
    rows = [curve_row(info, keys=keys)]
    path = [np.asarray(info["path"], dtype=float).reshape(-1, 3)]
    shots = []
    total = 0.0
    terminated = truncated = False
    steps = 0
    plan_total = 0.0
    while not (terminated or truncated) and steps < max_steps:
        action, plan_s = timed(agent.act, obs, _context(env))
        plan_total += plan_s
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        total += float(reward)
        rows.append(curve_row(info, reward, plan_s, keys))
        path.append(np.asarray(info["path"], dtype=float).reshape(-1, 3)[1:])
        shots.append(np.asarray(info["shot_poses"], dtype=float).reshape(-1, 3))
    return {
        "curve": rows,
        "path": np.concatenate(path),
        "shot_poses": np.concatenate(shots) if shots else np.zeros((0, 3)),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "steps": steps,
        "return": total,
        "plan_s_total": plan_total,
    }
