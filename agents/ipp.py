"""The thesis's informative path planner (Alg. 2, 3, 5, 6; sections 5.2–5.6).

Each decision:

1. **Greedy layered search** (Alg. 5, 6) for the initial control points: for each of the
   plan's K waypoints in turn, draw ``n_rand`` candidate viewpoints on ``n_layer``
   horizontal planes (``layer_spacing_m`` apart, from the bottom of the flight band; the
   i-th draw lies on plane i mod n_layer) that the UAV can reach in a straight line from
   the previous control point, score a predicted look from each — the scenario objective's
   information given the looks already chosen (the sequential predicted update of Alg. 5) —
   and keep the best.
2. **Optimisation** of the K waypoints (metres, bounded to the flyable volume) on the
   combined objective 5.1 of the minimum-snap plan through them: the information of its
   shots at the sensor frequency, the collision penalty of its samples, its flight time.
   ``optimizer="cmaes"`` uses the ``cma`` package (seeded; the released code's step size 4 m
   and 10 offspring, 15 evaluations by default — more are allowed); ``"bo"`` uses the
   ``bayesian-optimization`` package (a scikit-learn GP with UCB), the thesis's BO variant;
   ``"none"`` keeps the greedy solution (the greedy next-best-view baseline).
3. **Until collision free** (Alg. 3): a plan whose flight (cut at the remaining budget)
   touches anything or leaves the flight band is rejected and the search repeats with new
   draws, up to ``max_retries`` times; then the best collision-free plan evaluated so far is
   flown, and failing that a straight leg to a reachable point (which is collision free by
   construction). The planner never returns a colliding plan.

The objective is the scenario's (``context.objective``) unless ``objective`` overrides some
of its fields (e.g. ``{"type": "variance"}`` for the non-adaptive planner of Fig. 6.10).
Candidates on a GP are scored with the trace-only gain (P² once per decision).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from ipp_gym.agents.safety import shield_action
from ipp_gym.agents.base import BaseAgent, straight_leg_action
from ipp_gym.objectives import Objective

__all__ = ["IPPPlanner"]


class IPPParams(BaseModel):
    """Settings of the thesis planner (defaults: the thesis and its released code)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    optimizer: Literal["cmaes", "bo", "none"] = Field("cmaes", description="path optimiser after the greedy search")
    layer_spacing_m: float = Field(6.0, gt=0, description="vertical distance between the greedy search's planes [m]")
    n_rand: int = Field(16, ge=1, le=10_000, description="candidate viewpoints per greedy step (the code's lattice "
                                                         "has 16; at most 10,000: each is scored)")
    sigma0_m: float = Field(4.0, gt=0, description="CMA-ES initial step size [m]")
    popsize: int = Field(10, ge=2, le=1000, description="CMA-ES offspring per generation (at most 1,000)")
    max_evals: int = Field(15, ge=1, le=100_000, description="objective evaluations of the optimiser per search "
                                                              "(at most 100,000: each flies the plan's model)")
    bo_init_points: int = Field(5, ge=0, description="BO: random points before the GP-guided ones")
    bo_kappa: float = Field(2.576, ge=0, description="BO: UCB exploration of the optimiser's own GP")
    max_retries: int = Field(3, ge=0, description="searches repeated while the best plan collides (Alg. 3)")
    objective: dict[str, Any] | None = Field(
        None, description="fields of the scenario's objective to override, e.g. {type: variance}")

    @field_validator("objective")
    @classmethod
    def _objective_fields(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        if v:
            try:
                Objective.model_validate(v)  # the fields and values the scenario's objective takes
            except ValidationError as exc:
                raise ValueError("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())) from None
        return v


class IPPPlanner(BaseAgent):
    """The adaptive informative path planner: greedy layered search, then CMA-ES or BO."""

    name = "ipp"
    Params = IPPParams

    def __init__(self, params: IPPParams | None = None) -> None:
        super().__init__()
        self.params = params or IPPParams()
        if self.params.optimizer == "bo":
            self.name = "ipp_bo"
        elif self.params.optimizer == "none":
            self.name = "greedy"
        self.last_plan_info: dict = {}

    # ------------------------------------------------------------------ agent API
    def reset(self, context: Any, seed: int | None = None) -> None:
        super().reset(context, seed)
        self._objective_cache = None

    def objective_for(self, context) -> Objective:
        """The scenario's objective with ``params.objective`` laid over it (validated as
        the scenario's own objective section is; a given ``height_weight`` replaces the
        scenario's whole)."""
        obj = context.objective
        over = self.params.objective
        if over:
            obj = Objective.model_validate({**obj.model_dump(), **over})
        return obj

    def act(self, observation: Any, context) -> np.ndarray:
        if context is None:
            raise ValueError("the IPP planner needs the env's planning context (env.unwrapped.planning_context())")
        waypoints, info = self.plan(context)
        action = context.mapping.to_action(waypoints)
        # the plan was checked in metres; the env flies the float32 action's waypoints (a leg
        # under its min_leg_m stretched): should those touch, the shield's nearest safe leg
        action, info["shielded"] = shield_action(context, action)
        self.last_plan_info = info
        return action

    # ------------------------------------------------------------------ planning
    def plan(self, context) -> tuple[np.ndarray, dict]:
        """Waypoints (K, 3) in metres for the next plan, and what the search did."""
        objective = self.objective_for(context)
        scorer = _Scorer(context, objective)
        info = {"searches": 0, "evaluations": 0, "fallback": None}
        for _attempt in range(self.params.max_retries + 1):
            info["searches"] += 1
            initial = self.greedy(context, scorer)
            if self.params.optimizer == "cmaes":
                best = self._cmaes(context, scorer, initial)
            elif self.params.optimizer == "bo":
                best = self._bo(context, scorer, initial)
            else:
                best = initial
            if scorer.collision_free(best):
                info["evaluations"] = scorer.evaluations
                info["value"] = scorer.value(best)
                return best, info
        info["evaluations"] = scorer.evaluations
        safe = scorer.best_collision_free()
        if safe is not None:
            info["fallback"] = "best collision-free candidate"
            return safe, info
        info["fallback"] = "straight leg"
        for _ in range(16):
            target = _reachable_point(context, self.rng)
            wps = context.mapping.to_waypoints(straight_leg_action(context, target))
            if scorer.collision_free(wps):
                return wps, info
        info["fallback"] = "hover"
        return context.mapping.to_waypoints(straight_leg_action(context, context.position)), info

    def greedy(self, context, scorer: "_Scorer") -> np.ndarray:
        """Alg. 5/6: K next-best viewpoints, each given the looks chosen before it."""
        low, high = context.mapping.low, context.mapping.high
        planes = np.arange(low[2], high[2] + 1e-9, self.params.layer_spacing_m)
        chosen: list[np.ndarray] = []
        shots: list = []
        current = np.asarray(context.position, dtype=float)
        base = scorer.information(shots)
        for _ in range(context.n_waypoints):
            cand = _draw_visible(context, current, planes, self.params.n_rand, self.rng)
            if len(cand) == 0:
                chosen.append(current.copy())
                continue
            best_val, best_p, best_shot = -np.inf, None, None
            for p in cand:
                shot = context.sensor.shot(p, context.grid, context.world, context.obstacle_mask)
                val = scorer.information(shots + [shot]) - base
                if val > best_val:
                    best_val, best_p, best_shot = val, p, shot
            chosen.append(best_p)
            shots.append(best_shot)
            base += best_val
            current = best_p
        return np.array(chosen)

    def _cmaes(self, context, scorer: "_Scorer", x0: np.ndarray) -> np.ndarray:
        import cma

        low = np.tile(context.mapping.low, context.n_waypoints)
        high = np.tile(context.mapping.high, context.n_waypoints)
        start = np.clip(x0.reshape(-1), low, high)
        seed = int(self.rng.integers(1, 2**31 - 1))
        opts = {"bounds": [low.tolist(), high.tolist()], "popsize": self.params.popsize,
                "maxfevals": self.params.max_evals, "seed": seed, "verbose": -9, "verb_log": 0,
                "verb_disp": 0}
        best_x, best_f = start, -scorer.value(start.reshape(-1, 3))
        es = cma.CMAEvolutionStrategy(start, self.params.sigma0_m, opts)
        while not es.stop():
            xs = es.ask()
            fs = [-scorer.value(np.asarray(x).reshape(-1, 3)) for x in xs]
            es.tell(xs, fs)
            k = int(np.argmin(fs))
            if fs[k] < best_f:
                best_f, best_x = fs[k], np.asarray(xs[k])
        return best_x.reshape(-1, 3)

    def _bo(self, context, scorer: "_Scorer", x0: np.ndarray) -> np.ndarray:
        import warnings

        from bayes_opt import BayesianOptimization
        from bayes_opt.acquisition import UpperConfidenceBound

        k = context.n_waypoints
        low = np.tile(context.mapping.low, k)
        high = np.tile(context.mapping.high, k)
        names = [f"x{i:02d}" for i in range(3 * k)]
        seed = int(self.rng.integers(1, 2**31 - 1))
        bo = BayesianOptimization(
            f=None, pbounds={n: (float(lo), float(hi)) for n, lo, hi in zip(names, low, high)},
            acquisition_function=UpperConfidenceBound(kappa=self.params.bo_kappa),
            random_state=seed, verbose=0, allow_duplicate_points=True,
        )

        def evaluate(x: np.ndarray) -> float:
            v = scorer.value(x.reshape(-1, 3))
            bo.register(params=dict(zip(names, x.tolist())), target=float(v))
            return v

        start = np.clip(x0.reshape(-1), low, high)
        best_x, best_v = start, evaluate(start)
        rng = np.random.default_rng(seed)
        budget = self.params.max_evals - 1
        for i in range(budget):
            if i < self.params.bo_init_points:
                x = low + rng.random(low.size) * (high - low)
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # sklearn's convergence chatter on tiny data
                    s = bo.suggest()
                x = np.array([s[n] for n in names])
            v = evaluate(x)
            if v > best_v:
                best_v, best_x = v, x
        return best_x.reshape(-1, 3)


class _Scorer:
    """Scores plans (5.1) on one planning context and remembers what it saw."""

    def __init__(self, context, objective: Objective) -> None:
        self.ctx = context
        self.obj = objective
        self.belief = context.belief
        self.evaluations = 0
        self._safe: list[tuple[float, np.ndarray]] = []

    def information(self, shots) -> float:
        return self.obj.information(self.belief, shots)

    def value(self, waypoints: np.ndarray) -> float:
        """The combined objective 5.1 of the plan through ``waypoints``: the context's flight
        (:meth:`~ipp_gym.envs.search.PlanningContext.flight`) cut at the budget but flown on
        through a contact (``stop_at_contact=False``: the whole plan's shots, time and
        clearance, band exits included), scored by the objective without a contact override."""
        self.evaluations += 1
        flight = self.ctx.flight(waypoints, stop_at_contact=False, band_clearance=True)
        terms = self.obj.score(self.belief, flight.shots, flight.clearance, self.ctx.world.uav_radius_m, flight.t_flown,
                               contact=flight.contact)
        v = terms["total"]
        if terms["collision"] == 0.0 and flight.t_contact is None:
            self._safe.append((v, np.array(waypoints, dtype=float)))
        return v

    def collision_free(self, waypoints: np.ndarray) -> bool:
        """Whether the env's flight through ``waypoints`` (cut at the budget) touches nothing."""
        return not self.ctx.flight(waypoints).terminated

    def best_collision_free(self) -> np.ndarray | None:
        if not self._safe:
            return None
        return max(self._safe, key=lambda t: t[0])[1]


def _draw_visible(context, current: np.ndarray, planes: np.ndarray, n: int, rng: np.random.Generator,
                  max_batches: int = 8) -> np.ndarray:
    """Up to ``n`` random points on the planes (the i-th on plane i mod len(planes)) that the
    UAV can fly to in a straight line from ``current``."""
    low, high = context.mapping.low, context.mapping.high
    out: list[np.ndarray] = []
    i = 0
    for _ in range(max_batches):
        m = 4 * n
        xy = low[:2] + rng.random((m, 2)) * (high[:2] - low[:2])
        z = planes[(i + np.arange(m)) % len(planes)]
        pts = np.column_stack([xy, z])
        ok = context.world.points_visible_from(current, pts)
        for p in pts[ok]:
            out.append(p)
            if len(out) == n:
                return np.array(out)
        i += m
    return np.array(out).reshape(-1, 3)


def _reachable_point(context, rng: np.random.Generator) -> np.ndarray:
    """A random point reachable in a straight line, or the current position."""
    low, high = context.mapping.low, context.mapping.high
    here = np.asarray(context.position, dtype=float)
    for scale in (1.0, 0.3, 0.1):
        lo = np.maximum(low, here - scale * (high - low))
        hi = np.minimum(high, here + scale * (high - low))
        pts = lo + rng.random((256, 3)) * (hi - lo)
        ok = context.world.points_visible_from(here, pts)
        if ok.any():
            return pts[np.flatnonzero(ok)[0]]
    return here
