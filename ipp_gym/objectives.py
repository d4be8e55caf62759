"""What a plan is worth: information, collision penalty and flight time (thesis 5.1–5.8).

The combined objective (5.1) of a plan with information O, collision penalty C ≤ 0 and
flight time t is

    J = (k1·O + k2·C) / t            (``per_second=True``, as 5.1)
    J =  k1·O + k2·C                 (``per_second=False``)

with k1 = ``info_weight`` and k2 = ``penalty_weight``. Every function here is pure: it
reads a belief map and a plan's shots and clearances, and changes nothing.

Information terms
    ``variance``     tr(P) − tr(P⁺) of the predicted shots on a GP map (5.2), by the
                     trace-only gain of :meth:`GaussianProcessMap.gain`.
    ``entropy``      H(M) − H(M⁺) of the predicted shots on an occupancy grid (5.3).
    ``acquisition``  the acquisition view (5.7) of each shot — the sum of UCB, EI or PI
                     (5.4–5.6) over the cells it sees — weighted by a Gaussian in height
                     (5.8), summed over the plan's shots. The acquisition of shot s uses the
                     variance *after the plan's earlier shots* (a predicted update per shot,
                     as Alg. 5 evaluates viewpoints in sequence), so a plan is not paid twice
                     for the same uncertainty. Cells whose variance is below
                     ``sigma2_cutoff`` contribute nothing (the thesis's "required level of
                     certainty"). EI and PI improve on the map's current maximum mean.

Collision penalties (3.7, 3.8), on the signed distances d of the plan's samples, with r the
UAV radius; a plan's penalty is that of its worst sample:
    ``hard``      0 if d ≥ r else −1.
    ``logistic``  −1 + 0.8·d if d ≤ r else 1/(1 + e^(−10(d − r))) − 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.special import ndtr

from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap
from ipp_gym.sensors import Shot

__all__ = ["Objective", "collision_penalty", "acquisition_values", "height_weight"]

_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)


def collision_penalty(clearance: np.ndarray, radius: float, kind: str = "hard") -> float:
    """The plan's penalty from its samples' signed distances (its worst sample)."""
    d = np.asarray(clearance, dtype=float)
    if d.size == 0:
        return 0.0
    if kind == "hard":
        return -1.0 if np.any(~(d >= radius)) else 0.0
    if kind == "logistic":
        with np.errstate(over="ignore"):
            per = np.where(d <= radius, -1.0 + 0.8 * d, 1.0 / (1.0 + np.exp(-10.0 * (d - radius))) - 1.0)
        per = np.where(np.isnan(d), -1.0, per)
        return float(per.min())
    raise ValueError(f"unknown collision penalty {kind!r}; expected 'hard' or 'logistic'")


def height_weight(h: float, center: float, width: float) -> float:
    """The Gaussian height weighting of 5.8: N(h; center, width²) as a density."""
    return float(_INV_SQRT_2PI / width * np.exp(-0.5 * ((h - center) / width) ** 2))


def acquisition_values(mean: np.ndarray, var: np.ndarray, kind: str, *, kappa: float = 1.0,
                       xi: float = 0.0, best: float = 0.0, cutoff: float = 0.02) -> np.ndarray:
    """UCB (5.6), EI (5.5) or PI (5.4) per cell; zero where var < cutoff."""
    mean = np.asarray(mean, dtype=float)
    var = np.maximum(np.asarray(var, dtype=float), 0.0)
    sd = np.sqrt(var)
    live = var >= cutoff
    if kind == "ucb":
        val = mean + kappa * sd
    elif kind in ("ei", "pi"):
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(sd > 0, (mean - best - xi) / np.where(sd > 0, sd, 1.0), 0.0)
        if kind == "pi":
            val = ndtr(z)
        else:
            val = sd * (z * ndtr(z) + _INV_SQRT_2PI * np.exp(-0.5 * z * z))
    else:
        raise ValueError(f"unknown acquisition {kind!r}; expected 'ucb', 'ei' or 'pi'")
    return np.where(live, val, 0.0)


@dataclass(frozen=True)
class Objective:
    """The combined objective 5.1 and its terms.

    Attributes:
        kind: ``variance`` | ``entropy`` | ``acquisition``.
        acquisition: ``ucb`` | ``ei`` | ``pi`` (for ``kind="acquisition"``).
        kappa: UCB exploration weight.
        xi: EI/PI margin; None = the released code's defaults (−0.1 for PI, 0 for EI).
        sigma2_cutoff: variance below which a cell's acquisition is zero.
        height_center_m, height_width_m: the 5.8 weighting; None switches it off.
        penalty: ``hard`` (3.7) | ``logistic`` (3.8).
        info_weight, penalty_weight: k1 and k2 of 5.1.
        per_second: divide by the flight time (5.1).
    """

    kind: str = "variance"
    acquisition: str = "ucb"
    kappa: float = 1.0
    xi: float | None = None
    sigma2_cutoff: float = 0.02
    height_center_m: float | None = 18.0
    height_width_m: float | None = 7.0
    penalty: str = "hard"
    info_weight: float = 1.0
    penalty_weight: float = 1.0e4
    per_second: bool = True

    def __post_init__(self) -> None:
        if self.kind not in ("variance", "entropy", "acquisition"):
            raise ValueError(f"Objective.kind must be variance, entropy or acquisition, got {self.kind!r}")
        if self.acquisition not in ("ucb", "ei", "pi"):
            raise ValueError(f"Objective.acquisition must be ucb, ei or pi, got {self.acquisition!r}")
        if self.penalty not in ("hard", "logistic"):
            raise ValueError(f"Objective.penalty must be hard or logistic, got {self.penalty!r}")

    @classmethod
    def from_config(cls, cfg) -> "Objective":
        """From a :class:`ipp_gym.config.ObjectiveConfig`."""
        hw = cfg.height_weight
        return cls(
            kind=cfg.type, acquisition=cfg.acquisition, kappa=cfg.kappa, xi=cfg.xi,
            sigma2_cutoff=cfg.sigma2_cutoff,
            height_center_m=None if hw is None else hw.center_m,
            height_width_m=None if hw is None else hw.width_m,
            penalty=cfg.penalty, info_weight=cfg.info_weight, penalty_weight=cfg.penalty_weight,
            per_second=cfg.per_second,
        )

    @property
    def xi_value(self) -> float:
        if self.xi is not None:
            return float(self.xi)
        return -0.1 if self.acquisition == "pi" else 0.0

    # ------------------------------------------------------------------ terms
    def information(self, belief, shots: Sequence[Shot]) -> float:
        """O_informative of the plan's shots on ``belief`` (predicted, no readings)."""
        shots = [s for s in shots if len(s.cells)]
        if not shots:
            return 0.0
        if self.kind == "variance":
            if not isinstance(belief, GaussianProcessMap):
                raise TypeError("the variance objective needs a GP map; use 'entropy' with an occupancy grid")
            return belief.gain(shots)
        if self.kind == "entropy":
            if not isinstance(belief, OccupancyGridMap):
                raise TypeError("the entropy objective needs an occupancy grid; use 'variance' with a GP map")
            return belief.gain(shots)
        return self.acquisition_view(belief, shots)

    def acquisition_view(self, belief, shots: Sequence[Shot]) -> float:
        """Σ over shots of AV_s · w(h_s), each shot's variance after the plan's earlier shots."""
        if isinstance(belief, GaussianProcessMap):
            variances = belief.sequential_variances(shots)
        else:
            # an occupancy grid's cells are Bernoulli: variance p(1 − p) after earlier shots
            work = belief.copy()
            variances = []
            for s in shots:
                p = work.mean[s.cells]
                variances.append(p * (1.0 - p))
                work = work.predicted([s])
        mean = belief.mean
        best = float(mean.max())
        total = 0.0
        for s, var in zip(shots, variances):
            acq = acquisition_values(mean[s.cells], var, self.acquisition, kappa=self.kappa,
                                     xi=self.xi_value, best=best, cutoff=self.sigma2_cutoff)
            w = 1.0 if self.height_center_m is None else height_weight(s.height, self.height_center_m, self.height_width_m)
            total += float(acq.sum()) * w
        return total

    def collision(self, clearance: np.ndarray, radius: float) -> float:
        return collision_penalty(clearance, radius, self.penalty)

    def combine(self, information: float, collision: float, flight_time_s: float) -> float:
        """5.1: (k1·O + k2·C) / t, or without the division."""
        value = self.info_weight * information + self.penalty_weight * collision
        if self.per_second:
            value /= max(float(flight_time_s), 1e-6)
        return float(value)

    def score(self, belief, shots: Sequence[Shot], clearance: np.ndarray, radius: float,
              flight_time_s: float) -> dict:
        """Every term by name, and their combination under ``total``."""
        info = self.information(belief, shots)
        col = self.collision(clearance, radius)
        return {
            "information": info,
            "collision": col,
            "flight_time": float(flight_time_s),
            "total": self.combine(info, col, flight_time_s),
        }
