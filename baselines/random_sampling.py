"""Random sampling planner (thesis 6.5.1, Alg. 7).

Each decision draws uniform random points of the flyable volume (the env's action box in
metres, ``context.mapping.low/high``) and flies a straight leg to the first one that the
UAV can reach without contact (``world.points_visible_from``: the UAV's sphere swept along
the segment). Measurements are taken by the env along the way.

The draws are vectorised: batches of ``batch_size`` points are tested at once and the
first reachable one in draw order is kept, so the choice depends only on the seed and the
world. Each leg is checked as the env will fly it (:func:`checked_leg`); should the UAV not
be at rest (an env that chains plans through their full end state would bend a straight
leg) the agent hovers for one step and then flies to the point it chose. SearchEnv starts
every plan from rest, so this guard does not fire there.

If no point of the volume is reachable after ``max_draws`` draws (a UAV boxed in), short
legs within ``rescue_radius_m`` are tried, and as the last resort the action holds the
current position (a hover: the env flies a zero-length plan). It never raises.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ipp_gym.agents.base import BaseAgent, straight_leg_action
from ipp_gym.agents.safety import safe_hover_action, waypoints_flown
from ipp_gym.flight import certified_clearance

__all__ = ["RandomSampling", "checked_leg", "hover_action", "at_rest", "LEG_DEVIATION_TOL_M"]

#: [m] legs shorter than this are not worth flying in the rescue search
_MIN_RESCUE_LEG_M = 0.2


class RandomSampling(BaseAgent):
    """Fly straight to uniformly drawn reachable points of the flyable volume (Alg. 7)."""

    name = "random"

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        min_leg_m: float = Field(2.0, ge=0.0, le=100.0,
                                 description="[m] reject targets closer than this to the UAV")
        max_draws: int = Field(2048, ge=1, le=1_000_000,
                               description="random points drawn per decision before the rescue search")
        batch_size: int = Field(256, ge=1, le=65_536,
                                description="points tested at once (vectorised reachability)")
        rescue_radius_m: float = Field(3.0, gt=0.0, le=100.0,
                                       description="[m] radius of the short legs tried when nothing is reachable")

    def __init__(self, params: Params | None = None) -> None:
        super().__init__()
        self.params = params if params is not None else self.Params()
        self._pending: np.ndarray | None = None
        self.n_hovers = 0
        self.n_settles = 0
        self.n_rescues = 0

    def reset(self, context: Any, seed: int | None = None) -> None:
        super().reset(context, seed)
        self._pending = None
        self.n_hovers = 0
        self.n_settles = 0
        self.n_rescues = 0

    # ------------------------------------------------------------------ decisions
    def act(self, observation: Any, context: Any) -> np.ndarray:
        if self._pending is not None:  # the target chosen before a settling hover
            target, self._pending = self._pending, None
            action, _ = checked_leg(context, target)
            if action is not None:
                return action

        pos = np.asarray(context.position, dtype=float)
        lo = np.asarray(context.mapping.low, dtype=float)
        hi = np.asarray(context.mapping.high, dtype=float)
        p = self.params

        drawn = 0
        while drawn < p.max_draws:
            n = min(p.batch_size, p.max_draws - drawn)
            drawn += n
            pts = self.rng.uniform(lo, hi, size=(n, 3))
            far = np.linalg.norm(pts - pos, axis=1) >= p.min_leg_m
            action = self._first_reachable(context, pts[far])
            if action is not None:
                return action

        # Rescue: short legs around the UAV, clipped to the volume.
        self.n_rescues += 1
        for _ in range(4):
            d = self.rng.normal(size=(p.batch_size, 3))
            d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
            r = p.rescue_radius_m * self.rng.uniform(0.0, 1.0, size=(p.batch_size, 1)) ** (1 / 3)
            pts = np.clip(pos + r * d, lo, hi)
            long_enough = np.linalg.norm(pts - pos, axis=1) >= _MIN_RESCUE_LEG_M
            action = self._first_reachable(context, pts[long_enough])
            if action is not None:
                return action

        self.n_hovers += 1
        return safe_hover_action(context)

    def _first_reachable(self, context, pts: np.ndarray) -> np.ndarray | None:
        """The action to the first point of ``pts`` that is safe as flown (or a settling
        hover, keeping that point for the next decision); None if there is none."""
        if len(pts) == 0:
            return None
        ok = context.world.points_visible_from(context.position, pts)
        for i in np.flatnonzero(ok):
            action, settle = checked_leg(context, pts[i])
            if action is not None:
                return action
            if settle:
                self._pending = pts[i]
                self.n_settles += 1
                return safe_hover_action(context)
        return None


#: [m] the planned flight may stray at most this far from the straight segment
LEG_DEVIATION_TOL_M = 0.02
#: [s] sample step of the deviation check along the planned flight
_DEV_DT_S = 0.02


def at_rest(state, tol: float = 1e-6) -> bool:
    """Whether velocity, acceleration, jerk and snap (if carried) are all ~0."""
    for name in ("velocity", "acceleration", "jerk", "snap"):
        v = getattr(state, name, None)
        if v is not None and float(np.max(np.abs(v))) > tol:
            return False
    return True


def checked_leg(context, target: np.ndarray) -> tuple[np.ndarray | None, bool]:
    """The straight-leg action to ``target`` if it is collision free as the env flies it.

    Four checks: the straight segment the env will be asked to fly (the float32 action
    mapped back to metres, a leg shorter than the env's ``min_leg_m`` stretched as the env
    stretches it) passes ``world.points_visible_from``; the env's own plan for those
    waypoints (``context.flight(...).plan``) stays within ``LEG_DEVIATION_TOL_M`` of that
    segment; the env's contact check finds nothing along the whole plan (the flight with no
    budget cut: ``remaining_s=inf``); and :func:`ipp_gym.flight.certified_clearance` is
    positive along it (no graze between the env's samples).

    The plan strays from the segment when the UAV is not at rest at its start (a state
    carrying a previous plan's end snap, which the next minimum-snap plan honours). A short
    hover (all waypoints on the current position) drains it.

    Returns:
        ``(action, False)`` if the leg is safe; ``(None, True)`` if it is not but may be
        after a hover (the UAV is not at rest); ``(None, False)`` otherwise.
    """
    action = np.clip(straight_leg_action(context, target), -1.0, 1.0)
    wps = waypoints_flown(context, action)
    start = np.asarray(context.position, dtype=float)
    end = wps[-1]
    if not context.world.points_visible_from(start, end[None, :])[0]:
        return None, False
    flight = context.flight(wps, remaining_s=float("inf"))  # the whole leg, past the budget too
    _, pts = flight.plan.sample(_DEV_DT_S)
    if (_segment_deviation(pts, start, end) <= LEG_DEVIATION_TOL_M and not flight.terminated
            and certified_clearance(flight.plan, flight.plan.duration, context.world) > 0.0):
        return action, False
    return None, not at_rest(context.state)


def _segment_deviation(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance of ``pts`` from the segment a→b."""
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(pts)) if dd < 1e-18 else np.clip((pts - a) @ d / dd, 0.0, 1.0)
    return float(np.max(np.linalg.norm(pts - (a + t[:, None] * d), axis=1)))


def hover_action(context) -> np.ndarray:
    """Hold the current position (every waypoint on it): the env flies a zero-length
    plan, which also brings the UAV to rest."""
    pos = np.asarray(context.position, dtype=float)
    wps = np.repeat(pos[None, :], context.n_waypoints, axis=0)
    return np.clip(context.mapping.to_action(wps), -1.0, 1.0)
