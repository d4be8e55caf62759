"""Simulating and fusing shots: the truth side's readings of a flight's looks, fused into the
belief in the order taken, and the information they bring (what the rewards read)."""

from __future__ import annotations

import numpy as np

from ipp_gym.maps import BeliefMap
from ipp_gym.objectives import Objective
from ipp_gym.scenario import Instance
from ipp_gym.sensors import Shot

__all__ = ["fuse_team_shots", "fuse_shots", "fuse_plain"]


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
        belief.update(inst.sensor.measure(shot, inst.truth, rng, targets=inst.target_cells))
        if realised:
            info[owner] += before - belief.total_uncertainty()
    return info


def fuse_shots(objective: Objective, belief: BeliefMap, shots: list[Shot], inst: Instance,
               rng: np.random.Generator) -> float:
    """:func:`fuse_team_shots` for one UAV's ``shots`` in order: their information."""
    return float(fuse_team_shots(objective, belief, {0: shots}, [(0, s) for s in shots], inst, rng)[0])


def fuse_plain(belief: BeliefMap, shots: list[Shot], inst: Instance, rng: np.random.Generator) -> float:
    """Simulate and fuse ``shots`` in order; return the realised drop of the belief's total
    uncertainty (GP trace, OG entropy) over them (the ``normalised`` reward's information)."""
    before = belief.total_uncertainty()
    for shot in shots:
        belief.update(inst.sensor.measure(shot, inst.truth, rng, targets=inst.target_cells))
    return float(before - belief.total_uncertainty())
