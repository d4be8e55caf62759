"""Variance frontier: each decision, fly a straight leg to the reachable point above the
belief's most uncertain cells, at a fixed altitude.

It shows the parts of the agent interface a packaged planner uses: a ``Params`` model (the
harness validates ``params`` with it and builds ``VarFrontier(Params(**params))``), a
``check_scenario`` hook (a parameter that cannot hold in a scenario is an error before any
trial runs), seeded randomness from ``reset``, and actions from ``context.mapping``.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ipp_gym.agents.base import straight_leg_action


class VarFrontier:
    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        altitude_m: float = Field(8.0, gt=0, description="[m] the height every leg flies at")
        candidates: int = Field(64, ge=1, le=4096, description="reachable points scored per decision")
        radius_m: float = Field(3.0, gt=0, description="[m] the uncertainty is summed within this of a point")

    name = "varfrontier"

    @classmethod
    def check_scenario(cls, params: "VarFrontier.Params", scenario) -> list[tuple[str, str]]:
        lo, hi = scenario.flight.min_height_m, scenario.flight.max_height_m
        if not lo <= params.altitude_m <= hi:
            return [("altitude_m", f"{params.altitude_m:g} m is outside the flight band [{lo:g}, {hi:g}] m")]
        return []

    def __init__(self, params: Params | None = None) -> None:
        self.params = params if params is not None else self.Params()
        self.rng = np.random.default_rng()

    def reset(self, context, seed=None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, observation, context):
        low, high = context.mapping.low, context.mapping.high
        n = self.params.candidates
        points = low + self.rng.random((n, 3)) * (high - low)
        points[:, 2] = np.clip(self.params.altitude_m, low[2], high[2])
        here = context.position
        points = points[context.world.points_visible_from(here, points)]
        if len(points) == 0:  # boxed in: hover where it is
            return straight_leg_action(context, here)
        centres = context.grid.centers  # (n, 2) cell centres [m]
        unc = np.asarray(context.belief.uncertainty, dtype=float)
        d = np.linalg.norm(points[:, None, :2] - centres[None, :, :], axis=2)
        score = (unc[None, :] * (d <= self.params.radius_m)).sum(axis=1)
        return straight_leg_action(context, points[int(np.argmax(score))])
