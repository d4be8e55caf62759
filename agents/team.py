"""Teams of UAVs for the multi-UAV env: one single-UAV agent per UAV, sequential allocation.

``TeamAgent(spec, n_uavs, **params)`` keeps one agent of ``spec`` per UAV. Each decision
the UAVs plan in turn: UAV k sees the shared belief *after the predicted measurements* of
UAVs 0..k-1's chosen plans (covariance-only for a GP, most-probable readings for an OG)
and a :class:`~ipp_gym.envs.multi.TeamPlanningContext` that counts their planned flights,
and the current positions of the UAVs that plan after it, as things to keep twice the UAV
radius from. So the single-UAV planners — the IPP planner, random sampling, coverage —
fly as a team unchanged. Coverage divides the field into ``n_uavs`` strips along x, one
per UAV.

The team agent's interface mirrors the single one: ``reset(env, seed)`` and
``act(observations, env) -> {agent: action}`` where ``env`` is the multi-UAV env (only its
``planning_context(agent, ...)`` and ``agents`` are read).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ipp_gym.agents.registry import make_agent
from ipp_gym.agents.rollout import EpisodeFailed, curve_row, metric_keys, timed

__all__ = ["TeamAgent", "plan_in_turn", "run_team_episode"]


class TeamAgent:
    """``n_uavs`` agents of one kind with sequential allocation (see the module docstring)."""

    def __init__(self, spec: str, n_uavs: int, name: str | None = None, **params: Any) -> None:
        self.spec = spec
        self.n_uavs = int(n_uavs)
        self.params = params
        self.name = name or f"{spec}_x{n_uavs}"
        self.members: dict[str, Any] = {}

    def reset(self, env, seed: int | None = None) -> None:
        agents = list(env.possible_agents)
        base = 0 if seed is None else int(seed)
        self.members = {}
        grid = env.instance.grid
        for i, a in enumerate(agents):
            params = dict(self.params)
            if self.spec == "coverage" and "region_x_m" not in params:
                edges = np.linspace(grid.x_min, grid.x_max, len(agents) + 1)
                params["region_x_m"] = (float(edges[i]), float(edges[i + 1]))
            agent = make_agent(self.spec, **params)
            agent.reset(env.planning_context(a), base * 1000 + i)
            self.members[a] = agent

    def act(self, observations: dict, env) -> dict:
        live = [a for a in env.agents if a in observations]
        return plan_in_turn(env, live, lambda a, ctx: self.members[a].act(observations[a], ctx))


def plan_in_turn(env, agents: list, choose, predict_looks: bool = True, copy_belief: bool = True) -> dict:
    """Sequential allocation: ``choose(agent, context) -> action`` for each of ``agents`` in
    turn, each context keeping twice the radius from the earlier UAVs' chosen flights (the
    context's ``flight`` cut at the budget, not at a contact; hovering after) and the later UAVs' current positions; with
    ``predict_looks`` its belief is the shared belief after the earlier UAVs' predicted looks
    (``copy_belief=False``: the env's own belief, for callers that never read or change it)."""
    planned, shots, actions = [], [], {}
    for k, a in enumerate(agents):
        later = tuple(env.position(b) for b in agents[k + 1:])
        ctx = env.planning_context(a, teammates=tuple(planned), teammate_positions=later, copy_belief=copy_belief)
        if predict_looks and shots:
            object.__setattr__(ctx, "belief", ctx.belief.predicted(shots))
        action = choose(a, ctx)
        flight = ctx.flight(ctx.mapping.to_waypoints(action), stop_at_contact=False)
        planned.append(flight.flown)
        if predict_looks:
            shots.extend(flight.shots)
        actions[a] = action
    return actions


def run_team_episode(env, team: TeamAgent, seed: int, max_steps: int = 10_000) -> dict:
    """One multi-UAV episode, recorded as :func:`ipp_gym.agents.rollout.run_episode` records one UAV's.

    Returns:
        ``curve`` (rows against the shared flight time ``t_s``: the team's map metrics of
        :func:`ipp_gym.agents.rollout.metric_keys`, ``collisions`` summed over the UAVs, ``reward``
        summed over them, ``plan_s`` the team's wall time for the decision), ``paths``
        (agent -> (N, 3)), ``min_separation_m`` (the closest approach of any two UAVs over
        the flight, from the env's ``info["min_separation_m"]``, sampled every 0.05 s; inf for one UAV),
        ``collided``, ``terminated`` (a UAV touched something), ``truncated``, ``steps``,
        ``return`` (summed over UAVs), ``plan_s_total``, ``clipped_actions`` (UAV actions
        outside their action space, which the env clips).

    Raises:
        EpisodeFailed: the team or the env raised; it carries the curve so far and the step.
    """
    obs, infos = env.reset(seed=seed)
    team.reset(env, seed)
    keys = metric_keys()
    coll = {a: 0 for a in infos}
    base = getattr(env, "unwrapped", env)
    traced = all("path" in i for i in infos.values())
    seen = {a: len(base.path(a)) for a in infos} if not traced else {}
    paths = {a: [np.asarray(infos[a]["path"] if traced else base.path(a), dtype=float).reshape(-1, 3)] for a in infos}
    top = max(float(p[0][:, 2].max()) for p in paths.values())
    curve = [curve_row(next(iter(infos.values())), keys=keys, max_height_m=top)]
    min_sep = np.inf
    collided = False
    steps = 0
    total = 0.0
    plan_total = 0.0
    truncated = False
    clipped = 0
    while env.agents and steps < max_steps:
        try:
            actions, plan_s = timed(team.act, obs, env)
            plan_total += plan_s
            obs, rewards, terms, truncs, infos = env.step(actions)
        except Exception as exc:
            raise EpisodeFailed(f"{type(exc).__name__}: {exc}", steps,
                                {"curve": curve, "steps": steps, "clipped_actions": clipped}) from exc
        steps += 1
        clipped += sum(bool(i.get("action_clipped", False)) for i in infos.values())  # the env clipped them
        collided |= any(terms.values())
        truncated = any(truncs.values())
        for a in infos:
            if traced:
                flown = np.asarray(infos[a]["path"], dtype=float).reshape(-1, 3)
            else:
                full = base.path(a)
                flown, seen[a] = full[max(seen[a] - 1, 0):], len(full)
            top = max(top, float(flown[:, 2].max()))
            paths[a].append(flown[1:])
        min_sep = min([min_sep] + [float(infos[a].get("min_separation_m", np.inf)) for a in infos])
        r = float(sum(rewards.values()))
        total += r
        row = curve_row(next(iter(infos.values())), r, plan_s, keys, max_height_m=top)
        for a in infos:  # a terminated UAV's count stays in ``coll`` after it leaves
            coll[a] = int(infos[a]["collisions"])
        row["collisions"] = sum(coll.values())
        curve.append(row)
    return {"curve": curve, "paths": {a: np.concatenate(p) for a, p in paths.items()}, "collided": collided,
            "min_separation_m": min_sep, "terminated": collided, "truncated": truncated and not collided,
            "steps": steps, "return": total, "plan_s_total": plan_total, "clipped_actions": clipped}
