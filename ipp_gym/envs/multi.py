"""MultiSearchEnv: N UAVs searching one field with one shared belief (PettingZoo ParallelEnv).

Built natively on the same pieces as :class:`~ipp_gym.envs.search.SearchEnv` (the scenario
source, the flight model :mod:`ipp_gym.flight` — here :func:`~ipp_gym.flight.fly_team` —,
the sensor, belief map and :meth:`~ipp_gym.objectives.Objective.score`), not wrapped
around it. With ``n_uavs=1`` it flies exactly SearchEnv's episode for the same seed and
actions (a test proves it).

Time: synchronised segments. Every step each live UAV gets a plan (its action, as in
SearchEnv); all start together and the step lasts until the longest plan is flown (cut at
the budget). A UAV whose plan is shorter hovers at its end point, at rest, until the step
ends — and its camera keeps shooting at the sensor frequency while it hovers. The budget is
per UAV, and since time is shared every UAV's clock advances by the step's duration.

Contacts: each UAV's path (plan, then hover) is checked every 0.05 s against obstacles,
ground, walls and the flight band, and every pair of UAVs against each other: closer than
twice the UAV radius is a collision for both. At the first contact of any kind, every UAV
stops there (the step ends early). With ``contact="terminate"`` (the class default, the
thesis's rule) the UAVs involved are terminated with the collision penalty, the others fly
on from where they are (their next plan starts from their state then, which need not be at
rest); ``team_end="together"`` ends everyone's episode at any UAV's contact instead. With
``contact="stop"`` (the default of :mod:`ipp_gym.multi_search_v0`, for MARL libraries) no
one is terminated: the whole team stops at rest, hovers ``contact_hover_s`` with cameras
on, and flies on; the UAVs involved take ``contact_penalty`` (``reward="normalised"``) or
the collision penalty. Every UAV then lives until the budget (or ``max_cycles``) ends the
episode for all at once, as SuperSuit's vector envs need.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from ipp_gym.config import ScenarioConfig
from ipp_gym.envs.common import (
    EnvOptions,
    Rendering,
    ScenarioSource,
    flat_observation,
    belief_image,
    fuse_team_shots,
    normalise_pose,
    validate_action,
)
from ipp_gym.envs.fusion import read_shot, timed
from ipp_gym.envs.search import PlanningContext, WaypointMapping
from ipp_gym.maps import advance_to
from ipp_gym.flight import Teammates, fly_team
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance
from ipp_gym.trajectory import State, measurement_times

try:  # PettingZoo is the `multi` extra
    from pettingzoo import ParallelEnv
except ImportError:  # pragma: no cover
    ParallelEnv = object  # type: ignore[misc,assignment]

__all__ = ["MultiSearchEnv", "TeamPlanningContext", "starts_for"]


def starts_for(inst: Instance, n: int, spacing: float) -> np.ndarray:
    """Start positions: the scenario's start for UAV 0, the others ``spacing`` apart along y
    (alternating sides), each clear of obstacles by the UAV radius and inside the field.
    Where obstacles or the field's edge leave too few such places on that line (a random
    world can), the rest go on rings around the start, ``spacing``, 2 ``spacing``, ... away
    at every 30 degrees, each at least ``spacing`` from every other start; a world whose
    line has room is unchanged by this."""
    start = np.asarray(inst.start_m, dtype=float)
    world = inst.world
    line = [k * sign * spacing for k in range(1, 2 * n + 1) for sign in (1, -1)]  # ±spacing, ±2 spacing, ...
    angles = np.deg2rad(np.arange(0, 360, 30))
    # (position, how far it must be from every start placed so far): the line, then the rings
    candidates = [(start + np.array([0.0, off, 0.0]), 2 * world.uav_radius_m + 0.5) for off in line] + \
        [(start + ring * spacing * np.array([np.cos(a), np.sin(a), 0.0]), spacing)
         for ring in range(1, 4 * n + 1) for a in angles]
    out = [start]
    for p, apart in candidates:
        if len(out) == n:
            break
        if world.signed_distance(p[None])[0] >= world.uav_radius_m + 0.1 and \
                all(np.linalg.norm(p - q) >= apart for q in out):
            out.append(p)
    if len(out) < n:
        raise ValueError(f"cannot place {n} UAV starts {spacing} m apart around {start.tolist()} in scenario "
                         f"{inst.config.name!r}; lower n_uavs or start_spacing_m")
    return np.array(out)


@dataclass(frozen=True)
class TeamPlanningContext(PlanningContext):
    """A UAV's planning context that also keeps clear of its teammates' planned flights.

    ``teammates`` are the trajectories the other UAVs will fly this step (each hovers at its
    end point afterwards, as the env flies it); ``teammate_positions`` fixed positions. They
    are the context's :attr:`other_bodies`, so ``flight``, ``clearance`` and
    ``first_contact`` count a teammate closer than twice the UAV radius as contact (checked
    until the longest teammate flight ends) and the single-UAV planners avoid them unchanged
    (sequential allocation: UAV k plans around UAVs 0..k-1).
    """

    teammates: tuple = field(default=())
    teammate_positions: tuple = field(default=())

    @property
    def other_bodies(self) -> Teammates:
        """The teammates' planned flights and positions (:class:`ipp_gym.flight.Teammates`)."""
        return Teammates(tuple(self.teammates), tuple(self.teammate_positions), self.world.uav_radius_m)


class MultiSearchEnv(Rendering, ParallelEnv):
    """N UAVs, one shared belief (see the module docstring for time and contacts).

    Version history:
        v0: first release.

    Args:
        scenario: name, YAML path or config (default ``people_one_side``).
        n_uavs: number of UAVs (default 2).
        n_waypoints: waypoints per action, as in SearchEnv.
        overrides: nested dict merged onto the scenario.
        start_spacing_m: distance between the UAVs' starts along y [m].
        max_cycles: optional step limit (every live UAV truncated after that many steps).
        render_mode: ``"human"`` (a matplotlib window), ``"rgb_array"`` or None.
        contact, contact_hover_s, contact_penalty, reward, observation, trace_info,
            blas_threads, gp_dtype: as :class:`~ipp_gym.envs.search.SearchEnv` (``observation="box"``: the belief
            image / 255 flattened, then pose, teammates and budget, one float32 vector).
        team_end: ``"each"`` (a UAV's contact ends its own episode; default) or
            ``"together"`` (any contact ends everyone's, the others terminated without a
            penalty); with ``contact="stop"`` no one ever ends alone either way.

    Agents ``uav_0 .. uav_{N-1}``. Per-agent spaces:
        action — ``Box(-1, 1, (3·n_waypoints,))``, SearchEnv's waypoint mapping.
        observation — ``Dict``: ``belief`` (the shared belief, uint8 (ny, nx, 3) as in
        SearchEnv), ``pose`` (own, normalised), ``teammates`` (``Box(-1, 1, (N-1, 3))``: the
        others' normalised positions in agent order, a terminated UAV's last position),
        ``budget`` (remaining fraction).

    Reward per UAV: 5.1 for its own shots, on the shared belief before the step (the
    information of UAVs' overlapping looks is counted for each; ``info[agent]
    ["reward_terms"]``), its own collision penalty, the step's flight time. With
    ``reward="normalised"``: the realised drop of the shared belief's total uncertainty over
    its own shots (fused in time order, so a look another UAV already took is worth less),
    over the prior's, minus ``contact_penalty`` if it touched something.
    Terminated: that UAV touched something or a teammate (``contact="terminate"``).
    Truncated: the budget is spent (for every UAV at once). ``infos[agent]`` carries the
    team's map metrics too, ``is_success`` (every target found), ``position``, ``contact``,
    and ``min_separation_m``: the closest any two live UAVs came during the step (every
    0.05 s); ``path``/``shot_poses`` with ``trace_info``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "name": "multi_search_v0", "is_parallelizable": True,
                "render_fps": 4}

    def __init__(self, scenario: str | ScenarioConfig = "people_one_side", n_uavs: int = 2, n_waypoints: int = 2,
                 overrides: dict | None = None, start_spacing_m: float = 3.0, max_cycles: int | None = None,
                 render_mode: str | None = None, *, contact: str = "terminate", contact_hover_s: float = 1.0,
                 contact_penalty: float = 0.05, reward: str = "thesis", observation: str = "dict",
                 trace_info: bool = False, team_end: str = "each", blas_threads: int | None = None,
                 gp_dtype: str | None = None, scenario_pin: dict | None = None) -> None:
        if int(n_uavs) != n_uavs or n_uavs < 1:
            raise ValueError(f"n_uavs must be a positive integer, got {n_uavs!r}")
        if int(n_waypoints) != n_waypoints or n_waypoints < 1:
            raise ValueError(f"n_waypoints must be a positive integer, got {n_waypoints!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if max_cycles is not None and (int(max_cycles) != max_cycles or max_cycles < 1):
            raise ValueError(f"max_cycles must be a positive integer or None, got {max_cycles!r}")
        self.options = EnvOptions(contact=contact, contact_hover_s=contact_hover_s, contact_penalty=contact_penalty,
                                  reward=reward, observation=observation, trace_info=trace_info,
                                  blas_threads=blas_threads, gp_dtype=gp_dtype, scenario_pin=scenario_pin)
        if self.options.reward not in ("thesis", "normalised"):
            # the team's per-UAV credit of found people and false alarms is not defined yet
            raise ValueError(f"MultiSearchEnv takes reward 'thesis' or 'normalised', got {reward!r} "
                             "(the search reward is SearchEnv's for now)")
        self.options.apply_blas_threads()
        if team_end not in ("each", "together"):
            raise ValueError(f"team_end must be 'each' or 'together', got {team_end!r}")
        self.team_end = team_end
        self._viewer = None
        self.max_cycles = None if max_cycles is None else int(max_cycles)
        self.n_uavs = int(n_uavs)
        self.n_waypoints = int(n_waypoints)
        self.start_spacing_m = float(start_spacing_m)
        self.render_mode = render_mode
        self.possible_agents = [f"uav_{i}" for i in range(self.n_uavs)]
        self.agents: list[str] = []
        self._scenarios = ScenarioSource(scenario, overrides, self.options.fixed_overrides)
        self._instance = self._scenarios.instance(self._scenarios.base, None)
        starts_for(self._instance, self.n_uavs, self.start_spacing_m)  # fail early if they don't fit
        self._mapping = WaypointMapping.for_world(self._instance.world)
        self._objective = Objective.from_config(self._instance.config.objective)
        self._np_random, _ = seeding.np_random(None)
        self._belief = None
        self._known = None
        ny, nx = self._instance.grid.shape
        self._dict_space = spaces.Dict({
            "belief": spaces.Box(0, 255, shape=(ny, nx, 3), dtype=np.uint8),
            "pose": spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
            "teammates": spaces.Box(-1.0, 1.0, shape=(self.n_uavs - 1, 3), dtype=np.float32),
            "budget": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
        })
        self._obs_space = (spaces.Box(-1.0, 1.0, shape=(ny * nx * 3 + 3 * self.n_uavs + 1,), dtype=np.float32)
                           if self.options.observation == "box" else self._dict_space)
        self._act_spaces = {a: spaces.Box(-1.0, 1.0, shape=(3 * self.n_waypoints,), dtype=np.float32)
                            for a in self.possible_agents}
        for i, sp in enumerate(self._act_spaces.values()):
            sp.seed(i)  # sampling random actions is reproducible too
        self._act_space = self._act_spaces[self.possible_agents[0]]

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str):
        return self._obs_space

    def action_space(self, agent: str):
        return self._act_spaces[agent]

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict | None = None):
        self.options.apply_blas_threads()
        return self._reset(seed=seed, options=options)

    def _reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self._belief is None:
            self._np_random, _ = seeding.np_random(seed)
        # the same draws as SearchEnv.reset: the instance (random worlds) comes first
        cfg = self._scenarios.episode_config(options)
        inst = self._scenarios.instance(cfg, self._np_random)
        if inst.grid.shape != self._instance.grid.shape:
            raise ValueError("reset options may not change the grid's shape (the observation space is fixed)")
        self._instance = inst
        self._mapping = WaypointMapping.for_world(inst.world)
        self._objective = Objective.from_config(inst.config.objective)
        b = inst.world.bounds
        self._pose_lo = np.array([b.x_min, b.y_min, inst.world.min_height_m])
        self._pose_hi = np.array([b.x_max, b.y_max, inst.world.max_height_m])
        self._belief = inst.new_belief()
        self._unc_scale = self._belief.uncertainty_scale
        starts = starts_for(inst, self.n_uavs, self.start_spacing_m)
        self.agents = list(self.possible_agents)
        self._states = {a: State(position=starts[i].copy()) for i, a in enumerate(self.possible_agents)}
        self._phase = {a: 0.0 for a in self.possible_agents}
        self._collisions = {a: 0 for a in self.possible_agents}
        self._elapsed = 0.0
        self._found: set[int] = set()  # the walking people the team has located so far (Instance.metrics)
        self._cycles = 0
        self._paths = {a: [starts[i].copy()] for i, a in enumerate(self.possible_agents)}
        self._shot_poses: dict[str, list] = {a: [] for a in self.possible_agents}
        self._prior_uncertainty = max(float(self._belief.total_uncertainty()), 1e-300)
        self._start_known_map(inst, starts)
        advance_to(self._belief, self._elapsed)  # a map that forgets is brought to the decision's time
        self._metrics = inst.metrics(self._belief, self._elapsed, self._found)
        sep = _start_separation(starts)
        infos = {a: {**self._agent_info(a, starts[i][None, :].copy(), np.zeros((0, 3))), "action_clipped": False,
                     "waypoints": np.repeat(starts[i][None, :], self.n_waypoints, axis=0), "contact": False,
                     "min_separation_m": sep,
                     "reward_terms": self.options.zero_terms()}
                 for i, a in enumerate(self.possible_agents)}
        self._render_human()
        return {a: self._observe(a) for a in self.agents}, infos

    def _agent_info(self, agent: str, path: np.ndarray, shot_poses: np.ndarray) -> dict:
        """The info every reset and step gives ``agent`` (fixed shapes; the variable-length
        path and shots with ``trace_info``)."""
        inst = self._instance
        m = self._metrics
        info = {**m, "collisions": self._collisions[agent], "elapsed_s": float(self._elapsed),
                "remaining_s": float(max(inst.budget_s - self._elapsed, 0.0)),
                "position": np.asarray(self._states[agent].position, dtype=float).copy(),
                "is_success": bool(m["targets_found"] >= m["targets_total"] > 0)}
        if self.options.trace_info:
            info["path"] = np.asarray(path, dtype=float).reshape(-1, 3)
            info["shot_poses"] = np.asarray(shot_poses, dtype=float).reshape(-1, 3)
        return info

    def _validate(self, agent: str, action) -> tuple[np.ndarray, bool]:
        return validate_action(action, self._act_space.shape, who=f"action of {agent}")

    def step(self, actions: dict):
        return self._step(actions)

    def _step(self, actions: dict):
        if self._belief is None or not self.agents:
            raise RuntimeError("call reset() before step() (or the episode has ended)")
        missing = [a for a in self.agents if a not in actions]
        extra = [a for a in actions if a not in self.agents]
        if missing or extra:
            raise ValueError(f"actions must be given for exactly the live agents {self.agents}; "
                             f"missing {missing}, unknown or done {extra}")
        checked = {a: self._validate(a, actions[a]) for a in self.agents}
        inst = self._instance
        live = list(self.agents)
        waypoints = {a: self._mapping.to_waypoints(checked[a][0]) for a in live}
        team = fly_team([self._states[a] for a in live], [waypoints[a] for a in live],
                        remaining_s=inst.budget_s - self._elapsed, world=inst.world, sensor=inst.sensor,
                        grid=inst.grid, obstacle_mask=inst.obstacle_mask, phases=[self._phase[a] for a in live],
                        speed_mps=inst.config.flight.speed_mps, accel_mps2=inst.config.flight.accel_mps2)
        flights = dict(zip(live, team.flights))
        t_stop = team.t_stop
        # every UAV's shots over [0, t_stop] (hovering after its plan), fused in time order
        timeline = sorted(((float(t), i, a, shot) for i, a in enumerate(live)
                           for t, shot in zip(flights[a].shot_times, flights[a].shots)), key=lambda e: (e[0], e[1]))
        opts = self.options
        normalised = opts.reward == "normalised"
        # people who walk or a map that forgets: each shot at its time on the env's clock
        times = [self._elapsed + t for t, _, _, _ in timeline] if timed(inst, self._belief) else None
        if normalised:
            info_gain = _fuse_team_realised(self._belief, live, [(a, shot) for _, _, a, shot in timeline], inst,
                                            self._np_random, times, self._found, self._elapsed + t_stop)
        else:
            info_gain = fuse_team_shots(self._objective, self._belief, {a: flights[a].shots for a in live},
                                        [(a, shot) for _, _, a, shot in timeline], inst, self._np_random, times,
                                        self._found)
        rewards, terminations, truncations, infos = {}, {}, {}, {}
        self._elapsed += t_stop
        contacts = {a: bool(flights[a].terminated) for a in live}
        terms_of = {}
        step_shots = {}
        for a in live:
            f = flights[a]
            t_own = min(f.flown.duration, t_stop)
            if normalised:
                terms_of[a] = {"information": 0.0, "contact": -opts.contact_penalty if contacts[a] else 0.0}
            else:
                terms = self._objective.score(None, f.shots, f.clearance, inst.world.uav_radius_m,
                                              t_own if self.n_uavs == 1 else t_stop, information=info_gain[a],
                                              contact=f.contact, charged_time_s=t_stop)
                rewards[a] = float(terms.pop("total"))
                terms_of[a] = terms
            self._collisions[a] += int(contacts[a])
            if self._known is not None:  # the shared obstacle map: each UAV's scans, on its own schedule
                self._scan_phase[a] = self._known.scan_along(inst.world, t_stop, self._scan_phase[a], f.flown)
            self._states[a] = f.end_state
            self._phase[a] = f.next_phase_s
            self._shot_poses[a].extend(f.shot_poses)
            step_shots[a] = np.asarray(f.shot_poses, dtype=float).reshape(-1, 3)
            terminations[a] = contacts[a] and opts.contact == "terminate"
            truncations[a] = f.truncated
        step_paths = {a: flights[a].path() for a in live}
        for a in live:
            self._paths[a].extend(step_paths[a][1:])
        if opts.contact == "stop" and any(contacts.values()) and self._elapsed < inst.budget_s - 1e-9:
            # the team stops at rest where it is and hovers, cameras on, then flies on
            for a in live:
                self._states[a] = State(position=np.asarray(self._states[a].position, dtype=float).copy())
            hover_gain, hover_shots = self._team_hover(live, opts.contact_hover_s)
            for a in live:
                step_shots[a] = np.concatenate([step_shots[a], hover_shots[a]])
                if normalised:
                    info_gain[a] += hover_gain[a]
            if self._elapsed >= inst.budget_s - 1e-9:
                truncations = {a: True for a in live}
        if normalised:
            for a in live:
                terms_of[a]["information"] = info_gain[a] / self._prior_uncertainty
                rewards[a] = float(sum(terms_of[a].values()))
        if self.team_end == "together" and any(terminations.values()):
            terminations = {a: True for a in live}
        advance_to(self._belief, self._elapsed)  # a map that forgets is brought to the decision's time
        self._metrics = inst.metrics(self._belief, self._elapsed, self._found)
        for a in live:
            infos[a] = {**self._agent_info(a, step_paths[a], step_shots[a]), "action_clipped": checked[a][1],
                        "waypoints": waypoints[a], "contact": contacts[a], "min_separation_m": team.min_separation_m,
                        "reward_terms": terms_of[a]}
        self._cycles += 1
        if self._elapsed >= inst.budget_s - 1e-9 or (self.max_cycles is not None and self._cycles >= self.max_cycles):
            for a in live:
                if not terminations[a]:
                    truncations[a] = True
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        obs = {a: self._observe(a) for a in live}
        self._render_human()
        return obs, rewards, terminations, truncations, infos

    def _team_hover(self, live: list[str], duration_s: float) -> tuple[dict, dict]:
        """Every live UAV hovers at rest for ``duration_s`` (cut at the budget), its camera
        on its own schedule; the shots are fused in time order. Returns each UAV's realised
        uncertainty drop and its shot poses."""
        inst = self._instance
        d = min(float(duration_s), max(inst.budget_s - self._elapsed, 0.0))
        events, poses = [], {}
        for i, a in enumerate(live):
            pos = np.asarray(self._states[a].position, dtype=float).copy()
            times, self._phase[a] = measurement_times(d, inst.sensor.frequency_hz, self._phase[a])
            poses[a] = np.repeat(pos[None, :], len(times), axis=0)
            self._shot_poses[a].extend(poses[a])
            if self._known is not None:
                self._scan_phase[a] = self._known.scan_along(inst.world, d, self._scan_phase[a], at=pos)
            events += [(float(t), i, a, inst.sensor.shot(pos, inst.grid, inst.world, inst.obstacle_mask)) for t in times]
        events.sort(key=lambda e: (e[0], e[1]))
        times = [self._elapsed + t for t, _, _, _ in events] if timed(inst, self._belief) else None
        gain = _fuse_team_realised(self._belief, live, [(a, shot) for _, _, a, shot in events], inst, self._np_random,
                                   times, self._found, self._elapsed + d)
        self._elapsed += d
        return gain, poses

    # ------------------------------------------------------------------ views
    def _observe(self, agent: str) -> dict:
        inst = self._instance
        own = self._states[agent].position
        others = [normalise_pose(self._states[b].position, self._pose_lo, self._pose_hi)
                  for b in self.possible_agents if b != agent]
        budget = np.clip((inst.budget_s - self._elapsed) / inst.budget_s, 0.0, 1.0)
        obs = {
            "belief": belief_image(self._belief, inst, self._unc_scale, self._known_channel(own)),
            "pose": normalise_pose(own, self._pose_lo, self._pose_hi),
            "teammates": np.array(others, dtype=np.float32).reshape(self.n_uavs - 1, 3),
            "budget": np.array([budget], dtype=np.float32),
        }
        return flat_observation(obs) if self.options.observation == "box" else obs

    def observe(self, agent: str) -> dict:
        return self._observe(agent)

    # ------------------------------------------------------------------ obstacles found in flight
    def _start_known_map(self, inst: Instance, starts: np.ndarray) -> None:
        """Where obstacles are found in flight: the team's shared known map at take-off (the
        range sensors' noise from a generator drawn off the episode's after every other reset
        draw), and every UAV's first scan at its start."""
        self._known = None
        self._scan_phase = {a: 0.0 for a in self.possible_agents}
        if inst.finds_obstacles:
            self._known = inst.new_known_map(np.random.default_rng(int(self._np_random.integers(2**63))))
            for p in starts:
                self._known.scan_from(inst.world, p)

    @property
    def known_map(self):
        """The team's shared :class:`~ipp_gym.perception.KnownMap` where obstacles are found
        in flight (``perception``), else None."""
        return getattr(self, "_known", None)

    def _known_channel(self, position) -> np.ndarray | None:
        if getattr(self, "_known", None) is None:
            return None
        return self._known.channel_image(self._instance.grid, float(np.asarray(position)[2]))

    def _known_models(self):
        """The world and obstacle mask planners see: the known map's where obstacles are found
        in flight, else the true ones (the env's own flights always fly the true world)."""
        inst = self._instance
        if getattr(self, "_known", None) is None:
            return inst.world, inst.obstacle_mask
        return self._known.planning_models(inst.grid)

    def planning_context(self, agent: str, teammates: tuple = (), teammate_positions: tuple | None = None,
                         copy_belief: bool = True) -> TeamPlanningContext:
        """The planning context of ``agent``: the shared belief (a copy), its own state, and
        what it must keep clear of: teammates' planned trajectories this step (``teammates``)
        and fixed positions (``teammate_positions``, e.g. the current positions of teammates
        that plan later). Terminated UAVs are gone and count for nothing.
        ``copy_belief=False`` hands over the env's own belief, uncopied, for callers that
        only plan and check flights and never touch the belief (it saves a covariance copy)."""
        if self._belief is None:
            raise RuntimeError("call reset() before planning_context()")
        inst = self._instance
        if teammate_positions is None:
            teammate_positions = ()
        world, mask = self._known_models()
        return TeamPlanningContext(
            world=world, grid=inst.grid, sensor=inst.sensor, objective=self._objective,
            belief=self._belief.copy() if copy_belief else self._belief, state=self._states[agent],
            remaining_s=max(inst.budget_s - self._elapsed, 0.0), elapsed_s=self._elapsed,
            sensor_phase_s=self._phase[agent], n_waypoints=self.n_waypoints,
            speed_mps=inst.config.flight.speed_mps, accel_mps2=inst.config.flight.accel_mps2,
            mapping=self._mapping, obstacle_mask=mask,
            teammates=tuple(teammates), teammate_positions=tuple(teammate_positions),
        )

    def path(self, agent: str) -> np.ndarray:
        """``agent``'s flown path so far [m] (N, 3): the start, then every 0.5 s and each
        step's end."""
        return np.array(self._paths[agent], dtype=float).reshape(-1, 3)

    def position(self, agent: str) -> np.ndarray:
        """The UAV's current position [m] (a copy; cheaper than a planning context)."""
        return np.array(self._states[agent].position, dtype=float)

    @property
    def mapping(self) -> WaypointMapping:
        """The action ↔ waypoint map of the current instance."""
        return self._mapping

    @property
    def instance(self) -> Instance:
        return self._instance

    @property
    def live_agents(self) -> list[str]:
        return list(self.agents)

    def _frame(self) -> np.ndarray:
        from ipp_gym.render import frame

        paths = [np.array(self._paths[a]) for a in self.possible_agents]
        shots = np.concatenate([np.array(self._shot_poses[a]).reshape(-1, 3) for a in self.possible_agents])
        return frame(self._instance, self._belief, paths, shots,
                     title=f"{self._instance.config.name}  {self.n_uavs} UAVs  t={self._elapsed:.1f}s  "
                           f"RSE {self._metrics['rse']:.2f}", t_s=self._elapsed)

    def close(self) -> None:
        self._close_viewer()


def _fuse_team_realised(belief, live: list[str], timeline: list, inst: Instance, rng, times=None,
                        found: set | None = None, end_s: float | None = None) -> dict:
    """Fuse ``timeline`` (``(owner, shot)`` in time order; at ``times`` on the env's clock,
    or timeless); each owner's realised drop of the belief's total uncertainty over its own
    shots. With a time model the forgetting over the step (between looks and to ``end_s``)
    is charged to the live UAVs in equal shares, so the team's drops are the step's net one
    (as :func:`~ipp_gym.envs.fusion.fuse_plain`: a hovering team earns nothing in the long run)."""
    gain = {a: 0.0 for a in live}
    start = belief.total_uncertainty()
    for i, (owner, shot) in enumerate(timeline):
        t = None if times is None else float(times[i])
        if t is not None:
            advance_to(belief, t)
        before = belief.total_uncertainty()
        read_shot(belief, shot, inst, rng, t, found)
        gain[owner] += before - belief.total_uncertainty()
    if times is not None:
        if end_s is not None:
            advance_to(belief, float(end_s))
        forgot = (start - belief.total_uncertainty()) - sum(gain.values())  # <= 0: the uncertainty regained
        for a in live:
            gain[a] += forgot / len(live)
    return gain


def _start_separation(starts: np.ndarray) -> float:
    if len(starts) < 2:
        return float("inf")
    d = np.linalg.norm(starts[:, None, :] - starts[None, :, :], axis=2)
    return float(d[np.triu_indices(len(starts), 1)].min())
