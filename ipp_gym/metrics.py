"""Map quality against the ground truth (thesis 6.4), and the registry of metrics.

The functions :func:`rse`, :func:`targets_found` and :func:`precision_recall` are pure: they
take arrays and return numbers. :data:`METRICS` names every quantity a curve records, in
column order: the map metrics (computed from a belief by :func:`map_metrics`) and the
episode quantities the rollout counts itself (``collisions``, ``reward``). The env's info,
the rollout's rows, the harness's CSV columns, the experiment schema's metric names, the
report's labels and the direction of "better" in claims all come from here. Adding a map
metric is one function and one :func:`register_metric` call.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Sequence

import numpy as np
from scipy import ndimage

from ipp_gym._numpy import clip
from ipp_gym.maps import entropy
from ipp_gym.registry import Registry

__all__ = ["rse", "squared_error_parts", "targets_found", "found_mask", "false_alarms", "precision_recall", "map_metrics", "Metric", "MapView", "METRICS",
           "register_metric", "map_metric_names", "curve_metric_names", "lower_is_better"]


def rse(mean: np.ndarray, truth: np.ndarray) -> float:
    """Root square error √Σ(M − GT)² (6.1).

    The thesis names it Root Square Error and Fig. 6.11 runs from 4.5 to 7.5 on the 40 × 40
    grid; the radical of 6.1 was lost in extraction and the released code takes the root.
    """
    d = np.asarray(mean, dtype=float) - np.asarray(truth, dtype=float)
    return float(np.sqrt(np.dot(d, d)))


def squared_error_parts(mean: np.ndarray, truth: np.ndarray, near: np.ndarray) -> dict[str, float]:
    """The squared error Σ(M − GT)² of (6.1) in three parts that add up to ``rse²``:
    ``person`` over the cells whose truth is positive, ``near`` over the other cells where
    ``near`` (n,) bool is set (say, a ring around the people), ``far`` over the rest."""
    d = np.asarray(mean, dtype=float) - np.asarray(truth, dtype=float)
    d2 = d * d
    person = np.asarray(truth) > 0
    ring = np.asarray(near, dtype=bool) & ~person
    rest = ~person & ~ring
    return {"person": float(d2[person].sum()), "near": float(d2[ring].sum()), "far": float(d2[rest].sum())}


def targets_found(mean: np.ndarray, target_cells: Sequence[np.ndarray], threshold: float = 0.5) -> int:
    """How many targets the map has found: a target is found when the mean estimate over its
    cells reaches ``threshold``."""
    m = np.asarray(mean, dtype=float)
    # sum / count is ndarray.mean's own arithmetic (the same reduction, add.reduce, then one division)
    add = np.add.reduce
    return int(sum(1 for cells in target_cells
                   if len(cells) and add(m[np.asarray(cells)]) / len(cells) >= threshold))


def found_mask(mean: np.ndarray, target_cells: Sequence[np.ndarray], threshold: float = 0.5) -> np.ndarray:
    """(k,) bool: which targets :func:`targets_found` counts (the same arithmetic)."""
    m = np.asarray(mean, dtype=float)
    add = np.add.reduce
    return np.array([bool(len(cells)) and add(m[np.asarray(cells)]) / len(cells) >= threshold
                     for cells in target_cells], dtype=bool)


def false_alarms(mean: np.ndarray, target_cells: Sequence[np.ndarray], shape: tuple[int, int],
                 threshold: float = 0.5) -> int:
    """How many believed-positive regions hold no target: the 4-connected regions of cells
    whose mean reaches ``threshold`` (the found threshold of :func:`targets_found`) that
    contain no cell of any target. A region touching a person is that person's detection,
    however far it spills over; one that touches none would send a rescuer to an empty spot.

    Args:
        mean: the belief mean, flat (ny·nx,) in the grid's row-major order.
        target_cells: each target's flat cell indices.
        shape: the grid's (ny, nx).
    """
    positive = (np.asarray(mean) >= threshold).reshape(shape)
    if not positive.any():
        return 0
    cells = [np.asarray(c) for c in target_cells if len(c)]
    held = np.zeros(positive.size, dtype=bool)
    if cells:
        held[np.concatenate(cells)] = True
    held = held.reshape(shape) & positive
    rest = positive & ~held
    if not rest.any():
        return 0  # every positive cell is a person's: every region holds one
    # the common case, without labelling: every other positive cell touches a person's
    # positive cell, so its region holds that person
    near = np.zeros_like(held)
    near[1:] |= held[:-1]
    near[:-1] |= held[1:]
    near[:, 1:] |= held[:, :-1]
    near[:, :-1] |= held[:, 1:]
    if not (rest & ~near).any():
        return 0
    labels, n = ndimage.label(positive)  # 4-connectivity (the default cross structure)
    flat = labels.reshape(-1)
    hit = {int(x) for cells in target_cells if len(cells) for x in flat[np.asarray(cells)]}
    hit.discard(0)
    return int(n - len(hit))


def precision_recall(mean: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> tuple[float, float]:
    """Precision and recall (3.10, 3.11) of the map thresholded at ``threshold`` against
    the cells where the truth is ≥ 0.5. Precision is 1.0 when nothing is predicted, recall
    1.0 when there is nothing to find."""
    pred = np.asarray(mean) >= threshold
    real = np.asarray(truth) >= 0.5
    tp = int(np.count_nonzero(pred & real))
    fp = int(np.count_nonzero(pred)) - tp
    fn = int(np.count_nonzero(real)) - tp
    precision = tp / (tp + fp) if tp + fp else 1.0
    recall = tp / (tp + fn) if tp + fn else 1.0
    return precision, recall


@dataclass(frozen=True)
class MapView:
    """What a map metric reads: the belief, its mean (computed once), the truth, the
    targets' cells and the found threshold."""

    belief: object
    mean: np.ndarray
    truth: np.ndarray
    target_cells: Sequence[np.ndarray]
    threshold: float

    @cached_property
    def precision_recall(self) -> tuple[float, float]:
        """:func:`precision_recall` of the view, computed once for both metrics."""
        return precision_recall(self.mean, self.truth, self.threshold)


@dataclass(frozen=True)
class Metric:
    """One recorded quantity.

    Attributes:
        name: its key in info dicts, curve rows and CSV columns.
        fn: ``fn(view: MapView) -> number`` for a map metric; None for an episode quantity
            the rollout counts (``collisions``, ``reward``).
        label: axis and table label.
        lower_is_better: the direction of "better" in claims; None for a count that is not
            a score (``targets_total``), which experiments cannot plot or claim about.
    """

    name: str
    fn: Callable[[MapView], float] | None
    label: str
    lower_is_better: bool | None


#: every recorded quantity, in column order
METRICS: Registry[Metric] = Registry("metric")


def register_metric(name: str, fn: Callable[[MapView], float] | None, label: str,
                    lower_is_better: bool | None) -> Metric:
    """Add a metric (``fn`` None: an episode quantity, recorded by the rollout)."""
    return METRICS.register(name, Metric(name, fn, label, lower_is_better))


register_metric("rse", lambda v: rse(v.mean, v.truth), "RSE", True)
register_metric("trace", lambda v: v.belief.trace(), "Trace of covariance", True)
def _entropy_metric(view: MapView) -> float:
    """Σ cell entropy of the mean read as occupancy probabilities. A map whose uncertainty
    is that entropy (``uncertainty_kind == "entropy"``: the occupancy grid, whose mean is a
    sigmoid, already in [0, 1]) has computed it once per state: it is read from the map."""
    if getattr(view.belief, "uncertainty_kind", None) == "entropy":
        return view.belief.total_uncertainty()
    return float(entropy(clip(view.mean, 0.0, 1.0)).sum())


register_metric("entropy", _entropy_metric, "Entropy (nats)", True)
register_metric("targets_found", lambda v: targets_found(v.mean, v.target_cells, v.threshold), "Targets found", False)
register_metric("targets_total", lambda v: len(v.target_cells), "Targets", None)
register_metric("false_alarms", lambda v: false_alarms(v.mean, v.target_cells, v.belief.grid.shape, v.threshold),
                "False alarms (positive regions without a person)", True)
register_metric("precision", lambda v: v.precision_recall[0], "Precision", False)
register_metric("recall", lambda v: v.precision_recall[1], "Recall", False)
register_metric("collisions", None, "Collisions", True)
register_metric("reward", None, "Reward", False)
register_metric("plan_s", None, "Planning time per decision (s)", True)
register_metric("max_height_m", None, "Highest flight so far (m)", True)


def map_metric_names() -> tuple[str, ...]:
    """The metrics :func:`map_metrics` computes, in order."""
    return tuple(n for n, m in METRICS.items() if m.fn is not None)


def curve_metric_names() -> tuple[str, ...]:
    """The metrics an experiment may plot or make claims about."""
    return tuple(n for n, m in METRICS.items() if m.lower_is_better is not None)


def lower_is_better(name: str) -> bool:
    return bool(METRICS.get(name).lower_is_better)


def map_metrics(belief, truth: np.ndarray, target_cells: Sequence[np.ndarray], threshold: float = 0.5) -> dict:
    """Every map metric of a belief, by name (the map metrics of :data:`METRICS`).

    Built in: ``rse``; ``trace`` (the belief's ``trace()``: the GP's covariance trace, or for
    the occupancy grid, whose cells are independent Bernoulli variables, Σ p(1 − p));
    ``entropy`` (Σ cell entropy in nats of the mean read as occupancy probabilities: exact
    for the OG); ``targets_found``, ``targets_total``, ``false_alarms`` (:func:`false_alarms`), ``precision``,
    ``recall``.
    """
    view = MapView(belief, belief.mean, truth, target_cells, threshold)
    return {name: m.fn(view) for name, m in METRICS.items() if m.fn is not None}
