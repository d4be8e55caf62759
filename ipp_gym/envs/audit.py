"""An independent safety audit of every leg a :class:`~ipp_gym.envs.search.SearchEnv` flies.

The env decides contacts with its own rule (Alg. 4: the plan sampled every
:data:`~ipp_gym.flight.CONTACT_DT_S`, the first contact bisected; :func:`ipp_gym.flight.contact_time`).
A safety claim should not rest on the code it checks, so :class:`SafetyAudit` re-checks each
step's *commanded* leg — the full minimum-snap plan cut at the budget, what the UAV would fly
if nothing stopped it — on a grid five times finer (:data:`AUDIT_DT_S`), with the world's
vectorised signed distance (not the env's scalar path), and keeps its own counts:

* ``contacts``: legs along which the UAV's sphere touches an obstacle (danger zones
  included), the ground or a wall (signed distance below ``uav_radius_m``);
* ``band_exits``: legs along which the UAV's centre leaves the flight band
  ``[min_height_m, max_height_m]``;
* ``min_clearance_m``: the smallest signed distance less the radius over every sample (and
  the start), and ``min_band_margin_m``, the smallest distance inside the band.

It wraps any single-UAV env whose unwrapped env has ``last_flight``, ``instance`` and the
info's ``remaining_s`` (the built-in ones); it changes nothing the env does or returns.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["AUDIT_DT_S", "SafetyAudit", "audit_leg"]

#: [s] the audit's sample spacing: a fifth of the env's contact check's (0.05 s); at the
#: thesis's 5 m/s a sample every 5 cm
AUDIT_DT_S = 0.01


def audit_leg(traj, duration_s: float, world, dt: float = AUDIT_DT_S) -> tuple[float, float]:
    """``(min clearance [m], min band margin [m])`` of ``traj`` over ``[0, duration_s]``,
    sampled every ``dt`` and at both ends: the clearance is the world's signed distance
    (obstacles, ground, walls) less the UAV radius, the band margin the distance of the
    centre inside ``[min_height_m, max_height_m]``; either is negative where the leg touches
    or leaves."""
    t_end = max(float(duration_s), 0.0)
    times = np.arange(0.0, t_end, dt)
    times = np.append(times, t_end)
    pts = np.atleast_2d(traj.position(times))
    clearance = world.signed_distance(pts) - world.uav_radius_m
    band = np.minimum(pts[:, 2] - world.min_height_m, world.max_height_m - pts[:, 2])
    return float(clearance.min()), float(band.min())


class SafetyAudit(gym.Wrapper):
    """Counts contacts and band exits of every step's commanded leg, independently of the
    env (see the module docstring). :meth:`summary` gives the episode's counts."""

    def __init__(self, env: gym.Env, dt: float = AUDIT_DT_S, tol_m: float = 1e-9) -> None:
        super().__init__(env)
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"SafetyAudit dt must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        self.tol_m = float(tol_m)
        self._reset_counts()

    def _reset_counts(self) -> None:
        self._legs = 0
        self._contacts = 0
        self._band_exits = 0
        self._min_clearance = np.inf
        self._min_band = np.inf
        self._remaining = None
        self._env_contacts = 0

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._reset_counts()
        base = self.env.unwrapped
        world = base.instance.world
        start = np.asarray(base.instance.start_m, dtype=float)[None, :]
        self._min_clearance = float(world.signed_distance(start)[0] - world.uav_radius_m)
        self._min_band = float(min(start[0, 2] - world.min_height_m, world.max_height_m - start[0, 2]))
        self._remaining = float(info["remaining_s"])
        return obs, info

    def step(self, action):
        if self._remaining is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated, info = self.env.step(action)
        base = self.env.unwrapped
        flight = base.last_flight
        if flight is not None:
            world = base.instance.world
            horizon = min(float(flight.plan.duration), self._remaining)  # the commanded leg, cut at the budget
            clearance, band = audit_leg(flight.plan, horizon, world, self.dt)
            self._legs += 1
            self._contacts += int(clearance < -self.tol_m)
            self._band_exits += int(band < -self.tol_m)
            self._min_clearance = min(self._min_clearance, clearance)
            self._min_band = min(self._min_band, band)
        self._remaining = float(info["remaining_s"])
        self._env_contacts = int(info.get("collisions", self._env_contacts))
        return obs, reward, terminated, truncated, info

    def summary(self) -> dict:
        """The episode so far: ``legs``, ``contacts``, ``band_exits``, ``min_clearance_m``,
        ``min_band_margin_m`` (the audit's), ``env_contacts`` (the env's own count) and ``dt_s``."""
        return {"legs": self._legs, "contacts": self._contacts, "band_exits": self._band_exits,
                "min_clearance_m": float(self._min_clearance), "min_band_margin_m": float(self._min_band),
                "env_contacts": self._env_contacts, "dt_s": self.dt}
