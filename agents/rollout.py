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

__all__ = ["run_episode", "METRIC_KEYS", "metric_keys", "curve_row", "timed", "TIME_AXES", "EpisodeFailed"]


class EpisodeFailed(RuntimeError):
    """An episode that raised part-way (the agent's ``act``, the env's ``step``): the
    message is the original error's; ``step`` the decision it failed at (0: before the
    first) and ``partial`` the result so far (``curve``, ``steps``, ``clipped_actions``), so
    the harness keeps the curve up to the failure. The original error is the ``__cause__``."""

    def __init__(self, message: str, step: int, partial: dict) -> None:
        super().__init__(message)
        self.step = step
        self.partial = partial


def metric_keys() -> tuple[str, ...]:
    """The per-step metrics recorded from the env's info: every map metric of
    :data:`ipp_gym.metrics.METRICS` (those registered now) and ``collisions``."""
    return map_metric_names() + ("collisions",)


#: the per-step metrics of the built-in registry (see :func:`metric_keys`)
METRIC_KEYS = metric_keys()


def curve_row(info: dict, reward: float = 0.0, plan_s: float = 0.0, keys: tuple[str, ...] | None = None,
              max_height_m: float | None = None) -> dict:
    """One row of a metric curve: the time so far (``t_s``: the env's ``elapsed_s``, flight
    time, or run time when the UAV hovers while it plans), the metrics of ``info``
    (:func:`metric_keys`), the step's ``reward``, the decision's wall time ``plan_s`` and the
    highest point flown so far ``max_height_m``."""
    keys = metric_keys() if keys is None else keys
    return {"t_s": float(info.get("elapsed_s", 0.0)), **{k: info.get(k) for k in keys},
            "reward": float(reward), "plan_s": plan_s, "max_height_m": max_height_m}


def timed(fn, *args):
    """``fn(*args)`` and its wall time [s]."""
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _context(env):
    base = getattr(env, "unwrapped", env)
    fn = getattr(base, "planning_context", None)
    return fn() if fn is not None else None


#: what a curve's time axis counts: ``flight`` — flight time only (planning is free);
#: ``run`` — run time: the UAV hovers in place while the agent plans (for the decision's
#: measured wall time), its camera taking shots on its schedule, and the budget counts it,
#: as the released code logs and budgets its runs (tmplanner_continuous/src/tmplanner.cpp,
#: ``updateMap`` logs each metric at ``ros::Time::now() - initial_run_time``;
#: ``isBudgetSpent`` compares the same clock).
TIME_AXES = ("flight", "run")


class _Tracer:
    """A step's flown path (from the pose it started at) and its shot poses: from the info
    when the env puts them there (``trace_info=True``), else from the env's whole ``path``
    and ``shot_poses`` (what the step added to them)."""

    def __init__(self, base, info: dict) -> None:
        self._base = base
        if "path" in info:
            self.start = np.asarray(info["path"], dtype=float).reshape(-1, 3)
        else:
            self.start = np.asarray(base.path, dtype=float).reshape(-1, 3)
        self._n_path = len(np.asarray(base.path)) if hasattr(base, "path") else 0
        self._n_shots = len(np.asarray(base.shot_poses)) if hasattr(base, "shot_poses") else 0

    def step(self, info: dict) -> tuple[np.ndarray, np.ndarray]:
        if "path" in info and "shot_poses" in info:
            return (np.asarray(info["path"], dtype=float).reshape(-1, 3),
                    np.asarray(info["shot_poses"], dtype=float).reshape(-1, 3))
        full = np.asarray(self._base.path, dtype=float).reshape(-1, 3)
        shots = np.asarray(self._base.shot_poses, dtype=float).reshape(-1, 3)
        flown = full[max(self._n_path - 1, 0):]
        if not len(flown):  # nothing was flown (a hover): the pose it stayed at
            flown = full[-1:]
        new = shots[self._n_shots:]
        self._n_path, self._n_shots = len(full), len(shots)
        return flown, new


def run_episode(env, agent, seed: int, options: dict | None = None, max_steps: int = 10_000,
                time_axis: str = "flight") -> dict[str, Any]:
    """Fly ``agent`` in ``env`` for one episode.

    Args:
        time_axis: ``flight`` or ``run`` (:data:`TIME_AXES`); ``run`` needs an env with
            ``hover(duration_s)`` (:meth:`ipp_gym.envs.search.SearchEnv.hover`). Run-time
            curves depend on the machine's speed: they are not bit-reproducible.

    Returns:
        A dict with ``curve`` (a list of per-step rows: ``t_s`` flight (or run) time, the
        metrics of :func:`metric_keys`, ``reward``, ``plan_s`` the agent's wall time for that
        decision, ``max_height_m``), ``path`` (N, 3), ``shot_poses`` (M, 3), ``terminated``,
        ``truncated``, ``landed`` (the agent reported ``finished`` before the budget was
        spent: the episode stopped there), ``steps``, ``return``, ``plan_s_total``,
        ``clipped_actions`` (decisions whose action lay outside the action space: the env
        clipped them).

    Raises:
        EpisodeFailed: the agent or the env raised; it carries the curve so far and the step.
    """
    if time_axis not in TIME_AXES:
        raise ValueError(f"time_axis must be one of {TIME_AXES}, got {time_axis!r}")
    base = getattr(env, "unwrapped", env)
    if time_axis == "run" and not callable(getattr(base, "hover", None)):
        raise ValueError(f"time_axis 'run' needs an env with hover(duration_s); {type(base).__name__} has none")
    obs, info = env.reset(seed=seed, options=options)
    agent.reset(_context(env), seed)
    keys = metric_keys()
    tracer = _Tracer(base, info)
    path = [tracer.start]
    top = float(path[0][:, 2].max())
    rows = [curve_row(info, keys=keys, max_height_m=top)]
    shots = []
    total = 0.0
    terminated = truncated = False
    steps = 0
    plan_total = 0.0
    landed = False
    clipped = 0
    try:
        while not (terminated or truncated) and steps < max_steps:
            if getattr(agent, "finished", False):  # the agent has landed: no more flight, no more pictures
                landed = True
                break
            action, plan_s = timed(agent.act, obs, _context(env))
            plan_total += plan_s
            if time_axis == "run":
                hover = base.hover(plan_s)
                shots.append(tracer.step(hover)[1])
                if hover["truncated"]:  # the budget ran out while it planned
                    truncated = True
                    steps += 1
                    rows.append(curve_row(hover, 0.0, plan_s, keys, max_height_m=top))
                    break
            obs, reward, terminated, truncated, info = env.step(action)
            clipped += bool(info.get("action_clipped", False))  # the env clipped it into the box
            steps += 1
            total += float(reward)
            flown, step_shots = tracer.step(info)
            top = max(top, float(flown[:, 2].max()))
            rows.append(curve_row(info, reward, plan_s, keys, max_height_m=top))
            path.append(flown[1:])
            shots.append(step_shots)
    except Exception as exc:
        raise EpisodeFailed(f"{type(exc).__name__}: {exc}", steps,
                            {"curve": rows, "steps": steps, "clipped_actions": clipped}) from exc
    return {
        "curve": rows,
        "path": np.concatenate(path),
        "shot_poses": np.concatenate(shots) if shots else np.zeros((0, 3)),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "landed": landed,
        "steps": steps,
        "return": total,
        "plan_s_total": plan_total,
        "clipped_actions": clipped,
    }
