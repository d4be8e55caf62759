"""Safe actions: check an action as the env will fly it, and a shield for policies that don't.

A model-free policy (a learned one, a user's) picks an action without looking at the world;
the env then flies it and, at the first contact, ends the episode (or stops the UAV). A
*shield* (Alshiekh et al., "Safe reinforcement learning via shielding", AAAI 2018) sits
between the two: it lets a safe action through unchanged and replaces an unsafe one by the
nearest safe alternative it can find, using only the agent's
:class:`~ipp_gym.envs.search.PlanningContext` (the env's own flight model and contact check).

* :func:`flies_safely` — whether ``action`` flies without contact as the env flies it: the
  waypoints of :meth:`PlanningContext.waypoints_for` (clipped, mapped, a short leg stretched
  to the env's ``min_leg_m``) and the env's contact check along the plan cut at the budget.
* :func:`safe_hover_action` — a hover if it flies safely (with ``min_leg_m`` > 0 a "hover" is
  a short leg), else a leg of ``max(min_leg_m, 1)`` m in the first of the six axis
  directions that does.
* :func:`shield_action` — the action itself if safe; else the same leg shortened toward the
  UAV (3/4, 1/2, 1/4, 1/10 of it), then :func:`safe_hover_action`. It returns whether it
  intervened, so an agent can count interventions.

Nothing here knows Gymnasium or any learning library.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ipp_gym.flight import certified_clearance

__all__ = ["flies_safely", "safe_hover_action", "shield_action", "waypoints_flown", "SHRINK_FRACTIONS"]

#: the fractions of an unsafe leg the shield tries, longest first
SHRINK_FRACTIONS = (0.75, 0.5, 0.25, 0.1)
_AXES = np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], dtype=float)


def waypoints_flown(context: Any, action) -> np.ndarray:
    """The waypoints the env flies for ``action``: :meth:`PlanningContext.waypoints_for`
    (a short leg stretched to the env's ``min_leg_m``), or for a context without it the
    mapping's waypoints of the clipped action."""
    fn = getattr(context, "waypoints_for", None)
    if fn is not None:
        return fn(action)
    return context.mapping.to_waypoints(np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0))


def flies_safely(context: Any, action) -> bool:
    """True when ``action`` flies without a contact: the env's own check passes — an obstacle,
    the ground, a wall, leaving the band (or, in a team context, a teammate) on its flight
    (:meth:`PlanningContext.flight`) of the waypoints it makes of the action, cut at the
    budget — and so does the certificate :func:`ipp_gym.flight.certified_clearance`, which
    rules out the grazes the env's sampled check lets through between its samples."""
    flight = context.flight(waypoints_flown(context, action))
    if flight.terminated:
        return False
    horizon = min(float(flight.plan.duration), float(context.remaining_s))
    return certified_clearance(flight.plan, horizon, context.world) > 0.0


def _action_to(context: Any, points: np.ndarray) -> np.ndarray:
    """The action whose waypoints are ``points`` (K, 3) [m], clipped into the box."""
    return np.clip(context.mapping.to_action(np.asarray(points, dtype=float).reshape(-1, 3)), -1.0, 1.0)


def safe_hover_action(context: Any) -> np.ndarray:
    """A hover (every waypoint on the UAV) if it flies safely, else a leg of ``max(min_leg_m,
    1)`` m along the first of +z, −z, +x, −x, +y, −y that does (every waypoint at its end);
    the hover when none does (nothing safe is left: the env will judge it)."""
    pos = np.asarray(context.position, dtype=float)
    k = int(context.n_waypoints)
    hover = _action_to(context, np.repeat(pos[None, :], k, axis=0))
    if flies_safely(context, hover):
        return hover
    step = max(float(getattr(context, "min_leg_m", 0.0)), 1.0)
    for d in _AXES:
        a = _action_to(context, np.repeat((pos + step * d)[None, :], k, axis=0))
        if flies_safely(context, a):
            return a
    return hover


def shield_action(context: Any, action) -> tuple[np.ndarray, bool]:
    """``(action, False)`` if ``action`` flies safely; else ``(a safe replacement, True)``:
    the action's waypoints pulled toward the UAV (each of :data:`SHRINK_FRACTIONS` of the
    way from the UAV), then :func:`safe_hover_action`."""
    if flies_safely(context, action):
        return action, False
    a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
    pos = np.asarray(context.position, dtype=float)
    wps = waypoints_flown(context, a)
    for f in SHRINK_FRACTIONS:
        b = _action_to(context, pos + f * (wps - pos))
        if flies_safely(context, b):
            return b, True
    return safe_hover_action(context), True
