"""SearchEnv: one UAV searching a field for targets (Gymnasium).

The env composes the core models; ``step`` only orchestrates: validate the action, map it
to waypoints, fly them (:func:`ipp_gym.flight.fly`: the minimum-snap plan cut at the budget
and at the first contact, its clearance samples and shots), fuse the shots, score the
flight (:meth:`ipp_gym.objectives.Objective.score`), and report reward terms, metrics and
the path. Every piece lives in a module of its own (``flight``, ``trajectory``,
``sensors``, ``maps``, ``objectives``, ``metrics``, ``scenario``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ipp_gym._numpy import clip
from ipp_gym.config import ScenarioConfig
from ipp_gym.envs.rewards import StepOutcome
from ipp_gym.envs.common import (  # noqa: F401  (the helpers' old home: re-exported)
    ACTION_FRAMES,
    EnvOptions,
    Rendering,
    ScenarioSource,
    flat_observation,
    fuse_plain,
    belief_image,
    fuse_shots,
    normalise_pose,
    validate_action,
)
from ipp_gym.flight import (  # noqa: F401  (the constants' old home: re-exported)
    BAND_MARGIN_M,
    CONTACT_DT_S,
    MIN_CHARGED_TIME_S,
    WALL_MARGIN_M,
    Flight,
    Teammates,
    contact_time,
    flight_path,
    fly,
    plan_through,
    sample_clearance,
)
from ipp_gym.grid import Grid
from ipp_gym.envs.fusion import timed
from ipp_gym.maps import BeliefMap, advance_to
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance
from ipp_gym.sensors import Sensor, Shot
from ipp_gym.trajectory import State, Trajectory, measurement_times
from ipp_gym.world import World

__all__ = ["SearchEnv", "PlanningContext", "WaypointMapping", "ACTION_FRAMES"]




@dataclass(frozen=True)
class WaypointMapping:
    """The map between the normalised action box [-1, 1]^3 and the flyable volume.

    ``low``/``high`` are the field shrunk by the UAV radius + ``WALL_MARGIN_M`` in x and y,
    and the flight band shrunk by ``BAND_MARGIN_M`` in z. In the ``absolute`` frame (the
    default) ``waypoint = low + (a + 1) / 2 · (high − low)`` per axis. In the ``relative``
    frame (:data:`ACTION_FRAMES`) x and y are a displacement from ``origin`` (the UAV's
    position; each later waypoint from the one before), ``clip(prev + a · (high − low))``,
    and z stays absolute; :meth:`at` sets the origin (the env and the planning context
    hand out the mapping at the UAV's position, so :meth:`to_action` of a waypoint is the
    action that flies there in either frame).
    """

    low: np.ndarray
    high: np.ndarray
    frame: str = "absolute"
    origin: np.ndarray | None = None

    @classmethod
    def for_world(cls, world: World, frame: str = "absolute") -> "WaypointMapping":
        """The mapping of ``world``: its field less the UAV radius and ``WALL_MARGIN_M`` in x
        and y, its flight band less ``BAND_MARGIN_M`` in z (what the env's action reaches)."""
        b = world.bounds
        m = world.uav_radius_m + WALL_MARGIN_M
        low = np.array([b.x_min + m, b.y_min + m, world.min_height_m + BAND_MARGIN_M])
        high = np.array([b.x_max - m, b.y_max - m, world.max_height_m - BAND_MARGIN_M])
        return cls(low, high, frame)

    def __post_init__(self) -> None:
        if self.frame not in ACTION_FRAMES:
            raise ValueError(f"action frame must be one of {list(ACTION_FRAMES)}, got {self.frame!r}")
        # read-only copies: a planner holding the context's mapping cannot move the env's box
        for name in ("low", "high", "origin"):
            value = getattr(self, name)
            if value is not None:
                arr = np.array(value, dtype=float, copy=True).reshape(3)
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)

    def at(self, position: np.ndarray) -> "WaypointMapping":
        """This mapping with its origin (a relative frame's first reference) at ``position`` [m]."""
        return WaypointMapping(self.low, self.high, self.frame, position)

    def _origin(self) -> np.ndarray:
        if self.origin is None:
            raise ValueError("a relative action frame needs the UAV's position: use mapping.at(position)")
        return np.clip(np.asarray(self.origin, dtype=float), self.low, self.high)

    def to_waypoints(self, action: np.ndarray) -> np.ndarray:
        """The waypoints [m], (K, 3), of a normalised action (K·3 numbers in [-1, 1]; the env
        clips an action outside the box before it maps it, and the harness counts those)."""
        a = np.asarray(action, dtype=float).reshape(-1, 3)
        span = self.high - self.low
        out = self.low + (a + 1.0) / 2.0 * span
        if self.frame == "relative":
            prev = self._origin()
            for k in range(a.shape[0]):
                out[k, :2] = np.clip(prev[:2] + a[k, :2] * span[:2], self.low[:2], self.high[:2])
                prev = out[k]
        return out

    def with_min_leg(self, start: np.ndarray, waypoints: np.ndarray, min_leg_m: float) -> np.ndarray:
        """``waypoints`` (K, 3) [m] with a leg from ``start`` at least ``min_leg_m`` long.

        The leg's length is that of the polyline start → waypoints. A shorter leg keeps its
        first K − 1 waypoints and moves the last one along the leg's last direction (straight
        up if the last segment is under a millimetre) until the polyline is ``min_leg_m`` long, within the box
        ``low``/``high``; if the box stops it short there, the opposite direction is taken
        when it gets further. ``min_leg_m`` 0 returns ``waypoints`` themselves."""
        if min_leg_m <= 0:
            return waypoints
        pts = np.vstack([np.asarray(start, dtype=float).reshape(1, 3), np.asarray(waypoints, dtype=float)])
        steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if steps.sum() >= min_leg_m:
            return waypoints
        prev = pts[-2]
        need = min_leg_m - steps[:-1].sum()  # what the last segment must cover
        d = pts[-1] - prev
        n = float(np.linalg.norm(d))
        # a leg under a millimetre has no direction (a float32 action pointing at the UAV's own
        # position misses it by ~1e-6 m, in no meaningful direction): straight up
        u = d / n if n > 1e-3 else np.array([0.0, 0.0, 1.0])
        best = None
        for direction in (u, -u):
            end = np.minimum(np.maximum(prev + need * direction, self.low), self.high)
            reach = float(np.linalg.norm(end - prev))
            if best is None or reach > best[0] + 1e-9:
                best = (reach, end)
            if reach >= need - 1e-9:
                break
        out = np.array(waypoints, dtype=float, copy=True).reshape(-1, 3)
        out[-1] = best[1]
        return out

    def to_action(self, waypoints: np.ndarray) -> np.ndarray:
        """The normalised action (float32, (K·3,)) that flies through ``waypoints`` [m],
        (K, 3): the inverse of :meth:`to_waypoints`. A waypoint outside the reachable volume
        maps outside [-1, 1] and would be clipped: keep it within ``low``/``high``."""
        w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
        span = self.high - self.low
        a = 2.0 * (w - self.low) / span - 1.0
        if self.frame == "relative":
            prev = np.vstack([self._origin()[None, :], w[:-1]])
            a[:, :2] = (w[:, :2] - prev[:, :2]) / span[:2]
        return a.reshape(-1).astype(np.float32)


@dataclass(frozen=True)
class PlanningContext:
    """What a model-based planner may know, from ``env.unwrapped.planning_context()``.

    The belief is a copy: change it freely, the env's is untouched. :meth:`flight` is
    exactly the flight the env flies for a set of waypoints (the same
    :func:`ipp_gym.flight.fly`): the plan cut at the budget and at the first contact, its
    clearance samples and shots, so a planner scores the same thing the env executes.
    ``plan``, ``shots``, ``shot_times``, ``first_contact`` and ``clearance`` are the pieces
    of that model for a trajectory of the caller's.

    Attributes:
        world, grid, sensor, objective: the scenario's models.
        belief: a copy of the current belief map.
        state: the UAV's state (position, velocity, ...) at the start of the next plan.
        remaining_s: flight time left [s]; elapsed_s: flown so far [s].
        sensor_phase_s: time since the last shot [s] (shots stay periodic across plans).
        n_waypoints: waypoints per action; speed_mps, accel_mps2: the plan's references.
        mapping: the action ↔ waypoint map.
        obstacle_mask: cells under buildings (never measured).
        min_leg_m: the env's shortest leg [m] (its ``min_leg_m`` option): a shorter leg is
            stretched to it, so :meth:`waypoints_for` is what an action flies.
    """

    world: World
    grid: Grid
    sensor: Sensor
    objective: Objective
    belief: BeliefMap
    state: State
    remaining_s: float
    elapsed_s: float
    sensor_phase_s: float
    n_waypoints: int
    speed_mps: float
    accel_mps2: float
    mapping: WaypointMapping
    obstacle_mask: np.ndarray
    min_leg_m: float = 0.0

    @property
    def position(self) -> np.ndarray:
        """The UAV's position [m], (3,): where the next plan starts."""
        return np.asarray(self.state.position)

    @property
    def other_bodies(self) -> Teammates | None:
        """What the UAV must keep clear of besides the world: None for one UAV (a team
        context has its teammates, see :class:`~ipp_gym.envs.multi.TeamPlanningContext`)."""
        return None

    def flight(self, waypoints: np.ndarray, *, remaining_s: float | None = None, stop_at_contact: bool = True,
               band_clearance: bool = False) -> Flight:
        """The flight through ``waypoints`` (K, 3) [m], exactly as the env flies it
        (:func:`ipp_gym.flight.fly`; in a team context also stopping at a teammate).

        Args:
            remaining_s: the budget to cut the plan at (default: this context's;
                ``float("inf")`` checks the whole plan).
            stop_at_contact, band_clearance: as :func:`ipp_gym.flight.fly` (the defaults are
                the env's flight).
        """
        return fly(self.state, waypoints, remaining_s=self.remaining_s if remaining_s is None else remaining_s,
                   world=self.world, sensor=self.sensor, grid=self.grid, obstacle_mask=self.obstacle_mask,
                   phase_s=self.sensor_phase_s, speed_mps=self.speed_mps, accel_mps2=self.accel_mps2,
                   others=self.other_bodies, stop_at_contact=stop_at_contact, band_clearance=band_clearance)

    def waypoints_for(self, action) -> np.ndarray:
        """The waypoints (K, 3) [m] the env flies for ``action``, exactly as its ``step``
        makes them: the action clipped into the box, mapped (:attr:`mapping`) and a leg
        shorter than :attr:`min_leg_m` stretched (:meth:`WaypointMapping.with_min_leg`). Check
        these, not ``mapping.to_waypoints(action)``, before committing to an action."""
        a = clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)  # as validate_action
        wps = self.mapping.to_waypoints(a)
        return self.mapping.with_min_leg(self.position, wps, self.min_leg_m)

    def plan(self, waypoints: np.ndarray) -> Trajectory:
        """The minimum-snap trajectory from the current state through ``waypoints`` (K, 3)
        (``flight(waypoints).plan``, uncut)."""
        return plan_through(self.state, waypoints, self.speed_mps, self.accel_mps2)

    def shot_times(self, traj: Trajectory) -> np.ndarray:
        """The shot times [s from the start of ``traj``] along ``traj`` within the remaining
        budget: every 1/f seconds, the first 1/f − ``sensor_phase_s`` after the start (the
        sensor keeps its period across plans), as the env times them."""
        times, _ = traj.measurement_times(self.sensor.frequency_hz, self.sensor_phase_s)
        return times[times <= self.remaining_s + 1e-9]

    def shots(self, traj: Trajectory) -> list[Shot]:
        """The predicted looks along ``traj`` within the remaining budget."""
        times = self.shot_times(traj)
        if times.size == 0:
            return []
        poses = np.atleast_2d(traj.position(times))
        return [self.sensor.shot(p, self.grid, self.world, self.obstacle_mask) for p in poses]

    def first_contact(self, traj: Trajectory) -> float | None:
        """The first contact along ``traj`` [s] as the env checks it (Alg. 4, every
        ``CONTACT_DT_S`` then bisected; :func:`ipp_gym.flight.contact_time`): an obstacle, the
        ground or a wall closer than the UAV radius, or leaving the flight band (and, in a
        team context, a teammate closer than twice the radius); None if nothing is touched.
        ``traj`` is checked whole: cut it at ``remaining_s`` first for the env's view
        (or use ``flight(waypoints).t_contact``)."""
        return contact_time(traj, self.world, self.other_bodies)

    def clearance(self, traj: Trajectory) -> np.ndarray:
        """Signed clearance of ``traj``'s samples (every 0.05 s): the world's distance field,
        with leaving the flight band counted like touching (below the UAV radius), and the
        teammates in a team context (:func:`ipp_gym.flight.sample_clearance`)."""
        return sample_clearance(traj, self.world, band=True, others=self.other_bodies)


class SearchEnv(Rendering, gym.Env):
    """UAV target search by informative path planning (thesis ch. 3–6).

    Version history:
        v0: first release. Later in v0 (before any result depended on them): the
        ``contact``, ``reward``, ``observation`` and ``trace_info`` options, defaults
        unchanged except that the info's variable-length ``path``/``shot_poses`` moved
        behind ``trace_info``. Issue 25: the scenarios' object-level detector (the ids
        registered before pin the per-cell one). Issue 26: reward kinds as registered
        terms (:mod:`ipp_gym.envs.rewards`; ``reward="search"``, ``reward_weights``), the
        ``budget_end`` and ``min_leg_m`` options and the ``false_alarms`` metric in the
        info, every default unchanged (the ids' versions: ``ipp_gym/__init__.py``,
        docs/rewards.md); the ``action_frame`` option (default ``absolute``, unchanged;
        ``SearchSafeProcedural-v1`` flies ``relative``).

    Args:
        scenario: a scenario name from ``configs/scenarios``, a YAML path, or a
            :class:`~ipp_gym.config.ScenarioConfig` (default ``people_one_side``).
        n_waypoints: waypoints per action, after the current pose (default 2: the thesis's
            3 control points; 1 is the single-waypoint variant for RL).
        overrides: nested dict merged onto the scenario (e.g. ``{"flight": {"budget_s": 60}}``).
        render_mode: ``"human"`` (a matplotlib window, drawn every step), ``"rgb_array"``
            or None.
        contact: ``"terminate"`` (the thesis; default) or ``"stop"`` (the safe design the
            learnable ids use, see *Episode end*).
        contact_hover_s: [s] the hover after a cut leg with ``contact="stop"`` (default 1).
        contact_penalty: the cost of one contact in the ``normalised`` reward (default 0.05).
        reward: a kind of :data:`ipp_gym.envs.rewards.REWARDS`: ``"thesis"`` (5.1;
            default), ``"normalised"`` or ``"search"`` (see *Reward*).
        reward_weights: the weighted kinds' term weights by name, over the kind's own
            (``search``: the scenario's ``reward`` section).
        budget_end: ``"truncated"`` (default) or ``"terminated"``: what a spent budget is.
        min_leg_m: [m] the shortest leg (default 0; the search ids 1 m).
        action_frame: ``"absolute"`` (default) or ``"relative"``: the action's x and y are a
            point of the field or a displacement from the UAV (see *Action space*).
        observation: ``"dict"`` (default) or ``"box"`` (one flat float32 vector).
        trace_info: add the step's ``path`` and ``shot_poses`` (variable length) to the info.
        blas_threads: cap the process's BLAS threads (see :class:`EnvOptions`).
        gp_dtype: the GP map's covariance precision, ``"float64"`` or ``"float32"``, for
            every episode (None: the scenario's ``map.gp.dtype``, float64); the learnable
            ``-v1`` GP ids set float32, about twice the throughput (see :class:`EnvOptions`).
        scenario_pin: scenario sections imposed over everything else on every episode (the
            ids registered before the object-level detector pin the per-cell detector and
            the released code's height weighting; see :class:`EnvOptions`).

    Action space:
        ``Box(-1, 1, (3·n_waypoints,), float32)``: the waypoints (x, y, z) of the next plan,
        each axis mapped affinely onto the flyable volume (see :class:`WaypointMapping`):
        x and y span the field less the UAV radius + 0.1 m, z the flight band less 0.05 m.
        With ``action_frame="relative"`` x and y are a displacement from the UAV (each later
        waypoint from the one before), ``a · (high − low)``, clipped to the same volume; z
        stays absolute. ``planning_context().mapping`` converts in either frame.
        Out-of-box values are clipped and ``info["action_clipped"]`` is True. A NaN or inf
        entry or a wrong shape raises ``ValueError`` before any state changes.

    Observation space (``Dict``):
        ``belief``: ``Box(0, 255, (ny, nx, 3), uint8)`` — channels: belief mean × 255;
        uncertainty × 255 (GP variance / prior signal variance, OG entropy / ln 2, clipped
        to [0, 1]); obstacle mask (255 under buildings). Row 0 is the field's ``y_min``.
        uint8 image channels, because both Gymnasium's and SB3's checkers warn about a
        float Box shaped like an image, and SB3's CNN policies take uint8 images as such.
        ``pose``: ``Box(-1, 1, (3,), float32)`` — the UAV position normalised over the field
        and the flight band.
        ``budget``: ``Box(0, 1, (1,), float32)`` — remaining flight time / budget.
        With ``observation="box"``: ``Box(-1, 1, (ny·nx·3 + 4,), float32)``, the image / 255
        flattened (row-major, channels last), then pose and budget.

    Reward, every term by name in ``info["reward_terms"]`` (the same names every step):
        ``reward="thesis"`` (5.1): ``(k1·information + k2·collision) / flight_time`` with
        k1 = the scenario's ``objective.info_weight`` and k2 its collision weight
        (``penalty_sample_weight``, 25 per colliding 4 Hz sample as the released code sums
        them, or ``penalty_weight`` times the worst sample with ``penalty_aggregate:
        worst``), ``flight_time`` the plan's flown time [s] (at least 1 s, so a plan cut at
        contact at once is not divided by ~0), and without the division if
        ``objective.per_second`` is false. ``information``: the scenario objective's gain of
        the shots actually taken, on the belief before them: variance reduction
        tr(P) − tr(P⁺) (GP; exact, the covariance update does not depend on the readings),
        predicted entropy reduction (OG), or the acquisition view with height weighting.
        ``collision``: the hard (3.7) or logistic (3.8) penalty of the flown samples'
        clearance (≤ 0).
        ``reward="normalised"``: ``information + contact``. ``information`` is the fraction
        of the prior's total uncertainty (GP trace, OG entropy) the step's shots removed,
        realised (hover shots included), so an episode's information sums to at most 1;
        ``contact`` is ``−contact_penalty`` for a step whose leg touched something, else 0.
        ``reward="search"``: Σ weight · term over ``found`` (people newly found),
        ``false_alarm`` (minus new false-alarm regions), ``information`` (as above),
        ``contact`` (−1 per contact), ``rse`` (the RSE's drop) and ``time`` (−flight time /
        budget); the weights are the scenario's ``reward`` section (docs/rewards.md).

    Episode end:
        ``contact="terminate"`` (the thesis): terminated — the plan touched an obstacle,
        the ground, a wall or left the flight band (checked every 0.05 s along the plan,
        Alg. 4): the UAV stops at the contact point (nothing passes through walls) and takes
        the penalty.
        ``contact="stop"`` (the safe design): the same contact check cuts the leg just
        before the contact; the UAV stops there at rest (an idealised emergency stop),
        hovers ``contact_hover_s`` with its camera on, and the episode goes on: the next
        action plans from there. The clock and budget advance by the hover, so an agent
        pressing into a wall still spends its budget. Never terminated.
        truncated — the flight-time budget is spent (the plan is flown up to it); with
        ``budget_end="terminated"`` (the search ids) that is terminated instead: the
        remaining budget is observed, nothing lies beyond it. The registered ids also carry
        Gymnasium's ``max_episode_steps``.

    Info (every value of a fixed shape and type, so vector envs can stack them):
        ``reward_terms``; the map metrics (``rse``, ``trace``, ``entropy``,
        ``targets_found``, ``targets_total``, ``false_alarms``, ``precision``, ``recall``) after the step;
        ``is_success`` — every target found (``targets_found == targets_total``);
        ``collisions`` — contacts so far; ``contact`` — this step's leg touched something;
        ``elapsed_s``, ``remaining_s``; ``position`` (3,) — the UAV at the step's end;
        ``action_clipped``; ``waypoints`` (n_waypoints, 3) [m] (after reset: the start, repeated). With
        ``trace_info=True`` also ``path`` — this step's flown positions (every 0.5 s and the
        end) — and ``shot_poses`` — this step's measurement poses (variable length).

    Planning context:
        ``env.unwrapped.planning_context()`` returns a :class:`PlanningContext` (or
        ``env.get_wrapper_attr("planning_context")()`` through wrappers).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 4}

    def __init__(self, scenario: str | ScenarioConfig = "people_one_side", n_waypoints: int = 2,
                 overrides: dict | None = None, render_mode: str | None = None, *, contact: str = "terminate",
                 contact_hover_s: float = 1.0, contact_penalty: float = 0.05, reward: str = "thesis",
                 observation: str = "dict", trace_info: bool = False, blas_threads: int | None = None,
                 gp_dtype: str | None = None, scenario_pin: dict | None = None, reward_weights: dict | None = None,
                 budget_end: str = "truncated", min_leg_m: float = 0.0, action_frame: str = "absolute") -> None:
        if isinstance(n_waypoints, bool) or int(n_waypoints) != n_waypoints or n_waypoints < 1:
            raise ValueError(f"n_waypoints must be a positive integer, got {n_waypoints!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.options = EnvOptions(contact=contact, contact_hover_s=contact_hover_s, contact_penalty=contact_penalty,
                                  reward=reward, observation=observation, trace_info=trace_info,
                                  blas_threads=blas_threads, gp_dtype=gp_dtype, scenario_pin=scenario_pin,
                                  reward_weights=reward_weights, budget_end=budget_end, min_leg_m=min_leg_m,
                                  action_frame=action_frame)
        self.options.apply_blas_threads()
        self.n_waypoints = int(n_waypoints)
        self.render_mode = render_mode
        self._viewer = None
        self._scenarios = ScenarioSource(scenario, overrides, self.options.fixed_overrides)
        self._config = self._scenarios.base
        self._instance = self._scenarios.instance(self._config, None)
        self._define_spaces()
        self._episode_models()
        self._belief: BeliefMap | None = None
        self._known = None

    @property
    def _base_config(self) -> ScenarioConfig:
        """The env's scenario before reset options (kept for callers of the old name)."""
        return self._scenarios.base

    def _define_spaces(self) -> None:
        """The spaces, built once: a seed given to them (``env.action_space.seed(5)``) holds
        across resets, and reset options may not change their shapes."""
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3 * self.n_waypoints,), dtype=np.float32)
        ny, nx = self._instance.grid.shape
        self._dict_space = spaces.Dict({
            "belief": spaces.Box(0, 255, shape=(ny, nx, 3), dtype=np.uint8),
            "pose": spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
            "budget": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
        })
        if self.options.observation == "box":
            self.observation_space = spaces.Box(-1.0, 1.0, shape=(ny * nx * 3 + 4,), dtype=np.float32)
        else:
            self.observation_space = self._dict_space

    def _episode_models(self) -> None:
        """What depends on the episode's instance (a reset option may change the world or
        the objective): the waypoint mapping, the objective and the pose normalisation."""
        inst = self._instance
        self._mapping = WaypointMapping.for_world(inst.world, self.options.action_frame)
        self._objective = Objective.from_config(inst.config.objective)
        self._reward = self.options.make_reward(inst.config)
        b = inst.world.bounds
        self._pose_lo = np.array([b.x_min, b.y_min, inst.world.min_height_m])
        self._pose_hi = np.array([b.x_max, b.y_max, inst.world.max_height_m])

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options`` may hold ``scenario`` (name, path or config),
        ``overrides`` (a nested dict) and scenario sections to override (deep-merged,
        validated), e.g. ``{"flight": {"budget_s": 60}}``; they last for this episode only
        (see :func:`~ipp_gym.envs.common.config_with_options`). The grid shape must stay that of the env's spaces."""
        self.options.apply_blas_threads()
        return self._reset(seed=seed, options=options)

    def _reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        cfg = self._scenarios.episode_config(options)
        self._config = cfg
        inst = self._scenarios.instance(cfg, self.np_random)
        if inst.grid.shape != self._instance.grid.shape:
            raise ValueError(
                f"reset options change the grid from {self._instance.grid.shape} to {inst.grid.shape}; "
                "the observation space is fixed at construction: make a new env for another field"
            )
        self._instance = inst
        self._episode_models()
        self._belief = inst.new_belief()
        self._state = State(position=inst.start_m.copy())
        self._elapsed = 0.0
        self._phase = 0.0
        self._collisions = 0
        self._found: set[int] = set()  # the walking people located so far (Instance.metrics)
        self._last_flight: Flight | None = None
        self._done = False
        self._path = [inst.start_m.copy()]
        self._path_pending: list = []  # (flown trajectory, t_flown) of steps whose path is not drawn yet
        self._shot_poses: list[np.ndarray] = []
        self._start_known_map(inst)
        self._unc_scale = self._belief.uncertainty_scale
        self._prior_uncertainty = max(float(self._belief.total_uncertainty()), 1e-300)
        info = {**self._step_info(inst.start_m[None, :].copy(), np.zeros((0, 3))), "action_clipped": False,
                "waypoints": np.repeat(inst.start_m[None, :], self.n_waypoints, axis=0), "contact": False,
                "reward_terms": dict.fromkeys(self._reward.terms, 0.0)}
        self._render_human()
        return self._observe(), info

    def _validate(self, action) -> tuple[np.ndarray, bool]:
        return validate_action(action, self.action_space.shape)

    def step(self, action):
        return self._step(action)

    def _step(self, action):
        if self._belief is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset()")
        a, clipped = self._validate(action)
        inst, opts, rule = self._instance, self.options, self.options.contact_rule
        mapping = self._mapping.at(self._state.position)
        waypoints = mapping.with_min_leg(self._state.position, mapping.to_waypoints(a), opts.min_leg_m)
        flight = self.planning_context(copy_belief=False, true_world=True).flight(waypoints)
        contact = bool(flight.terminated)
        information = self._fuse(flight)
        self._advance(flight)
        spent = bool(flight.truncated)
        shot_poses, hover_information = flight.shot_poses, 0.0
        if contact and rule.hovers and not spent:  # the leg was cut before the contact: hover, camera on
            poses, hover_information, spent = self._hover(opts.contact_hover_s)
            shot_poses = np.concatenate([np.reshape(shot_poses, (-1, 3)), poses])
        before = self._metrics
        info = self._step_info(self._step_path(flight), shot_poses)
        reward, terms = self._reward.score(StepOutcome(
            flight=flight, information=information, hover_information=hover_information, contact=contact,
            before=before, after=self._metrics, prior_uncertainty=self._prior_uncertainty,
            budget_s=inst.budget_s, objective=self._objective, uav_radius_m=inst.world.uav_radius_m))
        budget_terminal = opts.budget_end == "terminated"
        terminated = (contact and rule.terminates) or (spent and budget_terminal)
        truncated = spent and not budget_terminal
        self._done = terminated or truncated
        info.update(action_clipped=clipped, waypoints=waypoints, contact=contact, reward_terms=terms)
        self._render_human()
        return self._observe(), reward, bool(terminated), bool(truncated), info

    def _fuse(self, flight: Flight) -> float:
        """The reward kind's fusion of ``flight``'s shots; where people walk or the map
        forgets, each shot at its time on the clock (and the belief brought to the leg's end)."""
        inst = self._instance
        if not timed(inst, self._belief):
            return self._reward.fuse(self._objective, self._belief, flight.shots, inst, self.np_random)
        return self._reward.fuse(self._objective, self._belief, flight.shots, inst, self.np_random,
                                 times=self._elapsed + np.asarray(flight.shot_times, dtype=float),
                                 found=self._found, end_s=self._elapsed + flight.t_flown)

    def _advance(self, flight: Flight) -> None:
        """The clock, the sensor's phase, the state, the contacts and the shot poses after ``flight``."""
        self._elapsed += flight.t_flown
        self._phase = flight.next_phase_s
        self._state = flight.end_state  # at rest: after a cut plan (contact, budget) or at the plan's end
        self._collisions += int(flight.terminated)
        self._shot_poses.extend(flight.shot_poses)
        self._last_flight = flight
        self._scan_along(flight.flown, flight.t_flown)

    # ------------------------------------------------------------------ obstacles found in flight
    def _start_known_map(self, inst: Instance) -> None:
        """Where obstacles are found in flight: the known map at take-off (the range sensor's
        noise from a generator drawn off the episode's, after every other reset draw), and
        its first scan at the start."""
        self._known = None
        self._scan_phase = 0.0
        if inst.finds_obstacles:
            self._known = inst.new_known_map(np.random.default_rng(int(self.np_random.integers(2**63))))
            self._known.scan_from(inst.world, inst.start_m)

    def _scan_along(self, flown: Trajectory | None, duration_s: float, at: np.ndarray | None = None) -> None:
        """The range sensor's scans over ``duration_s`` [s] of ``flown`` (or hovering at
        ``at``) on its own schedule, fused into the known map."""
        if self._known is not None:
            self._scan_phase = self._known.scan_along(self._instance.world, duration_s, self._scan_phase, flown, at)

    @property
    def known_map(self):
        """The episode's :class:`~ipp_gym.perception.KnownMap` where obstacles are found in
        flight (``perception``), else None."""
        return getattr(self, "_known", None)

    def _step_path(self, flight: Flight) -> np.ndarray | None:
        """The step's path for the info with ``trace_info`` (appended to the env's path now);
        without it None, and the path is drawn when someone reads :attr:`path`."""
        if not self.options.trace_info:
            self._path_pending.append((flight.flown, flight.t_flown))
            return None
        self._flush_path()
        step_path = flight.path()
        self._path.extend(step_path[1:])
        return step_path

    def hover(self, duration_s: float) -> dict:
        """Hover in place for ``duration_s`` seconds (the UAV waits while its planner
        thinks): the clock and the budget advance, the camera takes its shots on its
        schedule from the hover pose and they are fused, as the released code's camera
        streams while it plans. No reward; the UAV is at rest after every step, so the hover
        is a physical state. Used by :func:`ipp_gym.agents.rollout.run_episode` with
        ``time_axis="run"``.

        Returns:
            An info dict like :meth:`step`'s (``elapsed_s``, ``remaining_s``, the metrics,
            ``path`` (1, 3), ``shot_poses``) with ``truncated``: True when the budget ran
            out during the hover (the episode has then ended).
        """
        if self._belief is None:
            raise RuntimeError("call reset() before hover()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset()")
        d = float(duration_s)
        if not np.isfinite(d) or d < 0:
            raise ValueError(f"hover duration_s must be finite and >= 0, got {duration_s!r}")
        poses, _, truncated = self._hover(d)
        self._done = self._done or truncated
        pos = np.asarray(self._state.position, dtype=float).copy()
        return {**self._step_info(pos[None, :], poses), "truncated": bool(truncated)}

    def _hover(self, duration_s: float) -> tuple[np.ndarray, float, bool]:
        """Hover at the current pose (at rest) for ``duration_s`` [s] (cut at the budget):
        the camera shoots on its schedule, the shots are fused. Returns the shot poses, the
        realised drop of the belief's total uncertainty, and whether the budget ran out."""
        inst = self._instance
        d = min(float(duration_s), max(inst.budget_s - self._elapsed, 0.0))
        pos = np.asarray(self._state.position, dtype=float).copy()
        times, phase = measurement_times(d, inst.sensor.frequency_hz, self._phase)
        # the same pose every time: one look, taken len(times) times (each read afresh)
        shots = [inst.sensor.shot(pos, inst.grid, inst.world, inst.obstacle_mask)] * len(times) if len(times) else []
        at = (self._elapsed + np.asarray(times, dtype=float)) if timed(inst, self._belief) else None
        gain = fuse_plain(self._belief, shots, inst, self.np_random, at, self._found,
                          None if at is None else self._elapsed + d)
        self._elapsed += d
        self._phase = phase
        self._scan_along(None, d, at=pos)
        poses = np.repeat(pos[None, :], len(times), axis=0)
        self._shot_poses.extend(poses)
        return poses, gain, bool(self._elapsed >= inst.budget_s - 1e-12)

    def _step_info(self, path: np.ndarray, shot_poses: np.ndarray) -> dict:
        """Refresh the metrics and the info every step and hover reports: the map metrics,
        collisions, clock, this step's path and shot poses."""
        inst = self._instance
        advance_to(self._belief, self._elapsed)  # a map that forgets is brought to the decision's time
        self._metrics = inst.metrics(self._belief, self._elapsed, self._found)
        info = {**self._metrics, "collisions": self._collisions, "elapsed_s": float(self._elapsed),
                "remaining_s": float(max(inst.budget_s - self._elapsed, 0.0)),
                "position": np.asarray(self._state.position, dtype=float).copy(),
                "is_success": bool(self._metrics["targets_found"] >= self._metrics["targets_total"] > 0)}
        if self.options.trace_info:
            info["path"] = np.asarray(path, dtype=float).reshape(-1, 3)
            info["shot_poses"] = np.asarray(shot_poses, dtype=float).reshape(-1, 3)
        return info

    # ------------------------------------------------------------------ views
    def _observe(self) -> dict:
        inst = self._instance
        budget = clip((inst.budget_s - self._elapsed) / inst.budget_s, 0.0, 1.0)
        obs = {
            "belief": belief_image(self._belief, inst, self._unc_scale, self._known_channel()),
            "pose": normalise_pose(self._state.position, self._pose_lo, self._pose_hi),
            "budget": np.array([budget], dtype=np.float32),
        }
        return flat_observation(obs) if self.options.observation == "box" else obs

    def _known_channel(self) -> np.ndarray | None:
        """Where obstacles are found in flight, the observation's third channel: the known
        map at the UAV's height above each cell (0 free, 128 unknown, 255 occupied)."""
        if self._known is None:
            return None
        return self._known.channel_image(self._instance.grid, float(self._state.position[2]))

    def _known_models(self, true_world: bool) -> tuple[World, np.ndarray]:
        """The world and obstacle mask a flight is checked on: the true ones for the env's
        own flight (its physics) or where the world is known; else the known map's."""
        inst = self._instance
        if true_world or self._known is None:
            return inst.world, inst.obstacle_mask
        return self._known.planning_models(inst.grid)

    def planning_context(self, copy_belief: bool = True, *, true_world: bool = False) -> PlanningContext:
        """A read-only view of the episode for model-based planners (see the class doc).
        ``copy_belief=False`` hands over the env's own belief, uncopied, for callers that
        only plan and check flights and never touch the belief (the env's own step).
        Where obstacles are found in flight, ``world`` and ``obstacle_mask`` are what the
        UAV knows (:class:`~ipp_gym.perception.KnownWorld`); ``true_world=True`` is the env's
        own flight on the true world (its physics), not for planners."""
        if self._belief is None:
            raise RuntimeError("call reset() before planning_context()")
        inst = self._instance
        world, mask = self._known_models(true_world)
        return PlanningContext(
            world=world, grid=inst.grid, sensor=inst.sensor, objective=self._objective,
            belief=self._belief.copy() if copy_belief else self._belief, state=self._state,
            remaining_s=max(inst.budget_s - self._elapsed, 0.0), elapsed_s=self._elapsed,
            sensor_phase_s=self._phase, n_waypoints=self.n_waypoints,
            speed_mps=inst.config.flight.speed_mps, accel_mps2=inst.config.flight.accel_mps2,
            mapping=self._mapping.at(self._state.position), obstacle_mask=mask,
            min_leg_m=float(self.options.min_leg_m),
        )

    @property
    def instance(self) -> Instance:
        """The episode's world, grid, truth and sensor (read them, don't change them)."""
        return self._instance

    @property
    def last_flight(self) -> Flight | None:
        """The last step's :class:`~ipp_gym.flight.Flight` (its full plan, what was flown,
        the contact), or None before the first step of an episode: what an auditor such as
        :class:`ipp_gym.envs.audit.SafetyAudit` checks independently of the env's own rule."""
        return getattr(self, "_last_flight", None)

    @property
    def path(self) -> np.ndarray:
        self._flush_path()
        return np.array(self._path)

    def _flush_path(self) -> None:
        """Append the positions of the steps flown since the path was last read."""
        for flown, t_flown in self._path_pending:
            self._path.extend(flight_path(flown, t_flown)[1:])
        self._path_pending.clear()

    @property
    def shot_poses(self) -> np.ndarray:
        return np.array(self._shot_poses).reshape(-1, 3)

    def _frame(self) -> np.ndarray:
        """The ``rgb_array`` frame (uint8 (H, W, 3)): belief mean and uncertainty with
        obstacles, targets, the path so far, the shots and the UAV (:func:`ipp_gym.render.frame`,
        OpenCV, a few milliseconds); ``render_mode="human"`` shows it in a matplotlib window
        at every reset and step (:class:`~ipp_gym.envs.common.Rendering`)."""
        from ipp_gym.render import frame

        return frame(self._instance, self._belief, [self.path], self.shot_poses,
                     title=f"{self._instance.config.name}  t={self._elapsed:.1f}s  RSE {self._metrics['rse']:.2f}"
                           f"  found {self._metrics['targets_found']}/{self._metrics['targets_total']}",
                     t_s=self._elapsed)

    def close(self) -> None:
        self._close_viewer()
        super().close()
