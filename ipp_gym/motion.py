"""People who move (issue 30): the truth side of a spatio-temporal search.

The thesis searches a "2D non-temporal ground field" and names "search for spatio-temporal
phenomena" as its future work (thesis.txt l. 2108-2111); the released code has no moving
target. The walk here is therefore a reconstruction, stated in full:

* each person is the rectangle of the scenario (``targets`` or ``random_targets``) and keeps
  its size; its centre walks at ``speed_mps`` with heading θ, and θ takes a Gaussian step of
  standard deviation ``turn_std_deg · √step_s`` every ``step_s`` (a Brownian heading: a
  correlated random walk);
* a step that would take the rectangle out of the field, or onto more cells under opaque
  obstacles than it stands on now, is refused: the person stays put and draws a new heading
  uniformly in [0, 2π) (turns away). A person who starts clear of buildings never enters one;
* the person covers the cells whose centres lie in the rectangle (the static truth's rule,
  :func:`ipp_gym.scenario.rect_cells`), less those under opaque obstacles, so at t = 0 the
  truth is the static scenario's, cell for cell;
* the truth is constant over each step: at time t it is the walk after ⌊t / step_s⌋ steps.

Steps are drawn lazily, in order, from the walk's own generator: any sequence of queries
gives the same walk, and a longer budget only draws further. :class:`Walks` is the one place
that knows this; the env and the metrics read :meth:`Walks.cells_at` and :meth:`Walks.truth_at`.
"""

from __future__ import annotations

import math

import numpy as np

from ipp_gym.grid import Grid

__all__ = ["Walks", "occupancy_correlation_time"]

_EPS = 1e-9


class Walks:
    """The people's walks over one episode.

    Args:
        grid: the field's cells.
        obstacle_mask: (n,) cells under opaque obstacles.
        rects: each person's ``(lo, hi)`` corners [m] at t = 0.
        rng: the walk's own generator (drawn from the episode seed).
        speed_mps, turn_std_deg, step_s: :class:`ipp_gym.config.TargetMotion`'s fields.
    """

    def __init__(self, grid: Grid, obstacle_mask: np.ndarray, rects, rng: np.random.Generator, *,
                 speed_mps: float, turn_std_deg: float, step_s: float) -> None:
        self.grid = grid
        self.speed_mps = float(speed_mps)
        self.turn_std_rad = math.radians(float(turn_std_deg))
        self.step_s = float(step_s)
        self._mask = np.asarray(obstacle_mask, dtype=bool)
        self._rng = rng
        lo = np.array([r[0] for r in rects], dtype=float).reshape(-1, 2)
        hi = np.array([r[1] for r in rects], dtype=float).reshape(-1, 2)
        self._half = (hi - lo) / 2
        centre = (lo + hi) / 2
        self._xs = grid.x_min + (np.arange(grid.nx) + 0.5) * grid.resolution
        self._ys = grid.y_min + (np.arange(grid.ny) + 0.5) * grid.resolution
        self._heading = rng.uniform(0.0, 2 * math.pi, size=len(centre))
        self._centres = [centre]  # the centres after k steps, k = 0, 1, ...
        self._blocked = np.array([self._under(c, h) for c, h in zip(centre, self._half)], dtype=int)
        self._cache: tuple[int, list[np.ndarray], np.ndarray] | None = None

    @property
    def count(self) -> int:
        return len(self._half)

    # ------------------------------------------------------------------ geometry
    def _cells(self, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        """The cells whose centres lie in the half-open rectangle ``centre ± half`` (sorted)."""
        lo, hi = centre - half, centre + half
        cols = np.flatnonzero((self._xs >= lo[0] - _EPS) & (self._xs < hi[0] - _EPS))
        rows = np.flatnonzero((self._ys >= lo[1] - _EPS) & (self._ys < hi[1] - _EPS))
        return (rows[:, None] * self.grid.nx + cols[None, :]).reshape(-1)

    def _under(self, centre: np.ndarray, half: np.ndarray) -> int:
        cells = self._cells(centre, half)
        return int(np.count_nonzero(self._mask[cells]))

    def _inside(self, centre: np.ndarray, half: np.ndarray) -> bool:
        g = self.grid
        x_max = g.x_min + g.nx * g.resolution
        y_max = g.y_min + g.ny * g.resolution
        lo, hi = centre - half, centre + half
        return bool(lo[0] >= g.x_min - _EPS and lo[1] >= g.y_min - _EPS and hi[0] <= x_max + _EPS
                    and hi[1] <= y_max + _EPS)

    # ------------------------------------------------------------------ the walk
    def _draw_to(self, k: int) -> None:
        """Draw steps until the centres after ``k`` steps are known."""
        d = self.speed_mps * self.step_s
        turn = self.turn_std_rad * math.sqrt(self.step_s)
        while len(self._centres) <= k:
            now = self._centres[-1]
            self._heading = self._heading + self._rng.normal(0.0, 1.0, size=self.count) * turn
            nxt = now.copy()
            for i in range(self.count):
                cand = now[i] + d * np.array([math.cos(self._heading[i]), math.sin(self._heading[i])])
                under = self._under(cand, self._half[i]) if self._inside(cand, self._half[i]) else None
                if under is not None and under <= self._blocked[i]:
                    nxt[i] = cand
                    self._blocked[i] = under
                else:  # refused: stay, and turn to a fresh heading
                    self._heading[i] = self._rng.uniform(0.0, 2 * math.pi)
            self._centres.append(nxt)

    def step_index(self, t_s: float) -> int:
        """The walk's step at time ``t_s`` [s]: ⌊t / step_s⌋ (t < 0 reads step 0)."""
        return max(int(math.floor(float(t_s) / self.step_s + 1e-9)), 0)

    def centres_at(self, t_s: float) -> np.ndarray:
        """(count, 2) the people's centres [m] at time ``t_s``."""
        k = self.step_index(t_s)
        self._draw_to(k)
        return self._centres[k].copy()

    def _at(self, t_s: float) -> tuple[list[np.ndarray], np.ndarray]:
        k = self.step_index(t_s)
        if self._cache is not None and self._cache[0] == k:
            return self._cache[1], self._cache[2]
        self._draw_to(k)
        cells = []
        truth = np.zeros(self.grid.n)
        for c, h in zip(self._centres[k], self._half):
            got = self._cells(c, h)
            got = got[~self._mask[got]]
            got.setflags(write=False)
            cells.append(got)
            truth[got] = 1.0
        truth.setflags(write=False)
        self._cache = (k, cells, truth)
        return cells, truth

    def cells_at(self, t_s: float) -> list[np.ndarray]:
        """Each person's cells at time ``t_s`` (read-only arrays)."""
        return self._at(t_s)[0]

    def truth_at(self, t_s: float) -> np.ndarray:
        """The ground truth (n,) at time ``t_s``: 1 on the people's cells (read-only)."""
        return self._at(t_s)[1]


def occupancy_correlation_time(truths: "list[np.ndarray]", step_s: float, max_lag_s: float = 20.0) -> float:
    """The correlation time [s] of the cells' occupancy under the walk: ∫ ρ(t) dt over
    [0, ``max_lag_s``] of the autocorrelation ρ of the truth's cells, pooled over episodes,
    the trapezoid rule on the walk's steps. For the map's time model, whose cells decorrelate
    as e^(−t/τ) (∫ = τ), it is the τ that matches the walk (how the moving scenarios choose
    ``map.time_constant_s``; tests/test_moving.py measures it).

    Args:
        truths: per episode, a (T, cells) array of the truth at each step (the cells under
            buildings left out: they are never occupied).
        step_s: the time between rows.
    """
    lags = int(round(max_lag_s / step_s))
    num = np.zeros(lags + 1)
    den = 0.0
    for x in truths:
        x = np.asarray(x, dtype=float)
        d = x - x.mean()
        den += float((d * d).mean())
        num += [float((d[: len(d) - k] * d[k:]).mean()) for k in range(lags + 1)]
    rho = num / den
    return float(np.trapezoid(rho, dx=step_s))
