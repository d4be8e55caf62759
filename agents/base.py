"""The one interface for everything that flies.

An agent is anything with a ``name``, ``reset(context, seed)`` and
``act(observation, context) -> action``. Model-based planners read the
:class:`~ipp_gym.envs.PlanningContext` (world, sensor model, a belief copy, the UAV state,
budget and objective); model-free agents (an SB3 policy) ignore it. The action is the
env's: normalised waypoints in ``[-1, 1]^(3·n_waypoints)`` (``context.mapping`` converts
to and from metres).

Agents never import Gymnasium and never touch the env: they see what it hands them.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Agent", "BaseAgent", "straight_leg_action"]


@runtime_checkable
class Agent(Protocol):
    """What the harness calls. Implement these three and an agent fits everywhere."""

    name: str

    def reset(self, context: Any, seed: int | None = None) -> None:
        """Start an episode. ``context`` is the env's planning context (may be None for
        model-free agents); ``seed`` seeds every random draw the agent makes."""

    def act(self, observation: Any, context: Any) -> np.ndarray:
        """The next action (normalised waypoints) for ``observation``."""


class BaseAgent:
    """A convenient base: keeps a seeded generator in ``self.rng`` and a ``name``.

    ``finished`` (optional on any agent, False here): True once the agent has ended its
    mission — it has landed. The rollout then stops the episode before the budget is spent:
    a landed UAV takes no more pictures (the released code's landing stops the map updates,
    tmplanner_continuous/src/node/tmplanner_node.cpp ``landCallback``), and the curve's last
    value holds to the end of the budget in every report statistic.
    """

    name = "agent"
    finished = False

    def __init__(self, name: str | None = None) -> None:
        if name is not None:
            self.name = name
        self.rng = np.random.default_rng()

    def reset(self, context: Any, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, observation: Any, context: Any) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


def straight_leg_action(context, target: np.ndarray) -> np.ndarray:
    """An action that flies straight from the current position to ``target`` (metres).

    The waypoints are spread evenly along the segment, so the minimum-snap path through
    them (starting and ending at rest) stays on the straight line: a leg checked with
    ``world.points_visible_from`` is then collision free as flown.
    """
    start = np.asarray(context.position, dtype=float)
    target = np.asarray(target, dtype=float).reshape(3)
    k = context.n_waypoints
    fractions = np.arange(1, k + 1) / k
    wps = start + fractions[:, None] * (target - start)
    return context.mapping.to_action(wps)
