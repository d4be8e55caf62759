"""SearchEnv: one UAV searching a field for targets (Gymnasium).

The env composes the core models; ``step`` only orchestrates: validate the action, map it
to waypoints, build the minimum-snap plan, cut it at the budget and at the first contact,
take the shots along the flown part, fuse them, and report reward terms, metrics and the
path. Every piece lives in a module of its own (``trajectory``, ``sensors``, ``maps``,
``objectives``, ``metrics``, ``scenario``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ipp_gym.config import ScenarioConfig, load_scenario, with_overrides
from ipp_gym.grid import Grid
from ipp_gym.maps import BeliefMap, GaussianProcessMap
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance, build
from ipp_gym.sensors import Sensor, Shot
from ipp_gym.trajectory import State, Trajectory, first_contact
from ipp_gym.world import World

__all__ = ["SearchEnv", "PlanningContext", "WaypointMapping"]

#: [m] waypoints keep this far inside the flight band, so a plan's overshoot between
#: waypoints does not leave it and a plan ending on the band's edge can start the next.
BAND_MARGIN_M = 0.05
#: [m] extra distance from the walls, beyond the UAV radius, of the action's box.
WALL_MARGIN_M = 0.1
#: [s] sampling step of the contact check along a plan (Alg. 4).
CONTACT_DT_S = 0.05
#: [s] a plan cut short within its first second is charged as one second (5.1's division).
MIN_CHARGED_TIME_S = 1.0


@dataclass(frozen=True)
class WaypointMapping:
    """The affine map between the normalised action box [-1, 1]^3 and the flyable volume.

    ``waypoint = low + (a + 1) / 2 · (high − low)`` per axis, with ``low``/``high`` the field
    shrunk by the UAV radius + ``WALL_MARGIN_M`` in x and y, and the flight band shrunk by
    ``BAND_MARGIN_M`` in z.
    """

    low: np.ndarray
    high: np.ndarray

    @classmethod
    def for_world(cls, world: World) -> "WaypointMapping":
        b = world.bounds
        m = world.uav_radius + WALL_MARGIN_M
        low = np.array([b.x_min + m, b.y_min + m, world.min_height + BAND_MARGIN_M])
        high = np.array([b.x_max - m, b.y_max - m, world.max_height - BAND_MARGIN_M])
        return cls(low, high)

    def to_waypoints(self, action: np.ndarray) -> np.ndarray:
        a = np.asarray(action, dtype=float).reshape(-1, 3)
        return self.low + (a + 1.0) / 2.0 * (self.high - self.low)

    def to_action(self, waypoints: np.ndarray) -> np.ndarray:
        w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
        return (2.0 * (w - self.low) / (self.high - self.low) - 1.0).reshape(-1).astype(np.float32)


@dataclass(frozen=True)
class PlanningContext:
    """What a model-based planner may know, from ``env.unwrapped.planning_context()``.

    The belief is a copy: change it freely, the env's is untouched. ``plan`` and ``shots``
    give exactly the trajectory and the looks the env would fly and take for a set of
    waypoints, so a planner scores the same thing the env executes.

    Attributes:
        world, grid, sensor, objective: the scenario's models.
        belief: a copy of the current belief map.
        state: the UAV's state (position, velocity, ...) at the start of the next plan.
        remaining_s: flight time left [s]; elapsed_s: flown so far [s].
        sensor_phase_s: time since the last shot [s] (shots stay periodic across plans).
        n_waypoints: waypoints per action; speed_mps, accel_mps2: the plan's references.
        mapping: the action ↔ waypoint map.
        obstacle_mask: cells under buildings (never measured).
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

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.state.position)

    def plan(self, waypoints: np.ndarray) -> Trajectory:
        """The minimum-snap trajectory from the current state through ``waypoints`` (K, 3)."""
        return Trajectory.through(self.state, np.asarray(waypoints, dtype=float).reshape(-1, 3),
                                  self.speed_mps, self.accel_mps2)

    def shot_times(self, traj: Trajectory) -> np.ndarray:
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
        return first_contact(traj, self.world.signed_distance, self.world.uav_radius, CONTACT_DT_S,
                             z_min=self.world.min_height, z_max=self.world.max_height)

    def clearance(self, traj: Trajectory) -> np.ndarray:
        """Signed clearance of ``traj``'s samples (every 0.05 s): the world's distance field,
        with leaving the flight band counted like touching (below the UAV radius)."""
        _, pts = traj.sample(CONTACT_DT_S)
        d = self.world.signed_distance(pts)
        r = self.world.uav_radius
        band = np.minimum(pts[:, 2] - self.world.min_height, self.world.max_height - pts[:, 2]) + r
        return np.minimum(d, band)


def validate_action(action, shape: tuple, who: str = "action") -> tuple[np.ndarray, bool]:
    """The action clipped to [-1, 1] and whether it had to be; ValueError (naming ``who``)
    for a non-numeric, wrongly shaped, NaN or infinite action."""
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{who} must be a numeric array of shape {shape}, got {action!r}") from exc
    if a.shape != tuple(shape):
        raise ValueError(f"{who} must have shape {tuple(shape)}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{who} must be finite, got {a.tolist()}")
    return np.clip(a, -1.0, 1.0), bool(np.any(a < -1.0) or np.any(a > 1.0))


def config_with_options(base: ScenarioConfig, options: dict | None) -> ScenarioConfig:
    """The episode's scenario: ``options["scenario"]`` (a name, path or config) replaces the
    base, ``options["overrides"]`` and any top-level scenario section (``flight``, ``map``,
    ...) are deep-merged onto it and validated. Other keys are not the env's: they are
    ignored with a warning naming them (Gymnasium and PettingZoo leave options to the env)."""
    if not options:
        return base
    import warnings

    opts = dict(options)
    cfg = base
    if "scenario" in opts:
        scen = opts.pop("scenario")
        cfg = scen if isinstance(scen, ScenarioConfig) else load_scenario(scen)
    merged: dict = {}
    extra = opts.pop("overrides", None)
    sections = set(ScenarioConfig.model_fields)
    unknown = sorted(str(k) for k in opts if str(k).split(".")[0] not in sections)
    if unknown:
        warnings.warn(f"reset options {unknown} are not scenario sections and were ignored "
                      f"(use 'scenario', 'overrides' or one of {sorted(sections)})", stacklevel=3)
    merged.update({k: v for k, v in opts.items() if str(k).split(".")[0] in sections})
    if extra:
        if not isinstance(extra, dict):
            raise ValueError(f"reset option 'overrides' must be a mapping, got {type(extra).__name__}")
        merged = {**merged, **extra}
    return with_overrides(cfg, merged) if merged else cfg


def fuse_shots(objective: Objective, belief: BeliefMap, shots: list[Shot], inst: Instance,
               rng: np.random.Generator) -> float:
    """Simulate and fuse ``shots`` in order; return their information under ``objective``
    on the belief before them. For variance reduction that is the realised trace drop,
    summed shot by shot (equal to the predicted one: a GP's covariance update ignores the
    readings); for the others, the objective's prediction for the shots jointly."""
    info = 0.0 if objective.kind == "variance" else objective.information(belief, shots)
    for shot in shots:
        before = belief.total_uncertainty() if objective.kind == "variance" else 0.0
        belief.update(inst.sensor.measure(shot, inst.truth, rng))
        if objective.kind == "variance":
            info += before - belief.total_uncertainty()
    return float(info)


def belief_image(belief: BeliefMap, inst: Instance, unc_scale: float) -> np.ndarray:
    """The observation's uint8 (ny, nx, 3) image: mean, normalised uncertainty, obstacle mask."""
    mean = np.clip(belief.mean_image(), 0.0, 1.0)
    unc = np.clip(belief.uncertainty_image() / unc_scale, 0.0, 1.0)
    mask = inst.grid.to_image(inst.obstacle_mask).astype(float)
    return np.round(np.stack([mean, unc, mask], axis=-1) * 255.0).astype(np.uint8)


def normalise_pose(position, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    pos = np.asarray(position, dtype=float)
    return np.clip(2.0 * (pos - lo) / (hi - lo) - 1.0, -1.0, 1.0).astype(np.float32)


def uncertainty_scale(belief: BeliefMap) -> float:
    """What the uncertainty channel is divided by: the GP's prior signal variance, ln 2 for an OG."""
    return belief.signal_var if isinstance(belief, GaussianProcessMap) else float(np.log(2.0))


class SearchEnv(gym.Env):
    """UAV target search by informative path planning (thesis ch. 3–6).

    Version history:
        v0: first release.

    Args:
        scenario: a scenario name from ``configs/scenarios``, a YAML path, or a
            :class:`~ipp_gym.config.ScenarioConfig` (default ``people_one_side``).
        n_waypoints: waypoints per action, after the current pose (default 2: the thesis's
            3 control points; 1 is the single-waypoint variant for RL).
        overrides: nested dict merged onto the scenario (e.g. ``{"flight": {"budget_s": 60}}``).
        render_mode: ``"rgb_array"`` or None.

    Action space:
        ``Box(-1, 1, (3·n_waypoints,), float32)``: the waypoints (x, y, z) of the next plan,
        each axis mapped affinely onto the flyable volume (see :class:`WaypointMapping`):
        x and y span the field less the UAV radius + 0.1 m, z the flight band less 0.05 m.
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

    Reward (thesis 5.1), every term by name in ``info["reward_terms"]``:
        ``(k1·information + k2·collision) / flight_time`` with k1, k2 = the scenario's
        ``objective.info_weight`` and ``penalty_weight``, ``flight_time`` the plan's flown
        time [s] (at least 1 s, so a plan cut at contact at once is not divided by ~0), and
        without the division if ``objective.per_second`` is false.
        ``information``: the scenario objective's gain of the shots actually taken, on the
        belief before them: variance reduction tr(P) − tr(P⁺) (GP; exact, the covariance
        update does not depend on the readings), predicted entropy reduction (OG), or the
        acquisition view with height weighting. ``collision``: the hard (3.7) or logistic
        (3.8) penalty of the flown samples' clearance (≤ 0).

    Episode end:
        terminated — the plan touched an obstacle, the ground, a wall or left the flight
        band (checked every 0.05 s along the plan, Alg. 4): the UAV stops at the contact
        point (nothing passes through walls) and takes the penalty.
        truncated — the flight-time budget is spent (the plan is flown up to it).

    Info:
        ``reward_terms``; the map metrics (``rse``, ``trace``, ``entropy``,
        ``targets_found``, ``targets_total``, ``precision``, ``recall``) after the step;
        ``collisions``; ``elapsed_s``, ``remaining_s``; ``path`` — this step's flown
        positions (every 0.5 s and the end); ``shot_poses`` — this step's measurement
        poses; ``action_clipped``; ``waypoints``.

    Planning context:
        ``env.unwrapped.planning_context()`` returns a :class:`PlanningContext` (or
        ``env.get_wrapper_attr("planning_context")()`` through wrappers).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, scenario: str | ScenarioConfig = "people_one_side", n_waypoints: int = 2,
                 overrides: dict | None = None, render_mode: str | None = None) -> None:
        if int(n_waypoints) != n_waypoints or n_waypoints < 1:
            raise ValueError(f"n_waypoints must be a positive integer, got {n_waypoints!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.n_waypoints = int(n_waypoints)
        self.render_mode = render_mode
        self._base_config = self._resolve(scenario, overrides)
        self._config = self._base_config
        self._cache: dict = {}
        self._instance = self._instance_for(self._config, None)
        self._define_spaces()
        self._belief: BeliefMap | None = None

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _resolve(scenario, overrides) -> ScenarioConfig:
        cfg = scenario if isinstance(scenario, ScenarioConfig) else load_scenario(scenario)
        if overrides:
            cfg = with_overrides(cfg, overrides)
        return cfg

    def _is_random(self, cfg: ScenarioConfig) -> bool:
        return bool((cfg.random_obstacles and cfg.random_obstacles.count) or (cfg.random_targets and cfg.random_targets.count))

    def _instance_for(self, cfg: ScenarioConfig, rng: np.random.Generator | None) -> Instance:
        if not self._is_random(cfg):
            hit = self._cache.get(cfg)
            if hit is None:
                hit = build(cfg, 0)
                self._cache = {cfg: hit}
            return hit
        seed = int(rng.integers(2**63)) if rng is not None else 0
        return build(cfg, seed)

    def _define_spaces(self) -> None:
        inst = self._instance
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3 * self.n_waypoints,), dtype=np.float32)
        ny, nx = inst.grid.shape
        self.observation_space = spaces.Dict({
            "belief": spaces.Box(0, 255, shape=(ny, nx, 3), dtype=np.uint8),
            "pose": spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32),
            "budget": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
        })
        self._mapping = WaypointMapping.for_world(inst.world)
        self._objective = Objective.from_config(inst.config.objective)
        b = inst.world.bounds
        self._pose_lo = np.array([b.x_min, b.y_min, inst.world.min_height])
        self._pose_hi = np.array([b.x_max, b.y_max, inst.world.max_height])

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options`` may hold ``scenario`` (name, path or config),
        ``overrides`` (a nested dict) and scenario sections to override (deep-merged,
        validated), e.g. ``{"flight": {"budget_s": 60}}``; they last for this episode only
        (see :func:`config_with_options`). The grid shape must stay that of the env's spaces."""
        super().reset(seed=seed)
        cfg = config_with_options(self._base_config, options)
        self._config = cfg
        inst = self._instance_for(cfg, self.np_random)
        if inst.grid.shape != self._instance.grid.shape:
            raise ValueError(
                f"reset options change the grid from {self._instance.grid.shape} to {inst.grid.shape}; "
                "the observation space is fixed at construction: make a new env for another field"
            )
        self._instance = inst
        self._define_spaces()
        self._belief = inst.new_belief()
        self._state = State(position=inst.start.copy())
        self._elapsed = 0.0
        self._phase = 0.0
        self._collisions = 0
        self._done = False
        self._path = [inst.start.copy()]
        self._shot_poses: list[np.ndarray] = []
        self._unc_scale = uncertainty_scale(self._belief)
        self._metrics = inst.metrics(self._belief)
        info = {**self._metrics, "collisions": 0, "elapsed_s": 0.0, "remaining_s": inst.budget_s,
                "path": inst.start[None, :].copy(), "shot_poses": np.zeros((0, 3)), "action_clipped": False,
                "waypoints": np.zeros((0, 3)), "reward_terms": {"information": 0.0, "collision": 0.0, "flight_time": 0.0}}
        return self._observe(), info

    def _validate(self, action) -> tuple[np.ndarray, bool]:
        return validate_action(action, self.action_space.shape)

    def step(self, action):
        if self._belief is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended; call reset()")
        a, clipped = self._validate(action)
        inst = self._instance
        waypoints = self._mapping.to_waypoints(a)
        remaining = inst.budget_s - self._elapsed

        traj = Trajectory.through(self._state, waypoints, inst.config.flight.speed_mps,
                                  inst.config.flight.accel_mps2)
        t_fly = min(traj.duration, remaining)
        truncated = traj.duration >= remaining - 1e-9
        flown = traj.truncated(t_fly)
        t_contact = first_contact(flown, inst.world.signed_distance, inst.world.uav_radius, CONTACT_DT_S,
                                  z_min=inst.world.min_height, z_max=inst.world.max_height)
        terminated = t_contact is not None
        if terminated:
            t_fly = max(t_contact - 1e-3, 0.0)
            truncated = False
            _, samples = flown.sample(CONTACT_DT_S)
            clearance = inst.world.signed_distance(samples[: max(2, int(np.ceil(t_contact / CONTACT_DT_S)) + 1)])
            flown = flown.truncated(t_fly)
        else:
            clearance = inst.world.signed_distance(flown.sample(CONTACT_DT_S)[1])

        times, next_phase = flown.measurement_times(inst.sensor.frequency_hz, self._phase)
        poses = np.atleast_2d(flown.position(times)) if times.size else np.zeros((0, 3))
        shots = [inst.sensor.shot(p, inst.grid, inst.world, inst.obstacle_mask) for p in poses]

        # information of the shots on the belief before them, then fuse the readings
        info_gain = fuse_shots(self._objective, self._belief, shots, inst, self.np_random)
        collision = self._objective.collision(clearance, inst.world.uav_radius)
        if terminated:
            collision = min(collision, -1.0) if self._objective.penalty == "hard" else collision
        charged = max(t_fly, MIN_CHARGED_TIME_S)
        reward = self._objective.combine(info_gain, collision, charged)

        self._elapsed += t_fly
        self._phase = next_phase
        # Plans end at rest (velocity, acceleration and jerk fixed to zero; the end snap is
        # free in the optimisation and carrying it into the next plan would bend that plan),
        # so the next plan starts from rest at the end point. A plan cut short (contact or
        # budget) ends the episode.
        self._state = State(position=flown.position(t_fly))
        if terminated:
            self._collisions += 1
        self._done = terminated or truncated
        step_times = np.unique(np.concatenate([np.arange(0.0, t_fly, 0.5), [t_fly]]))
        step_path = np.atleast_2d(flown.position(step_times))
        self._path.extend(step_path[1:])
        self._shot_poses.extend(poses)
        self._metrics = inst.metrics(self._belief)
        info = {
            **self._metrics,
            "collisions": self._collisions,
            "elapsed_s": self._elapsed,
            "remaining_s": max(inst.budget_s - self._elapsed, 0.0),
            "path": step_path,
            "shot_poses": poses,
            "action_clipped": clipped,
            "waypoints": waypoints,
            "reward_terms": {"information": float(info_gain), "collision": float(collision),
                             "flight_time": float(t_fly)},
        }
        return self._observe(), float(reward), bool(terminated), bool(truncated), info

    # ------------------------------------------------------------------ views
    def _observe(self) -> dict:
        inst = self._instance
        budget = np.clip((inst.budget_s - self._elapsed) / inst.budget_s, 0.0, 1.0)
        return {
            "belief": belief_image(self._belief, inst, self._unc_scale),
            "pose": normalise_pose(self._state.position, self._pose_lo, self._pose_hi),
            "budget": np.array([budget], dtype=np.float32),
        }

    def planning_context(self) -> PlanningContext:
        """A read-only view of the episode for model-based planners (see the class doc)."""
        if self._belief is None:
            raise RuntimeError("call reset() before planning_context()")
        inst = self._instance
        return PlanningContext(
            world=inst.world, grid=inst.grid, sensor=inst.sensor, objective=self._objective,
            belief=self._belief.copy(), state=self._state,
            remaining_s=max(inst.budget_s - self._elapsed, 0.0), elapsed_s=self._elapsed,
            sensor_phase_s=self._phase, n_waypoints=self.n_waypoints,
            speed_mps=inst.config.flight.speed_mps, accel_mps2=inst.config.flight.accel_mps2,
            mapping=self._mapping, obstacle_mask=inst.obstacle_mask,
        )

    @property
    def instance(self) -> Instance:
        """The episode's world, grid, truth and sensor (read them, don't change them)."""
        return self._instance

    @property
    def path(self) -> np.ndarray:
        return np.array(self._path)

    @property
    def shot_poses(self) -> np.ndarray:
        return np.array(self._shot_poses).reshape(-1, 3)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._belief is None:
            raise RuntimeError("call reset() before render()")
        from ipp_gym.render import figure_to_rgb, search_figure

        return figure_to_rgb(search_figure(self._instance, self._belief, self.path, self.shot_poses,
                                           title=f"{self._instance.config.name}: t = {self._elapsed:.1f} s, "
                                                 f"RSE {self._metrics['rse']:.2f}"))
