"""What SearchEnv and MultiSearchEnv share besides the flight model (:mod:`ipp_gym.flight`):
the scenario and its instances, reset options, action checks and the observation's pieces."""

from __future__ import annotations

import copy

import warnings
from dataclasses import dataclass

import numpy as np

from ipp_gym._numpy import clip
from ipp_gym.config import ScenarioConfig, load_scenario, with_overrides
from ipp_gym.maps import GP_DTYPES, BeliefMap
from ipp_gym.envs.rewards import REWARDS, Reward, make_reward
from ipp_gym.scenario import Instance, build
from ipp_gym.envs.fusion import fuse_plain, fuse_shots, fuse_team_shots  # noqa: F401  (their old home)

__all__ = ["ScenarioSource", "config_with_options", "validate_action", "fuse_shots", "fuse_team_shots",
           "belief_image", "normalise_pose", "EnvOptions", "CONTACT_MODES", "CONTACT_RULES", "ContactRule",
           "REWARD_KINDS", "BUDGET_ENDS", "OBSERVATION_KINDS", "ACTION_FRAMES",
           "fuse_plain", "flat_observation", "Rendering"]

#: what a contact does: ``terminate`` (the thesis: the episode ends at the contact, with the
#: collision penalty) or ``stop`` (the leg is cut just before the contact, the UAV hovers
#: ``contact_hover_s`` there with its camera on, takes ``contact_penalty``, and flies on).
CONTACT_MODES = ("terminate", "stop")
#: the reward kinds built in (:data:`ipp_gym.envs.rewards.REWARDS` holds them and any a user
#: registers): ``thesis`` (5.1, the scenario objective's information and collision penalty
#: per second of flight), ``normalised`` (the fraction of the prior's total uncertainty the
#: step removed, minus ``contact_penalty`` per contact: an episode's sum lies in [-k·p, 1]),
#: ``search`` (people found, false alarms, RSE drop, contacts, time: the scenario's ``reward``
#: weights; the learnable ids' since issue 26).
REWARD_KINDS = ("thesis", "normalised", "search")
#: what a spent budget is: ``truncated`` (the ids registered before issue 26) or ``terminated``
#: (the remaining budget is in the observation, so nothing lies beyond it: a learner must not
#: bootstrap there, as SB3 does on ``truncated``).
BUDGET_ENDS = ("truncated", "terminated")


@dataclass(frozen=True)
class ContactRule:
    """What a contact does to the episode: end it (``terminates``) or cut the leg and hover
    ``contact_hover_s`` before flying on (``hovers``)."""

    terminates: bool
    hovers: bool


#: :data:`CONTACT_MODES`' rules, by name
CONTACT_RULES = {"terminate": ContactRule(terminates=True, hovers=False),
                 "stop": ContactRule(terminates=False, hovers=True)}
#: how an action's x and y are read (the env option ``action_frame``): ``absolute`` — a
#: point of the field, ``low + (a + 1) / 2 · (high − low)``; ``relative`` — a displacement
#: from the previous waypoint (the UAV for the first), ``a · (high − low)``, the result
#: clipped to ``low``/``high``, so every reachable point is one action away from anywhere.
#: z is absolute in both (the flight height is the detector's trade-off, not a move).
ACTION_FRAMES = ("absolute", "relative")
#: the observation: ``dict`` (belief image, pose, budget, ...) or ``box`` (one flat float32
#: vector in [-1, 1]: the image / 255 then the rest, for MLP policies and MARL wrappers).
OBSERVATION_KINDS = ("dict", "box")


@dataclass(frozen=True)
class EnvOptions:
    """How an env treats contacts, what it rewards and what it shows (both envs take these
    as keyword arguments; :meth:`from_kwargs` checks them and names the bad one).

    Attributes:
        contact: one of :data:`CONTACT_MODES` (default ``terminate``, the thesis).
        contact_hover_s: [s] the hover after a cut leg (``stop``), > 0: the clock and the
            budget advance by it, so pressing against a wall still spends the budget.
        contact_penalty: the ``normalised`` reward's cost of one contact, >= 0.
        reward: a reward kind of :data:`ipp_gym.envs.rewards.REWARDS` (built in: :data:`REWARD_KINDS`;
            default ``thesis``).
        reward_weights: the weighted kinds' term weights by name (``normalised``: over
            ``{information: 1, contact: contact_penalty}``; ``search``: over the scenario's
            ``reward`` section), None for the kind's own.
        budget_end: one of :data:`BUDGET_ENDS` (default ``truncated``; the learnable ids since
            issue 26: ``terminated``).
        min_leg_m: [m] the shortest leg (default 0: any): an action whose waypoints lie closer
            to the UAV than this along the leg is pushed out to this length
            (:meth:`~ipp_gym.envs.search.WaypointMapping.with_min_leg`), so a policy pointing
            where it already is cannot spin through steps of a tenth of a second.
        action_frame: how an action's x and y are read, one of
            :data:`ACTION_FRAMES`: ``absolute`` (default: a point of the
            field) or ``relative`` (a displacement from the UAV, scaled so that every point of
            the field is one action away; ``SearchSafeProcedural-v1``). z is absolute in both.
        observation: one of :data:`OBSERVATION_KINDS` (default ``dict``).
        trace_info: put the step's variable-length ``path`` and ``shot_poses`` in the info
            (off by default: every info value then has a fixed shape, as Gymnasium's vector
            envs need; the env's ``path`` and ``shot_poses`` properties always have them).
        blas_threads: the most BLAS threads the env's process uses (None, the class
            default, leaves the process alone; the learnable ids and ``multi_search_v0``
            set 1). Applied when the env is made and at every reset (a check
            of about a microsecond): a process running more BLAS threads is set down to
            this many, process-wide (numpy's and scipy's OpenBLAS, through threadpoolctl).
            One is the fast choice wherever anything else runs beside the env (a policy,
            other envs, a vector env's workers): OpenBLAS threads that find their cores
            busy spin, and on this project's 2-core machines one GP update took 400 ms with
            2 threads against 20 ms with 1; on an idle machine two threads run the GP env
            about 1.4 times faster than one. Set once, not per step: switching OpenBLAS's
            threads around every step cost a fifth of the GP env's throughput.
        gp_dtype: the GP map's covariance precision for every episode, ``"float64"`` or
            ``"float32"`` (None, the default, keeps the scenario's ``map.gp.dtype``,
            float64 unless a scenario says otherwise). Set over the scenario, its
            ``overrides`` and any reset option; no effect on an occupancy grid. The
            learnable ``-v1`` GP ids set float32 (an update about twice as fast).
        scenario_pin: scenario sections imposed on every episode, over the scenario, its
            ``overrides`` and any reset option (None: none). The ids registered before the
            object-level detector pin :data:`ipp_gym.PRE_DETECTOR_PIN` (the per-cell detector and
            the released code's height weighting), so they stay what they were, bit for bit.
    """

    contact: str = "terminate"
    contact_hover_s: float = 1.0
    contact_penalty: float = 0.05
    reward: str = "thesis"
    observation: str = "dict"
    trace_info: bool = False
    blas_threads: int | None = None
    gp_dtype: str | None = None
    scenario_pin: dict | None = None
    reward_weights: dict | None = None
    budget_end: str = "truncated"
    min_leg_m: float = 0.0
    action_frame: str = "absolute"

    def __post_init__(self) -> None:
        for name, allowed in (("contact", CONTACT_MODES), ("observation", OBSERVATION_KINDS),
                              ("budget_end", BUDGET_ENDS), ("action_frame", ACTION_FRAMES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {list(allowed)}, got {getattr(self, name)!r}")
        if not isinstance(self.reward, str) or self.reward not in REWARDS.names():
            raise ValueError(f"reward must be one of {list(REWARDS.names())}, got {self.reward!r}")
        if self.reward_weights is not None:
            if not isinstance(self.reward_weights, dict):
                raise ValueError(f"reward_weights must be a mapping of term names to weights or None, "
                                 f"got {self.reward_weights!r}")
            make_reward(self.reward, {}, self.reward_weights, self.contact_penalty)  # names a bad term or weight
        m = self.min_leg_m
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not np.isfinite(m) or m < 0:
            raise ValueError(f"min_leg_m must be a finite number >= 0 [m], got {m!r}")
        h = self.contact_hover_s
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not np.isfinite(h) or h <= 0:
            raise ValueError(f"contact_hover_s must be a finite number > 0 [s], got {h!r}")
        p = self.contact_penalty
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not np.isfinite(p) or p < 0:
            raise ValueError(f"contact_penalty must be a finite number >= 0, got {p!r}")
        if not isinstance(self.trace_info, bool):
            raise ValueError(f"trace_info must be True or False, got {self.trace_info!r}")
        b = self.blas_threads
        if b is not None and (isinstance(b, bool) or not isinstance(b, int) or b < 1):
            raise ValueError(f"blas_threads must be a positive integer or None, got {b!r}")
        if self.gp_dtype is not None and self.gp_dtype not in GP_DTYPES:
            raise ValueError(f"gp_dtype must be one of {list(GP_DTYPES)} or None, got {self.gp_dtype!r}")
        if self.scenario_pin is not None and not isinstance(self.scenario_pin, dict):
            raise ValueError(f"scenario_pin must be a mapping of scenario sections or None, got {self.scenario_pin!r}")

    @property
    def fixed_overrides(self) -> dict:
        """The scenario overrides these options impose on every episode (``scenario_pin``,
        then ``gp_dtype``)."""
        out = copy.deepcopy(self.scenario_pin) if self.scenario_pin else {}
        if self.gp_dtype is not None:
            out.setdefault("map", {}).setdefault("gp", {})["dtype"] = self.gp_dtype
        return out

    def apply_blas_threads(self) -> None:
        """Cap the process's BLAS threads at :attr:`blas_threads` (see there)."""
        cap_blas_threads(self.blas_threads)

    @property
    def contact_rule(self) -> ContactRule:
        """What a contact does (:data:`CONTACT_RULES` of :attr:`contact`)."""
        return CONTACT_RULES[self.contact]

    def make_reward(self, cfg: ScenarioConfig) -> Reward:
        """This env's reward kind for an episode of ``cfg`` (its ``reward`` section weighs ``search``)."""
        return make_reward(self.reward, cfg.reward.model_dump(), self.reward_weights, self.contact_penalty)

    @property
    def reward_terms(self) -> tuple[str, ...]:
        """The names of ``info["reward_terms"]`` under the default scenario weights (the same every step)."""
        return make_reward(self.reward, ScenarioConfig.model_fields["reward"].default.model_dump(),
                           self.reward_weights, self.contact_penalty).terms

    def zero_terms(self) -> dict:
        return {k: 0.0 for k in self.reward_terms}


class ScenarioSource:
    """An env's scenario (name, YAML path or config, with ``overrides`` merged on) and the
    instances it builds: a fixed world is built once per config and reused (the last one
    is cached), a random one (random obstacles or targets) is drawn from the episode's RNG.

    ``fixed`` overrides (an env option's, e.g. ``gp_dtype``) are applied over the scenario,
    its ``overrides`` and every episode's reset options.

    Attributes:
        base: the env's scenario config, before any reset options.
    """

    def __init__(self, scenario: str | ScenarioConfig, overrides: dict | None = None,
                 fixed: dict | None = None) -> None:
        self._fixed = dict(fixed or {})
        self.base = self._with_fixed(self.resolve(scenario, overrides))
        self._cache: dict = {}

    def _with_fixed(self, cfg: ScenarioConfig) -> ScenarioConfig:
        return with_overrides(cfg, self._fixed) if self._fixed else cfg

    def episode_config(self, options: dict | None) -> ScenarioConfig:
        """The episode's scenario: :func:`config_with_options` of the base, then the fixed
        overrides."""
        return self._with_fixed(config_with_options(self.base, options)) if options else self.base

    @staticmethod
    def resolve(scenario: str | ScenarioConfig, overrides: dict | None = None) -> ScenarioConfig:
        """The config of ``scenario`` with ``overrides`` deep-merged and validated."""
        cfg = scenario if isinstance(scenario, ScenarioConfig) else load_scenario(scenario)
        if overrides:
            cfg = with_overrides(cfg, overrides)
        return cfg

    @staticmethod
    def is_random(cfg: ScenarioConfig) -> bool:
        """Whether ``cfg`` draws anything anew each episode: obstacles, danger zones, the
        start, targets or the people's walks (a scenario that draws only danger zones or its
        start got one world for every seed before issue 30)."""
        return bool(any(g.count for g in cfg.random_obstacle_groups())
                    or (cfg.random_targets and cfg.random_targets.count)
                    or (cfg.random_danger_zones and cfg.random_danger_zones.count)
                    or cfg.random_start is not None
                    or cfg.target_motion is not None)

    def instance(self, cfg: ScenarioConfig, rng: np.random.Generator | None) -> Instance:
        """The instance of ``cfg``: cached for a fixed world; for a random one built from a
        seed drawn from ``rng`` (seed 0 without one)."""
        if not self.is_random(cfg):
            hit = self._cache.get(cfg)
            if hit is None:
                hit = build(cfg, 0)
                self._cache = {cfg: hit}
            return hit
        seed = int(rng.integers(2**63)) if rng is not None else 0
        return build(cfg, seed)


def config_with_options(base: ScenarioConfig, options: dict | None) -> ScenarioConfig:
    """The episode's scenario: ``options["scenario"]`` (a name, path or config) replaces the
    base, ``options["overrides"]`` and any top-level scenario section (``flight``, ``map``,
    ...) are deep-merged onto it and validated. Other keys are not the env's: they are
    ignored with a warning naming them (Gymnasium and PettingZoo leave options to the env)."""
    if options is None:
        return base
    if not isinstance(options, dict):
        raise ValueError(f"reset options must be a mapping (e.g. {{'overrides': {{...}}}}) or None, "
                         f"got {type(options).__name__}: {options!r}"[:300])
    if not options:
        return base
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


def validate_action(action, shape: tuple, who: str = "action") -> tuple[np.ndarray, bool]:
    """The action clipped to [-1, 1] and whether it had to be; ValueError (naming ``who``)
    for a non-numeric (strings, complex numbers), wrongly shaped, NaN or infinite action."""
    raw = np.asarray(action) if not isinstance(action, np.ndarray) else action
    if raw.dtype.kind not in "biuf":  # bool, ints, floats: complex or objects would be cast with a warning
        if raw.dtype.kind == "c":
            raise ValueError(f"{who} must be real, got a complex array {action!r}")
        if raw.dtype.kind != "O":
            raise ValueError(f"{who} must be a numeric array of shape {shape}, got {action!r}")
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{who} must be a numeric array of shape {shape}, got {action!r}") from exc
    if a.shape != tuple(shape):
        raise ValueError(f"{who} must have shape {tuple(shape)}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{who} must be finite, got {a.tolist()}")
    return clip(a, -1.0, 1.0), bool((a < -1.0).any() or (a > 1.0).any())


_BLAS_LIBS = None


def cap_blas_threads(threads: int | None) -> None:
    """Set every loaded BLAS (numpy's, scipy's) that runs more than ``threads`` threads down
    to ``threads``, process-wide; None does nothing. The libraries are looked up once
    (threadpoolctl), after scipy has loaded its own."""
    global _BLAS_LIBS
    if threads is None:
        return
    if _BLAS_LIBS is None:
        import scipy.linalg  # noqa: F401  (load scipy's BLAS before threadpoolctl looks)
        from threadpoolctl import ThreadpoolController

        _BLAS_LIBS = ThreadpoolController().select(user_api="blas").lib_controllers
    for lib in _BLAS_LIBS:
        if lib.get_num_threads() > threads:
            lib.set_num_threads(threads)


def flat_observation(obs: dict) -> np.ndarray:
    """The ``box`` observation: the belief image / 255, then the other entries in the
    dict's order, as one float32 vector in [-1, 1]."""
    parts = [np.asarray(obs["belief"], dtype=np.float32).reshape(-1) / np.float32(255.0)]
    parts += [np.asarray(v, dtype=np.float32).reshape(-1) for k, v in obs.items() if k != "belief"]
    return np.concatenate(parts)


def belief_image(belief: BeliefMap, inst: Instance, unc_scale: float, known: np.ndarray | None = None) -> np.ndarray:
    """The observation's uint8 (ny, nx, 3) image: mean, normalised uncertainty, obstacle mask
    (or ``known``, a uint8 (ny, nx) image of the known map, where obstacles are found in flight)."""
    mean = clip(belief.mean_image(), 0.0, 1.0)
    unc = clip(belief.uncertainty_image() / unc_scale, 0.0, 1.0)
    out = np.empty(mean.shape + (3,), dtype=np.uint8)
    out[..., 0] = np.rint(mean * 255.0)  # np.round(x) with no decimals is rint
    out[..., 1] = np.rint(unc * 255.0)
    out[..., 2] = _mask_channel(inst) if known is None else known
    return out


def _mask_channel(inst: Instance) -> np.ndarray:
    """The image's obstacle channel (255 under buildings), once per instance."""
    hit = inst.__dict__.get("_mask_channel")
    if hit is None:
        hit = np.round(inst.grid.to_image(inst.obstacle_mask).astype(float) * 255.0).astype(np.uint8)
        inst.__dict__["_mask_channel"] = hit
    return hit


def normalise_pose(position, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    pos = np.asarray(position, dtype=float)
    return clip(2.0 * (pos - lo) / (hi - lo) - 1.0, -1.0, 1.0).astype(np.float32)


class Rendering:
    """``render()`` for both envs: ``rgb_array`` returns the env's :meth:`_frame` (the
    OpenCV frame of :func:`ipp_gym.render.frame`), ``human`` shows it in a matplotlib
    window (:class:`ipp_gym.render.HumanViewer`) at every reset and step and returns None.
    A subclass sets ``render_mode`` and ``_viewer = None`` and defines ``_frame()``."""

    _viewer = None

    def render(self):
        if self.render_mode is None:
            return None
        if self._belief is None:
            raise RuntimeError("call reset() before render()")
        if self.render_mode == "human":
            self._render_human()
            return None
        return self._frame()

    def _render_human(self) -> None:
        if self.render_mode != "human":
            return
        from ipp_gym.render import HumanViewer

        if self._viewer is None:
            self._viewer = HumanViewer(f"ipp-gym: {self._instance.config.name}", self.metadata["render_fps"])
        self._viewer.show(self._frame())

    def _close_viewer(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_viewer"] = None  # a window does not travel
        return state
