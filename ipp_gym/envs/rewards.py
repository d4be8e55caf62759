"""What a step earns: the reward kinds and the named terms they are made of (both envs' seam).

A reward kind owns two things: how the flight's shots are fused and measured
(:meth:`Reward.fuse`: the thesis's objective information on the belief before them, or the
realised drop of the belief's total uncertainty), and how the step's outcome becomes a number
with its terms by name (:meth:`Reward.score`). The env's step calls both and never branches on
the kind. Kinds are registered in :data:`REWARDS` (``thesis``, ``normalised``, ``search``), the
terms of the weighted kinds in :data:`REWARD_TERMS`, the same registry pattern as
:data:`ipp_gym.objectives.OBJECTIVES` and :data:`ipp_gym.metrics.METRICS`: a user adds a term
with :func:`register_reward_term` and weighs it with the env option ``reward_weights``.

The terms of a weighted kind (each unweighted value below, times its weight; the weights of
``search`` are the scenario's ``reward`` section, docs/rewards.md argues each):

=================  ==========================================================================
term               value of one step
=================  ==========================================================================
``found``          people newly found: the change of ``metrics.targets_found`` (a person is
                   found when the map's mean over its cells reaches ``metrics.found_threshold``)
``false_alarm``    minus the change of ``metrics.false_alarms`` (believed-positive regions
                   holding no person)
``rse``            the drop of the map's RSE (6.1)
``information``    the fraction of the prior's total uncertainty (GP trace, OG entropy) the
                   step's shots removed, realised, hover shots included
``contact``        −1 if the step's leg touched something, else 0
``time``           −(the step's flight time) / the budget
=================  ==========================================================================

``found``, ``false_alarm`` and ``rse`` read the ground truth (as the project's trainer,
:mod:`ipp_gym.agents.rl_env`, always has): the reward is a training and scoring signal, the
policy's observation never holds the truth. Each of them is the change of an episode quantity,
so an episode's sum telescopes to that quantity's final value less its first (finding a
person, losing them and finding them again pays once).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol

import numpy as np

from ipp_gym.envs.fusion import fuse_plain, fuse_shots
from ipp_gym.flight import Flight
from ipp_gym.maps import BeliefMap
from ipp_gym.objectives import Objective
from ipp_gym.registry import Registry
from ipp_gym.scenario import Instance
from ipp_gym.sensors import Shot

__all__ = ["StepOutcome", "Reward", "RewardTerm", "REWARD_TERMS", "REWARDS", "register_reward_term",
           "register_reward", "ThesisReward", "WeightedReward", "make_reward"]


@dataclass(frozen=True)
class StepOutcome:
    """What a reward reads once a step is flown and fused.

    Attributes:
        flight: the step's flight (plan, flown time, clearance samples, shots).
        information: the flight's shots' information as the kind's :meth:`Reward.fuse` measured it.
        hover_information: the realised drop of total uncertainty over a contact's hover shots (0 without).
        contact: the step's leg touched something.
        before, after: the map metrics (:data:`ipp_gym.metrics.METRICS`) before and after the step.
        prior_uncertainty: the episode's prior total uncertainty (> 0).
        budget_s: the episode's flight-time budget [s].
        objective: the scenario's objective (5.1's weights and penalties).
        uav_radius_m: the UAV's radius [m] (the collision penalty's clearance offset).
    """

    flight: Flight
    information: float
    hover_information: float
    contact: bool
    before: Mapping[str, float]
    after: Mapping[str, float]
    prior_uncertainty: float
    budget_s: float
    objective: Objective
    uav_radius_m: float


class Reward(Protocol):
    """A reward kind (see the module doc)."""

    #: the names of ``info["reward_terms"]``, the same every step
    terms: tuple[str, ...]

    def fuse(self, objective: Objective, belief: BeliefMap, shots: list[Shot], inst: Instance,
             rng: np.random.Generator, times=None, found: set | None = None, end_s: float | None = None) -> float:
        """Simulate and fuse ``shots`` into ``belief`` in order; return their information.
        ``times`` (the shots' times on the env's clock), ``found`` (the episode's located
        people) and ``end_s`` (the step's end on the clock) come only where the world or the
        map changes with time
        (:func:`~ipp_gym.envs.fusion.timed`): a kind that predates issue 30 and takes
        neither still works on every static scenario."""

    def score(self, outcome: StepOutcome) -> tuple[float, dict[str, float]]:
        """The step's reward and its terms by name."""


@dataclass(frozen=True)
class RewardTerm:
    """One named term of a weighted reward: ``fn(outcome)`` is its unweighted value."""

    name: str
    fn: Callable[[StepOutcome], float]
    doc: str


REWARD_TERMS: Registry[RewardTerm] = Registry("reward term")


def register_reward_term(name: str, fn: Callable[[StepOutcome], float], doc: str) -> RewardTerm:
    """Add a term the weighted kinds can weigh (``reward_weights={name: w}``)."""
    return REWARD_TERMS.register(name, RewardTerm(name, fn, doc))


def _change(name: str) -> Callable[[StepOutcome], float]:
    return lambda o: float(o.after[name]) - float(o.before[name])


register_reward_term("found", _change("targets_found"), "people newly found (change of targets_found)")
register_reward_term("false_alarm", lambda o: float(o.before["false_alarms"]) - float(o.after["false_alarms"]),
                     "minus the change of false_alarms (positive regions holding no person)")
register_reward_term("rse", lambda o: float(o.before["rse"]) - float(o.after["rse"]), "the drop of the map's RSE")
register_reward_term("information", lambda o: (o.information + o.hover_information) / o.prior_uncertainty,
                     "the fraction of the prior's total uncertainty removed (realised, hover shots included)")
register_reward_term("contact", lambda o: -1.0 if o.contact else 0.0, "-1 if the leg touched something")
register_reward_term("time", lambda o: -float(o.flight.t_flown) / o.budget_s, "-(flight time) / budget")


class ThesisReward:
    """5.1: ``(k1·information + k2·collision) / flight_time`` of the scenario's objective, the
    information predicted on the belief before the shots (:func:`~ipp_gym.envs.fusion.fuse_shots`).
    Its terms are the objective's (``information``, ``collision``, ``flight_time``); the reward
    is their quotient, not their sum."""

    terms = ("information", "collision", "flight_time")

    def fuse(self, objective, belief, shots, inst, rng, times=None, found=None, end_s=None) -> float:
        return fuse_shots(objective, belief, shots, inst, rng, times, found)

    def score(self, outcome: StepOutcome) -> tuple[float, dict[str, float]]:
        f = outcome.flight
        terms = outcome.objective.score(None, f.shots, f.clearance, outcome.uav_radius_m, f.t_flown,
                                        information=outcome.information, contact=f.contact)
        return float(terms.pop("total")), terms


@dataclass(frozen=True)
class WeightedReward:
    """Σ weight · term over the named :data:`REWARD_TERMS` (weights in the given order; a zero
    weight keeps its term in the info at 0). The shots' information is the realised drop of the
    belief's total uncertainty (:func:`~ipp_gym.envs.fusion.fuse_plain`)."""

    weights: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, w in self.weights.items():
            REWARD_TERMS.get(name)  # names the known terms if unknown
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not np.isfinite(w) or w < 0:
                raise ValueError(f"reward weight {name!r} must be a finite number >= 0, got {w!r}")

    @property
    def terms(self) -> tuple[str, ...]:
        return tuple(self.weights)

    def fuse(self, objective, belief, shots, inst, rng, times=None, found=None, end_s=None) -> float:
        return fuse_plain(belief, shots, inst, rng, times, found, end_s)

    def score(self, outcome: StepOutcome) -> tuple[float, dict[str, float]]:
        # + 0.0: a zero weight reports 0.0, not -0.0
        terms = {name: w * REWARD_TERMS.get(name).fn(outcome) + 0.0 for name, w in self.weights.items()}
        return float(sum(terms.values())), terms


#: reward kinds: name -> builder(weights of the scenario's ``reward`` section, the env's
#: ``reward_weights`` option or None, its ``contact_penalty``) -> :class:`Reward`
REWARDS: Registry[Callable[..., Reward]] = Registry("reward")


def register_reward(name: str, builder: Callable[..., Reward]) -> Callable[..., Reward]:
    """Add a reward kind (``reward=name`` in the env options)."""
    return REWARDS.register(name, builder)


def _thesis(scenario_weights: Mapping[str, float], weights: Mapping[str, float] | None,
            contact_penalty: float) -> Reward:
    if weights:
        raise ValueError("reward_weights apply to the weighted rewards ('normalised', 'search'), not to "
                         "'thesis' (5.1 takes its weights from the scenario's objective section)")
    return ThesisReward()


def _normalised(scenario_weights, weights, contact_penalty) -> Reward:
    """The fraction of the prior's uncertainty removed, minus ``contact_penalty`` per contact."""
    return WeightedReward({"information": 1.0, "contact": contact_penalty, **(weights or {})})


def _search(scenario_weights, weights, contact_penalty) -> Reward:
    """The scenario's ``reward`` weights (found, false_alarm, rse, information, contact,
    time), overridden by ``reward_weights``."""
    return WeightedReward({**scenario_weights, **(weights or {})})


register_reward("thesis", _thesis)
register_reward("normalised", _normalised)
register_reward("search", _search)


def make_reward(kind: str, scenario_weights: Mapping[str, float], weights: Mapping[str, float] | None = None,
                contact_penalty: float = 0.05) -> Reward:
    """The reward of kind ``kind`` (a name of :data:`REWARDS`)."""
    return REWARDS.get(kind)(dict(scenario_weights), dict(weights) if weights else None, contact_penalty)
