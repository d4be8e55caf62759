"""What a plan is worth: information, collision penalty and flight time (thesis 5.1–5.8).

The combined objective (5.1) of a plan with information O, collision penalty C ≤ 0 and
flight time t is

    J = (k1·O + k2·C) / t            (``per_second=True``, as 5.1)
    J =  k1·O + k2·C                 (``per_second=False``)

with k1 = ``info_weight`` and k2 = ``penalty_sample_weight`` (``released`` penalty, 25 per
sample) or ``penalty_weight`` (``worst`` penalty, 1e4). Every function here is pure: it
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

Collision penalties (3.7, 3.8), on the signed distances d of the plan's clearance samples
(:func:`ipp_gym.flight.sample_clearance`: every :data:`~ipp_gym.flight.CONTACT_DT_S` from
t = 0), with r the UAV radius. Two aggregations (``penalty_aggregate``):

``released`` (default) — the released code's, ``tmplanner_continuous/src/tmplanner.cpp``:
    ``tmPlanner::optimizeControlPoses`` (the CMA-ES fitness; ``bayesianOptimizeControlPoses``
    is the same) samples the candidate trajectory at ``obst_check_frequency = 4`` Hz (a local
    constant there, not a ``parameters/tmplanner.yaml`` parameter) with
    ``sampleWholeTrajectory`` (t = 0, 0.25, ... before the end), adds ``obstacleCost(dist,
    "hard")`` of each sample's ESDF distance into ``dist_cost``, and returns
    ``-(gain + dist_cost) / trajectory_.getMaxTime()``: the summed penalty is *added to the
    information* and divided by the flight time, as 5.1 with k1 = 1. ``tmPlanner::obstacleCost``
    is 25 times the per-sample value below ("hard": 0 if dist > 0.5 else −25; "logistic":
    −25 + 20·dist if dist ≤ 0 else 25/(1 + e^(−10(dist − 0.5))) − 25), 0.5 m being r. Here
    C = Σ_k c(d_k) over the clearance samples nearest the 4 Hz grid (``penalty_rate_hz``;
    every 5th at the 0.05 s spacing, each within one clearance step of k/4 s), and
    k2 = ``penalty_sample_weight`` = 25; with per-sample values
        ``hard``      0 if d > r else −1 (so C = −(samples within r); d = r counts);
        ``logistic``  −1 + 0.8·d if d ≤ 0 (inside the obstacle) else 1/(1 + e^(−10(d − r))) − 1
                      (the logistic tail also between the surface and r, and a small negative
                      value, not 0, farther out, rounding to 0 beyond d ≈ r + 3.7 m).
    The released fitness calls only "hard" (its "logistic" branch is reached from
    ``tmPlanner::testFunctions`` alone), and safety there does not rest on the weight:
    ``tmPlanner::createNewPlan`` repeats the search until ``isCollisionFreeTrajectory`` (the
    same 4 Hz samples, dist < 0.5) holds, as the IPP planner's retries do.
``worst`` — the penalty of the plan's worst sample (all clearance samples), k2 =
    ``penalty_weight`` = 1e4 (:func:`collision_penalty`, this project's earlier form):
        ``hard``      0 if d ≥ r else −1.
        ``logistic``  −1 + 0.8·d if d ≤ r else 1/(1 + e^(−10(d − r))) − 1.

Both give −1 for a NaN clearance. The thesis (3.7, 3.8) defines the per-sample penalty
only, with x_UAV/2 = r in both branches' thresholds; the released code moves the linear
branch's threshold to the surface (dist ≤ 0) and counts d = r as a contact in the hard one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Callable, Literal, Sequence

import numpy as np
from pydantic import AfterValidator, Field
from scipy.special import ndtr

from ipp_gym.configio import StrictModel
from ipp_gym.flight import CONTACT_DT_S, MIN_CHARGED_TIME_S
from ipp_gym.registry import Registry
from ipp_gym.sensors import Shot

__all__ = ["Objective", "HeightWeight", "InformationTerm", "OBJECTIVES", "register_objective", "collision_penalty",
           "released_sample_penalty", "released_collision_penalty", "penalty_sample_indices", "acquisition_values",
           "height_weight", "uniform_field_objective", "uniform_field_argmax"]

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


def released_sample_penalty(clearance: np.ndarray, radius: float, kind: str = "hard") -> np.ndarray:
    """Per-sample penalty of the released code's ``tmPlanner::obstacleCost`` over its weight
    25 (``hard``: −1 where d ≤ r; ``logistic``: −1 + 0.8·d where d ≤ 0, the logistic tail
    1/(1 + e^(−10(d − r))) − 1 elsewhere); −1 where d is NaN."""
    d = np.asarray(clearance, dtype=float)
    if kind == "hard":
        return np.where(d > radius, 0.0, -1.0)  # NaN compares False: −1
    if kind == "logistic":
        with np.errstate(over="ignore", invalid="ignore"):
            per = np.where(d <= 0.0, -1.0 + 0.8 * d, 1.0 / (1.0 + np.exp(-10.0 * (d - radius))) - 1.0)
        return np.where(np.isnan(d), -1.0, per)
    raise ValueError(f"unknown collision penalty {kind!r}; expected 'hard' or 'logistic'")


def penalty_sample_indices(n: int, rate_hz: float, dt_s: float = CONTACT_DT_S) -> np.ndarray:
    """Indices of the clearance samples (``n`` of them, ``dt_s`` apart from t = 0) nearest the
    times k / ``rate_hz``, k = 0, 1, ... within the samples (each index once)."""
    if n <= 0:
        return np.zeros(0, dtype=int)
    step = 1.0 / (float(rate_hz) * float(dt_s))  # clearance steps per penalty sample
    if step <= 1.0:
        return np.arange(n)
    k = np.arange(int(np.floor((n - 1) / step + 1e-9)) + 1)
    return np.unique(np.minimum(np.rint(k * step).astype(int), n - 1))


def released_collision_penalty(clearance: np.ndarray, radius: float, kind: str = "hard", *,
                               rate_hz: float = 4.0, dt_s: float = CONTACT_DT_S) -> float:
    """The released code's ``dist_cost`` over its weight 25: the sum of
    :func:`released_sample_penalty` over the clearance samples nearest the ``rate_hz`` grid
    (:func:`penalty_sample_indices`); the clearance samples are ``dt_s`` apart from t = 0."""
    d = np.asarray(clearance, dtype=float).reshape(-1)
    if d.size == 0:
        return 0.0
    return float(released_sample_penalty(d[penalty_sample_indices(d.size, rate_hz, dt_s)], radius, kind).sum())


def uniform_field_objective(h, center: float, width: float, fov_deg=(45.0, 60.0)):
    """Eq. 5.8 with 5.9 substituted: a uniform unit acquisition field's objective at height
    ``h``, Area(FoV)(h) · N(h; center, width²) = 4h² tan(θ1/2) tan(θ2/2) · N(h; ...)
    (Fig. 5.9's example: centre 10 m, width 7 m, FoV 45° × 60°)."""
    h = np.asarray(h, dtype=float)
    t1, t2 = np.tan(np.deg2rad(np.asarray(fov_deg, dtype=float)) / 2)
    z = (h - center) / width
    return 4.0 * h * h * t1 * t2 * np.exp(-0.5 * z * z) / (width * np.sqrt(2 * np.pi))


def uniform_field_argmax(center: float, width: float) -> float:
    """The height maximising :func:`uniform_field_objective`, in closed form: d/dh of
    h² e^(−(h−c)²/2w²) vanishes where 2/h = (h − c)/w², i.e. h² − c h − 2w² = 0, so
    h* = (c + √(c² + 8w²)) / 2 (16.09 m for Fig. 5.9's c = 10, w = 7; 20 m for w = 10)."""
    return float((center + np.sqrt(center * center + 8.0 * width * width)) / 2.0)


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
    """Gaussian weighting of the acquisition view in height (thesis 5.8).

    Eq. 5.8 defines the centre as h_opt, the height of best detector performance (Fig. 3.13;
    10 m, thesis.txt l. 868), and the width as σ1 of that curve. The width is 7 m, the
    value both the thesis's worked example (Fig. 5.9: h_opt 10 m, σ1 7) and the released
    code (N(h; 18, 7), tmplanner_continuous grid_map.cpp ``predictMapUpdate``) use; the
    fit's σ1 of 10 m would put the argmax of a uniform field's objective
    h² · N(h; 10, 10²) at exactly 20 m, the detector's saturation height (see
    :func:`uniform_field_argmax`). The released centre of 18 m is the agent config
    ``ipp_released_weight``."""

    center_m: float = Field(10.0, ge=-1000, le=1000, description="the weight's centre [m]: h_opt of Fig. 3.13 (eq. 5.8)")
    width_m: float = Field(7.0, ge=0.1, le=1000, description="the weight's width [m]: sigma_1 (Fig. 5.9, the released "
                                                          "code); at least 0.1 m (narrower is a spike the "
                                                          "heights cannot resolve, and overflows)")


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
        penalty_aggregate: ``released`` (the sum over samples at ``penalty_rate_hz``,
            k2 = ``penalty_sample_weight``) | ``worst`` (the worst sample, k2 =
            ``penalty_weight``); see the module doc.
        penalty_rate_hz: the released form's sampling rate (the code's 4 Hz).
        penalty_sample_weight: k2 of the released form: the weight of one sample (the code's 25).
        info_weight: k1 of 5.1.
        penalty_weight: k2 of 5.1 in the ``worst`` form.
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
    penalty_aggregate: Literal["released", "worst"] = Field(
        "released",
        description="released: the penalty summed over the plan's samples at penalty_rate_hz, k2 = "
                    "penalty_sample_weight (tmplanner_continuous/src/tmplanner.cpp, "
                    "tmPlanner::optimizeControlPoses); worst: the worst sample's, k2 = penalty_weight")
    penalty_rate_hz: float = Field(
        4.0, gt=0,
        description="(released) samples per second of the summed penalty: obst_check_frequency = 4 in "
                    "tmPlanner::optimizeControlPoses (a constant there, not in parameters/tmplanner.yaml)")
    penalty_sample_weight: float = Field(
        25.0, ge=0,
        description="(released) k2 of 5.1: the weight of one sample's penalty (tmPlanner::obstacleCost "
                    "returns -25 per colliding sample)")
    info_weight: float = Field(1.0, ge=0, description="k1 of 5.1: weight of the information term")
    penalty_weight: float = Field(
        1.0e4, ge=0,
        description="(worst) k2 of 5.1: weight of the collision penalty (<= 0); larger than any "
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
        """The collision penalty C (3.7 or 3.8) of the clearance samples (every
        :data:`~ipp_gym.flight.CONTACT_DT_S` from t = 0): the sum over those at
        ``penalty_rate_hz`` (``released``) or their worst (``worst``), before k2."""
        if self.penalty_aggregate == "worst":
            return collision_penalty(clearance, radius, self.penalty)
        return released_collision_penalty(clearance, radius, self.penalty, rate_hz=self.penalty_rate_hz)

    @property
    def collision_weight(self) -> float:
        """k2 of 5.1: ``penalty_sample_weight`` (``released``) or ``penalty_weight`` (``worst``)."""
        return self.penalty_sample_weight if self.penalty_aggregate == "released" else self.penalty_weight

    def combine(self, information: float, collision: float, flight_time_s: float) -> float:
        """5.1: (k1·O + k2·C) / t, or without the division (k2: :attr:`collision_weight`)."""
        value = self.info_weight * information + self.collision_weight * collision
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
        * ``collision``: the penalty C of the ``clearance`` samples (:meth:`collision`, before
          k2), overridden by a ``contact`` that ended the flight: ``"obstacle"`` — with the
          hard penalty at least −1, one colliding sample's worth in either aggregation (a
          contact between the samples, or between the ``released`` form's 4 Hz samples, or a
          band exit counts all the same; the logistic penalty stays that of the samples);
          ``"teammate"`` — at least the penalty of one sample at zero clearance;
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
