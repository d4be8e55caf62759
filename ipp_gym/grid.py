"""The discretised ground field: cell centres, indices and image layout.

Cells are ``resolution`` metres square. The flat index of cell (row ``iy``, column ``ix``)
is ``iy * nx + ix``; as an image the field is ``(ny, nx)`` with row 0 at ``y_min``
(plot with ``origin="lower"``).
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["Grid"]

_GRIDS: dict = {}


@dataclass(frozen=True)
class Grid:
    """A regular grid over the field.

    Attributes:
        x_min, y_min: lower-left corner of the field [m].
        resolution: cell edge [m], > 0.
        nx, ny: number of cells along x and y.
    """

    x_min: float
    y_min: float
    resolution: float
    nx: int
    ny: int

    def __post_init__(self) -> None:
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"Grid.resolution must be > 0, got {self.resolution}")
        if self.nx < 1 or self.ny < 1:
            raise ValueError(f"Grid needs nx, ny >= 1, got {self.nx}, {self.ny}")

    @classmethod
    def from_extent(cls, x_range, y_range, resolution: float) -> "Grid":
        """A grid covering ``x_range`` × ``y_range`` [m] with cells of ``resolution`` [m].

        Grids are immutable values: one instance per extent is kept in the process (a
        procedural env's reset then reuses its cell centres instead of rebuilding them)."""
        (x0, x1), (y0, y1) = x_range, y_range
        if not resolution > 0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        nx = int(round((x1 - x0) / resolution))
        ny = int(round((y1 - y0) / resolution))
        key = (cls, float(x0), float(y0), float(resolution), nx, ny)
        hit = _GRIDS.get(key)
        if hit is None:
            hit = cls(float(x0), float(y0), float(resolution), nx, ny)
            if len(_GRIDS) > 64:
                _GRIDS.clear()
            _GRIDS[key] = hit
        return hit

    @property
    def n(self) -> int:
        return self.nx * self.ny

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    @property
    def x_max(self) -> float:
        return self.x_min + self.nx * self.resolution

    @property
    def y_max(self) -> float:
        return self.y_min + self.ny * self.resolution

    @cached_property
    def centers(self) -> np.ndarray:
        """(n, 2) cell centres [m] in flat-index order."""
        xs = self.x_min + (np.arange(self.nx) + 0.5) * self.resolution
        ys = self.y_min + (np.arange(self.ny) + 0.5) * self.resolution
        gx, gy = np.meshgrid(xs, ys)
        out = np.stack([gx.ravel(), gy.ravel()], axis=1)
        out.setflags(write=False)
        return out

    @cached_property
    def center_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """(xs (nx,), ys (ny,)): the column and row centre coordinates, the very values of
        :attr:`centers` (a lattice), for tests that factor into a row test times a column test."""
        c = self.centers
        return c[:self.nx, 0], c[::self.nx, 1]

    @cached_property
    def _axis_lists(self) -> tuple[list, list]:
        xs, ys = self.center_axes
        return xs.tolist(), ys.tolist()

    def lattice_span(self, lo: float, hi: float, axis: int) -> tuple[int, int]:
        """[i0, i1): the columns (``axis`` 0) or rows (1) whose centre c has lo <= c < hi, the
        same comparisons on the same centre values as a test of :attr:`center_axes` (the
        centres increase, so the cells that pass are one run, found by bisection)."""
        axis_values = self._axis_lists[axis]
        i0 = bisect_left(axis_values, lo)
        return i0, max(bisect_left(axis_values, hi), i0)

    @cached_property
    def centers3d(self) -> np.ndarray:
        """(n, 3) cell centres on the ground (z = 0)."""
        out = np.concatenate([self.centers, np.zeros((self.n, 1))], axis=1)
        out.setflags(write=False)
        return out

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """Flat indices of the cells containing points ``xy`` (N, 2); -1 outside the field."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        ix = np.floor((xy[:, 0] - self.x_min) / self.resolution).astype(int)
        iy = np.floor((xy[:, 1] - self.y_min) / self.resolution).astype(int)
        ok = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        return np.where(ok, iy * self.nx + ix, -1)

    def cells_in_rect(self, lo_xy, hi_xy) -> np.ndarray:
        """Flat indices of cells whose centres lie in the closed rectangle [lo, hi]."""
        eps = 1e-9 * self.resolution
        r = self.resolution
        ix0 = max(int(np.ceil((lo_xy[0] - self.x_min) / r - 0.5 - 1e-9)), 0)
        ix1 = min(int(np.floor((hi_xy[0] - self.x_min) / r - 0.5 + 1e-9)), self.nx - 1)
        iy0 = max(int(np.ceil((lo_xy[1] - self.y_min) / r - 0.5 - 1e-9)), 0)
        iy1 = min(int(np.floor((hi_xy[1] - self.y_min) / r - 0.5 + 1e-9)), self.ny - 1)
        if ix1 < ix0 or iy1 < iy0:
            return np.empty(0, dtype=np.intp)
        # row-major indices of the block (np.mgrid's, by broadcasting: a tenth of its cost)
        idx = (np.arange(iy0 * self.nx, (iy1 + 1) * self.nx, self.nx)[:, None] + np.arange(ix0, ix1 + 1)).ravel()
        c = self.centers[idx]
        keep = (
            (c[:, 0] >= lo_xy[0] - eps)
            & (c[:, 0] <= hi_xy[0] + eps)
            & (c[:, 1] >= lo_xy[1] - eps)
            & (c[:, 1] <= hi_xy[1] + eps)
        )
        return idx[keep].astype(np.intp)

    def to_image(self, flat: np.ndarray) -> np.ndarray:
        """Flat vector (n,) -> image (ny, nx)."""
        flat = np.asarray(flat)
        if flat.shape != (self.n,):
            raise ValueError(f"expected a vector of {self.n} cells, got shape {flat.shape}")
        return flat.reshape(self.ny, self.nx)

    def to_flat(self, image: np.ndarray) -> np.ndarray:
        """Image (ny, nx) -> flat vector (n,)."""
        image = np.asarray(image)
        if image.shape != self.shape:
            raise ValueError(f"expected an image of shape {self.shape}, got {image.shape}")
        return image.reshape(self.n)

    def distance_matrix_cells(self) -> np.ndarray:
        """(n, n) Euclidean distances between cell centres, in cell units."""
        c = self.centers / self.resolution
        d2 = np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=-1)
        return np.sqrt(d2)
