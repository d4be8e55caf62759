"""A complete third-party planner for ipp-gym, in one file: "best of N straight legs".

Each decision it draws N random points the UAV can reach in a straight line, scores the
plan to each with the scenario's own objective (exactly what the env would fly and
measure), and flies the best. Use it without touching ipp-gym:

    from ipp_gym.agents.registry import make_agent
    agent = make_agent("best_of_n:BestOfN", n_candidates=32)      # by import path, or
    # declare it in your package's pyproject.toml and use make_agent("best_of_n"):
    # [project.entry-points."ipp_gym.agents"]
    # best_of_n = "best_of_n:BestOfN"
"""

import numpy as np

from ipp_gym.agents.base import straight_leg_action


class BestOfN:
    def __init__(self, n_candidates: int = 32):
        if n_candidates < 1:
            raise ValueError(f"n_candidates must be >= 1, got {n_candidates}")
        self.name = f"best_of_{n_candidates}"
        self.n = n_candidates
        self.rng = np.random.default_rng()

    def reset(self, context, seed=None):
        self.rng = np.random.default_rng(seed)  # every draw from this seeded generator

    def act(self, observation, context):
        low, high = context.mapping.low, context.mapping.high
        here = context.position
        points = low + self.rng.random((4 * self.n, 3)) * (high - low)
        points = points[context.world.points_visible_from(here, points)][: self.n]
        if len(points) == 0:  # boxed in: hover in place
            return straight_leg_action(context, here)
        best, best_value = None, -np.inf
        for p in points:
            action = straight_leg_action(context, p)
            plan = context.plan(context.mapping.to_waypoints(action))
            info = context.objective.information(context.belief, context.shots(plan))
            value = info / max(plan.duration, 1.0)  # information per second, as 5.1
            if value > best_value:
                best, best_value = action, value
        return best
