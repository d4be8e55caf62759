"""Greedy next-best-view: the thesis planner's layered search alone (Alg. 5, 6), no optimiser."""

from __future__ import annotations

from ipp_gym.agents.ipp import IPPParams, IPPPlanner

__all__ = ["GreedyNBV"]


class GreedyNBV(IPPPlanner):
    """The greedy layered search's control points flown as they are (still made collision
    free by Alg. 3's retries and fallbacks)."""

    name = "greedy"
    Params = IPPParams

    def __init__(self, params: IPPParams | None = None) -> None:
        p = params or IPPParams()
        super().__init__(p.model_copy(update={"optimizer": "none"}))
        self.name = "greedy"
