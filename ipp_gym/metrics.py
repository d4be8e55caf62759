"""Map quality against the ground truth (thesis 6.4).

All functions are pure: they take arrays and return numbers.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["rse", "targets_found", "precision_recall", "map_metrics"]


def rse(mean: np.ndarray, truth: np.ndarray) -> float:
    """Root square error √Σ(M − GT)² (6.1).

    The thesis names it Root Square Error and Fig. 6.11 runs from 4.5 to 7.5 on the 40 × 40
    grid; the radical of 6.1 was lost in extraction and the released code takes the root.
    """
    d = np.asarray(mean, dtype=float) - np.asarray(truth, dtype=float)
    return float(np.sqrt(np.dot(d, d)))


def targets_found(mean: np.ndarray, target_cells: Sequence[np.ndarray], threshold: float = 0.5) -> int:
    """How many targets the map has found: a target is found when the mean estimate over its
    cells reaches ``threshold``."""
    m = np.asarray(mean, dtype=float)
    return int(sum(1 for cells in target_cells if len(cells) and m[np.asarray(cells)].mean() >= threshold))


def precision_recall(mean: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> tuple[float, float]:
    """Precision and recall (3.10, 3.11) of the map thresholded at ``threshold`` against
    the cells where the truth is ≥ 0.5. Precision is 1.0 when nothing is predicted, recall
    1.0 when there is nothing to find."""
    pred = np.asarray(mean) >= threshold
    real = np.asarray(truth) >= 0.5
    tp = int(np.sum(pred & real))
    fp = int(np.sum(pred & ~real))
    fn = int(np.sum(~pred & real))
    precision = tp / (tp + fp) if tp + fp else 1.0
    recall = tp / (tp + fn) if tp + fn else 1.0
    return precision, recall


def map_metrics(belief, truth: np.ndarray, target_cells: Sequence[np.ndarray], threshold: float = 0.5) -> dict:
    """Every metric of a belief map, by name.

    Keys: ``rse``, ``trace`` (the covariance trace: the GP's, or for the occupancy grid, whose
    cells are independent Bernoulli variables, Σ p(1 − p)), ``entropy`` (Σ cell entropy in
    nats: exact for the OG; for the GP, that of its mean read as occupancy probabilities),
    ``targets_found``, ``targets_total``, ``precision``, ``recall``.
    """
    from ipp_gym.maps import GaussianProcessMap, entropy

    mean = belief.mean
    p, r = precision_recall(mean, truth, threshold)
    if isinstance(belief, GaussianProcessMap):
        trace = belief.trace()
    else:
        pm = np.clip(mean, 0.0, 1.0)
        trace = float(np.sum(pm * (1.0 - pm)))
    return {
        "rse": rse(mean, truth),
        "trace": trace,
        "entropy": float(entropy(np.clip(mean, 0.0, 1.0)).sum()),
        "targets_found": targets_found(mean, target_cells, threshold),
        "targets_total": len(target_cells),
        "precision": p,
        "recall": r,
    }
