"""Simulating and fusing shots: the truth side's readings of a flight's looks, fused into the
belief in the order taken, and the information they bring (what the rewards read).

Time (issue 30): given the shots' ``times`` on the env's clock, each shot is read against the
truth at its time (people who walk, :meth:`~ipp_gym.scenario.Instance.truth_at`) and the
belief is first moved to that time (its time model, :func:`~ipp_gym.maps.advance_to`).
Without ``times`` (a static world and map) nothing of this runs: the same bits as before."""

from __future__ import annotations

import numpy as np

from ipp_gym.maps import BeliefMap, advance_to
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance
from ipp_gym.sensors import Shot

__all__ = ["fuse_team_shots", "fuse_shots", "fuse_plain", "read_shot", "timed"]


def timed(inst: Instance, belief: BeliefMap) -> bool:
    """Whether fusing into ``belief`` on ``inst`` needs the shots' times: the people walk,
    or the map has a time model."""
    return inst.moves or getattr(belief, "time_constant_s", None) is not None


def read_shot(belief: BeliefMap, shot: Shot, inst: Instance, rng: np.random.Generator,
              t_s: float | None = None, found: set | None = None) -> None:
    """Simulate ``shot``'s reading and fuse it: at time ``t_s`` [s] on the env's clock (the
    belief moved there first, the truth read there), or timeless (None). ``found``: the
    episode's set of people located so far, to which this look's are added
    (:meth:`~ipp_gym.scenario.Instance.note_found`; walking people only)."""
    if t_s is None:
        belief.update(inst.sensor.measure(shot, inst.truth, rng, targets=inst.target_cells))
        return
    advance_to(belief, t_s)
    belief.update(inst.sensor.measure(shot, inst.truth_at(t_s), rng, targets=inst.targets_at(t_s)))
    if found is not None and inst.moves:
        inst.note_found(belief, t_s, found)


def fuse_team_shots(objective: Objective, belief: BeliefMap, shots: dict, timeline: list, inst: Instance,
                    rng: np.random.Generator, times=None, found: set | None = None) -> dict:
    """Simulate and fuse the shots of ``timeline`` (``(owner, shot)`` in the order taken;
    ``times``: their times on the env's clock, see the module docstring; ``found``: the
    episode's located people, see :func:`read_shot`); return each
    owner's information under ``objective`` on the belief before them. For a ``realised``
    term (variance reduction) that is the realised drop of the belief's total uncertainty
    over its shots (equal to the predicted one: a GP's covariance update ignores the
    readings; with a time model, the drop of each look, the forgetting between looks not
    counted against it); for the others, the objective's prediction for ``shots[owner]``
    jointly."""
    realised = objective.term.realised
    info = {k: (0.0 if realised else objective.information(belief, s)) for k, s in shots.items()}
    for i, (owner, shot) in enumerate(timeline):
        t = None if times is None else float(times[i])
        if realised and t is not None:
            advance_to(belief, t)
        before = belief.total_uncertainty() if realised else 0.0
        read_shot(belief, shot, inst, rng, t, found)
        if realised:
            info[owner] += before - belief.total_uncertainty()
    return info


def fuse_shots(objective: Objective, belief: BeliefMap, shots: list[Shot], inst: Instance,
               rng: np.random.Generator, times=None, found: set | None = None) -> float:
    """:func:`fuse_team_shots` for one UAV's ``shots`` in order: their information."""
    return float(fuse_team_shots(objective, belief, {0: shots}, [(0, s) for s in shots], inst, rng, times,
                                 found)[0])


def fuse_plain(belief: BeliefMap, shots: list[Shot], inst: Instance, rng: np.random.Generator,
               times=None, found: set | None = None, end_s: float | None = None) -> float:
    """Simulate and fuse ``shots`` in order (at ``times`` on the env's clock, or timeless);
    return the realised drop of the belief's total uncertainty (GP trace, OG entropy) over
    them (the search and ``normalised`` rewards' information).

    With ``times`` the belief is moved to ``end_s`` (the step's end on the clock) after the
    last shot, and the drop is the *net* one over the step, forgetting included: the steps'
    drops then sum to the prior's total less the final one, so a map that forgets pays no
    more for looking again at what it forgot than it lost (a hover earns nothing in the long
    run; the episode's information stays at most the prior's total)."""
    before = belief.total_uncertainty()
    if times is None:
        for shot in shots:
            read_shot(belief, shot, inst, rng)
        return float(before - belief.total_uncertainty())
    for shot, t in zip(shots, times):
        read_shot(belief, shot, inst, rng, float(t), found)
    if end_s is not None:
        advance_to(belief, float(end_s))
    return float(before - belief.total_uncertainty())
