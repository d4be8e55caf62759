"""What SearchEnv and MultiSearchEnv share besides the flight model (:mod:`ipp_gym.flight`):
the scenario and its instances, reset options, action checks and the observation's pieces."""

from __future__ import annotations

import warnings

import numpy as np

from ipp_gym.config import ScenarioConfig, load_scenario, with_overrides
from ipp_gym.maps import BeliefMap
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance, build
from ipp_gym.sensors import Shot

__all__ = ["ScenarioSource", "config_with_options", "validate_action", "fuse_shots", "fuse_team_shots",
           "belief_image", "normalise_pose"]


class ScenarioSource:
    """An env's scenario (name, YAML path or config, with ``overrides`` merged on) and the
    instances it builds: a fixed world is built once per config and reused (the last one
    is cached), a random one (random obstacles or targets) is drawn from the episode's RNG.

    Attributes:
        base: the env's scenario config, before any reset options.
    """

    def __init__(self, scenario: str | ScenarioConfig, overrides: dict | None = None) -> None:
        self.base = self.resolve(scenario, overrides)
        self._cache: dict = {}

    @staticmethod
    def resolve(scenario: str | ScenarioConfig, overrides: dict | None = None) -> ScenarioConfig:
        """The config of ``scenario`` with ``overrides`` deep-merged and validated."""
        cfg = scenario if isinstance(scenario, ScenarioConfig) else load_scenario(scenario)
        if overrides:
            cfg = with_overrides(cfg, overrides)
        return cfg

    @staticmethod
    def is_random(cfg: ScenarioConfig) -> bool:
        """Whether ``cfg`` draws its obstacles or targets anew each episode."""
        return bool((cfg.random_obstacles and cfg.random_obstacles.count)
                    or (cfg.random_targets and cfg.random_targets.count))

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


def fuse_team_shots(objective: Objective, belief: BeliefMap, shots: dict, timeline: list, inst: Instance,
                    rng: np.random.Generator) -> dict:
    """Simulate and fuse the shots of ``timeline`` (``(owner, shot)`` in the order taken);
    return each owner's information under ``objective`` on the belief before them. For a
    ``realised`` term (variance reduction) that is the realised drop of the belief's total
    uncertainty over its shots (equal to the predicted one: a GP's covariance update ignores
    the readings); for the others, the objective's prediction for ``shots[owner]`` jointly."""
    realised = objective.term.realised
    info = {k: (0.0 if realised else objective.information(belief, s)) for k, s in shots.items()}
    for owner, shot in timeline:
        before = belief.total_uncertainty() if realised else 0.0
        belief.update(inst.sensor.measure(shot, inst.truth, rng))
        if realised:
            info[owner] += before - belief.total_uncertainty()
    return info


def fuse_shots(objective: Objective, belief: BeliefMap, shots: list[Shot], inst: Instance,
               rng: np.random.Generator) -> float:
    """:func:`fuse_team_shots` for one UAV's ``shots`` in order: their information."""
    return float(fuse_team_shots(objective, belief, {0: shots}, [(0, s) for s in shots], inst, rng)[0])


def belief_image(belief: BeliefMap, inst: Instance, unc_scale: float) -> np.ndarray:
    """The observation's uint8 (ny, nx, 3) image: mean, normalised uncertainty, obstacle mask."""
    mean = np.clip(belief.mean_image(), 0.0, 1.0)
    unc = np.clip(belief.uncertainty_image() / unc_scale, 0.0, 1.0)
    mask = inst.grid.to_image(inst.obstacle_mask).astype(float)
    return np.round(np.stack([mean, unc, mask], axis=-1) * 255.0).astype(np.uint8)


def normalise_pose(position, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    pos = np.asarray(position, dtype=float)
    return np.clip(2.0 * (pos - lo) / (hi - lo) - 1.0, -1.0, 1.0).astype(np.float32)
