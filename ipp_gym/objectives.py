"""What a plan is worth: information, collision penalty and flight time (thesis 5.1–5.8).

The combined objective (5.1) of a plan with information O, collision penalty C ≤ 0 and
flight time t is

    J = (k1·O + k2·C) / t            (``per_second=True``, as 5.1)
    J =  k1·O + k2·C                 (``per_second=False``)

with k1 = ``info_weight`` and k2 = ``penalty_weight``. Every function here is pure: it
reads a belief map and a plan's shots and clearances, and changes nothing.

Information terms (:data:`OBJECTIVES`; adding one is one :func:`register_objective` call)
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
from typing import Annotated, Any, Callable, Literal, Sequence

import numpy as np
from pydantic import AfterValidator, Field
from scipy.special import ndtr

from ipp_gym.configio import StrictModel
from ipp_gym.flight import MIN_CHARGED_TIME_S
from ipp_gym.registry import Registry
from ipp_gym.sensors import Shot

__all__ = ["Objective", "HeightWeight", "InformationTerm", "OBJECTIVES", "register_objective", "collision_penalty",
           "acquisition_values", "height_weight"]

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
class InformationTerm:
    """An information term O of 5.1, registered in :data:`OBJECTIVES` under ``name``.

    Attributes:
        predict: ``predict(objective, belief, shots) -> float``: the information of the
            predicted ``shots`` (no readings) on ``belief`` (the shots are non-empty).
        needs: the map's :attr:`~ipp_gym.maps.BeliefMap.uncertainty_kind` the term needs
            (``"variance"``, ``"entropy"``), or None for any map.
        realised: whether the env measures it as the drop of the belief's
            ``total_uncertainty()`` over the fused readings (exact for variance reduction:
            a GP's covariance update ignores the readings) instead of the prediction.
    """

    name: str
    predict: Callable[["Objective", Any, Sequence[Shot]], float]
    needs: str | None = None
    realised: bool = False


#: information terms by the name a scenario's ``objective.type`` gives
OBJECTIVES: Registry[InformationTerm] = Registry("objective")


def register_objective(name: str, predict: Callable, needs: str | None = None,
                       realised: bool = False) -> InformationTerm:
    """Add an information term (see :class:`InformationTerm`); adding one is this call."""
    return OBJECTIVES.register(name, InformationTerm(name, predict, needs, realised))


class HeightWeight(StrictModel):
    """Gaussian weighting of the acquisition view in height (thesis 5.8)."""

    center_m: float = 18.0
    width_m: float = Field(7.0, gt=0)


class Objective(StrictModel):
    """The combined objective 5.1 and its terms; the same model is a scenario's
    ``objective`` section (one name per parameter from YAML to runtime).

    Attributes:
        type: the information term, a name in :data:`OBJECTIVES` (``variance``,
            ``entropy``, ``acquisition`` built in).
        acquisition: ``ucb`` | ``ei`` | ``pi`` (for ``type: acquisition``).
        kappa: UCB exploration weight.
        xi: EI/PI margin; None = the released code's defaults (−0.1 for PI, 0 for EI).
        sigma2_cutoff: variance below which a cell's acquisition is zero.
        height_weight: the 5.8 weighting (``center_m``, ``width_m``); None switches it off.
        penalty: ``hard`` (3.7) | ``logistic`` (3.8).
        info_weight, penalty_weight: k1 and k2 of 5.1.
        per_second: divide by the flight time (5.1).
    """

    type: Annotated[str, AfterValidator(OBJECTIVES.check)] = Field("variance", description="the information term: a registered objective (ipp_gym.objectives."
                                              "OBJECTIVES): variance, entropy, acquisition")
    acquisition: Literal["ucb", "ei", "pi"] = "ucb"
    kappa: float = Field(1.0, ge=0, description="UCB exploration weight")
    xi: float | None = Field(
        None, description="EI/PI margin; null = the method's default (-0.1 for pi, 0 for ei)"
    )
    sigma2_cutoff: float = Field(0.02, ge=0, description="acquisition is 0 where variance < this")
    height_weight: HeightWeight | None = HeightWeight()
    penalty: Literal["hard", "logistic"] = Field("hard", description="collision penalty 3.7 / 3.8")
    info_weight: float = Field(1.0, ge=0, description="k1 of 5.1: weight of the information term")
    penalty_weight: float = Field(
        1.0e4, ge=0,
        description="k2 of 5.1: weight of the collision penalty (<= 0); larger than any "
                    "plan's information on the thesis grid (the GP prior trace is ~2900), so "
                    "that no amount of information pays for a collision")
    per_second: bool = Field(True, description="divide by the plan's flight time, as 5.1 does")

    @classmethod
    def from_config(cls, cfg) -> "Objective":
        """The objective of a scenario's ``objective`` section (which is one already)."""
        return cfg if isinstance(cfg, cls) else cls.model_validate(cfg)

    @property
    def term(self) -> InformationTerm:
        """The registered information term."""
        return OBJECTIVES.get(self.type)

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
        term = self.term
        if term.needs is not None and getattr(belief, "uncertainty_kind", None) != term.needs:
            raise TypeError(f"the {self.type} objective needs a map whose uncertainty is {term.needs} "
                            f"(got {type(belief).__name__}, {getattr(belief, 'uncertainty_kind', None)})")
        return float(term.predict(self, belief, shots))

    def acquisition_view(self, belief, shots: Sequence[Shot]) -> float:
        """Σ over shots of AV_s · w(h_s), each shot's variance after the plan's earlier shots."""
        if hasattr(belief, "sequential_variances"):
            variances = belief.sequential_variances(shots)
        else:
            # independent Bernoulli cells (an occupancy grid): variance p(1 − p) after earlier shots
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
            hw = self.height_weight
            w = 1.0 if hw is None else height_weight(s.height, hw.center_m, hw.width_m)
            total += float(acq.sum()) * w
        return total

    def collision(self, clearance: np.ndarray, radius: float) -> float:
        """The collision penalty (3.7 or 3.8) of the clearance samples (their worst)."""
        return collision_penalty(clearance, radius, self.penalty)

    def combine(self, information: float, collision: float, flight_time_s: float) -> float:
        """5.1: (k1·O + k2·C) / t, or without the division."""
        value = self.info_weight * information + self.penalty_weight * collision
        if self.per_second:
            value /= max(float(flight_time_s), 1e-6)
        return float(value)

    def score(self, belief, shots: Sequence[Shot], clearance: np.ndarray, radius: float,
              flight_time_s: float, *, information: float | None = None, contact: str | None = None,
              charged_time_s: float | None = None) -> dict:
        """Every term of a flight by name, and the reward 5.1 under ``total``.

        The one place the reward is made (SearchEnv, MultiSearchEnv, the IPP planner):

        * ``information``: the shots' information on ``belief`` (predicted), or the given
          ``information`` (the env's realised gain; ``belief`` is then not read);
        * ``collision``: the penalty of the ``clearance`` samples, overridden by a
          ``contact`` that ended the flight: ``"obstacle"`` — with the hard penalty at least
          −1 (a contact between samples or a band exit counts all the same; the logistic
          penalty stays that of the samples); ``"teammate"`` — at least the penalty at zero
          clearance;
        * ``flight_time``: ``flight_time_s`` as given;
        * ``total``: :meth:`combine` dividing by ``charged_time_s`` (default
          ``flight_time_s``), at least :data:`~ipp_gym.flight.MIN_CHARGED_TIME_S`.
        """
        info = self.information(belief, shots) if information is None else information
        col = self.collision(clearance, radius)
        if contact == "obstacle":
            col = min(col, -1.0) if self.penalty == "hard" else col
        elif contact == "teammate":
            col = min(col, self.collision(np.array([0.0]), radius))
        elif contact is not None:
            raise ValueError(f"contact must be None, 'obstacle' or 'teammate', got {contact!r}")
        charged = flight_time_s if charged_time_s is None else charged_time_s
        return {
            "information": float(info),
            "collision": float(col),
            "flight_time": float(flight_time_s),
            "total": self.combine(info, col, max(charged, MIN_CHARGED_TIME_S)),
        }


register_objective("variance", lambda obj, belief, shots: belief.gain(shots), needs="variance", realised=True)
register_objective("entropy", lambda obj, belief, shots: belief.gain(shots), needs="entropy")
register_objective("acquisition", lambda obj, belief, shots: obj.acquisition_view(belief, shots))
