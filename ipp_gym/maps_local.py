"""A Gaussian-process belief that scales to large fields: local GPs on overlapping windows.

Map type ``local_gp`` (issue 15). The dense :class:`~ipp_gym.maps.GaussianProcessMap` keeps
the whole n × n covariance: 160,000 cells (300 m × 300 m at 0.75 m) would need 205 GB and
n²m multiply-adds per update. This map keeps the same prior (Matérn 3/2, the same
hyper-parameters, the same obstacle pseudo-readings) and the same Kalman update, but on
small windows:

* The field is cut into square **tiles** of ``tile_cells`` × ``tile_cells`` cells. Tile t
  owns its cells: the map's mean and variance of a cell are those of its tile.
* Each tile carries a dense GP over its **window**: the tile grown by ``halo_cells`` on
  every side (clipped at the field's edge). The window's prior is the exact marginal of the
  field's prior on those cells; a look updates every window it falls into, with the cells
  of the look inside that window, by the same Kalman equations as the dense map (4.2, 4.3).
* What the approximation drops: a tile's posterior ignores readings farther than the halo
  from its nearest cell, and correlations between cells farther apart than a window.
  With the thesis's length scale (e^1.3 ≈ 3.7 cells) the Matérn 3/2 correlation at a
  6-cell halo is 0.35, but the readings inside the halo screen the farther ones (the
  screening effect of kriging: M. L. Stein, "The screening effect in kriging", Annals of
  Statistics 30(1), 2002), so the error is far smaller than that: tests/test_maps_local.py
  measures it against the dense map on the thesis's world (after 5 random looks the largest
  errors were 0.093 in a cell's mean, 0.067 in a variance — 0.059 of it already in the
  prior next to the building — 0.3 % in the trace and 1.3 % in a look's gain; after 30
  looks 3e-4 in a mean) and checks that a halo covering the field gives the dense map
  exactly. The "0.35" above is why it is not smaller: the halo is a trade of accuracy for
  memory, (tile + 2·halo)⁴/tile² numbers a cell. The construction is the domain-decomposition
  ("local GP with overlap") family: C. Park, J. Z. Huang and Y. Ding, "Domain decomposition
  approach for fast Gaussian process regression of large spatial data sets", JMLR 12, 2011;
  R. B. Gramacy and D. W. Apley, "Local Gaussian process approximation for large computer
  experiments", JCGS 24(2), 2015. docs/architecture.md gives the reasoning against the
  other candidates (a sparse-precision GMRF, a low-rank posterior).

Cost. An update touches the windows its cells fall into (a 150-cell look: about 4 to 9),
each a dense rank-m downdate of a w × w covariance (w ≤ (tile + 2·halo)² cells, 576 at
the defaults): independent of the field's size. Memory is one w × w block per window ever
touched (windows never touched cost nothing: their prior is rebuilt on demand), at most
n·(tile + 2·halo)⁴/tile² numbers: 1.5 GB at 160,000 cells in ``float32`` (the default
storage; updates and gains are computed in float64, the planner's sequential variances in the
storage precision). Copies share windows (an update replaces a
window's arrays, never writes into them), so a plan's predicted maps cost only what they
change.

The planner's gain (``gain``: the drop of Σ variance over the field, the thesis's 5.2) is
exact *for this map*: per touched window, the drop of its own cells' variances,
tr(S⁻¹ P_UC P_CU) with S = P_UU + R, U the merged observed cells in the window and C the
tile's cells. It never reads a window the shots do not reach.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Sequence

import numpy as np
from scipy.linalg import blas, lapack, solve_triangular

from ipp_gym.grid import Grid
from ipp_gym.maps import MAP_TYPES, _cholesky_lower, _noise_of, matern32, merge_shots
from ipp_gym.sensors import GaussianNoise, Measurement, Shot

__all__ = ["LocalGPMap", "TileLayout"]

_DTYPES = {"float32": np.float32, "float64": np.float64}
#: prior windows next to buildings kept for re-reading (float64; 2.7 MB each at 24 x 24 cells)
_FRESH_CACHE_WINDOWS = 48


_LAYOUTS: dict = {}
#: the pinned prior of a tile's core by its window's obstacle pattern (:meth:`LocalGPMap._pin_core`):
#: (mean, variance) of the core's cells, read-only; ~1 KB each, least recently used dropped
_PINNED: OrderedDict = OrderedDict()
_PINNED_MAX = 8192
#: the largest field whose layout keeps a cell -> windows table for :meth:`TileLayout.split`
#: (2 int32 tables of n x K, K <= 9: 72 MB at this size); larger fields scan
_TABLE_MAX_CELLS = 1_000_000


class TileLayout:
    """Tiles and windows of a grid (pure geometry; no GP).

    Tile (a, b) covers rows [a·T, (a+1)·T) and columns [b·T, (b+1)·T) (clipped); its window
    adds ``halo`` cells on each side (clipped). Tile ids are a·n_tx + b.
    """

    def __init__(self, grid: Grid, tile: int, halo: int) -> None:
        if int(tile) < 1:
            raise ValueError(f"local_gp.tile_cells must be >= 1, got {tile}")
        if not 0 <= int(halo) <= int(tile):
            raise ValueError(f"local_gp.halo_cells must be in [0, tile_cells = {tile}], got {halo}")
        self.grid = grid
        self.tile = int(tile)
        self.halo = int(halo)
        self.n_ty = -(-grid.ny // self.tile)
        self.n_tx = -(-grid.nx // self.tile)
        self._cache: dict[int, tuple] = {}

    @classmethod
    def shared(cls, grid: Grid, tile: int, halo: int) -> "TileLayout":
        """The layout of ``grid`` at these tiles, one per (grid, tile, halo) in the process: pure
        geometry, so maps share it and its windows' index cache (a reset then rebuilds none)."""
        key = (grid, tile, halo)
        hit = _LAYOUTS.get(key)
        if hit is None:
            hit = cls(grid, tile, halo)
            if len(_LAYOUTS) > 16:
                _LAYOUTS.clear()
            _LAYOUTS[key] = hit
        return hit

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_table", None)  # rebuilt on the first split after unpickling
        return state

    @property
    def n_tiles(self) -> int:
        return self.n_ty * self.n_tx

    def window(self, t: int) -> tuple:
        """(y0, x0, wy, wx, cells, core_local, core_global) of tile ``t``'s window: its origin
        and size in cells, its global cells (row-major), and the tile's own cells as local
        indices into the window and as global indices."""
        hit = self._cache.get(t)
        if hit is not None:
            return hit
        g, T, h = self.grid, self.tile, self.halo
        a, b = divmod(int(t), self.n_tx)
        y0, y1 = max(a * T - h, 0), min((a + 1) * T + h, g.ny)
        x0, x1 = max(b * T - h, 0), min((b + 1) * T + h, g.nx)
        wy, wx = y1 - y0, x1 - x0
        cells = (np.arange(y0, y1)[:, None] * g.nx + np.arange(x0, x1)[None, :]).ravel()
        cy = np.arange(a * T, min((a + 1) * T, g.ny))
        cx = np.arange(b * T, min((b + 1) * T, g.nx))
        core_local = ((cy - y0)[:, None] * wx + (cx - x0)[None, :]).ravel()
        core_global = (cy[:, None] * g.nx + cx[None, :]).ravel()
        for a in (cells, core_local, core_global):
            a.setflags(write=False)  # shared by every map on this layout
        out = (y0, x0, wy, wx, cells, core_local, core_global)
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[t] = out
        return out

    def owner(self, cells: np.ndarray) -> np.ndarray:
        """The tile that owns each cell."""
        cells = np.asarray(cells, dtype=np.intp)
        iy, ix = np.divmod(cells, self.grid.nx)
        return (iy // self.tile) * self.n_tx + ix // self.tile

    def split(self, cells: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """For every window that ``cells`` fall into: (positions into ``cells``, local
        indices into that window), tiles in increasing order, positions in input order.

        Read from a per-cell table of the windows each cell falls into (built once per layout
        by :meth:`_split_scan` over every cell; at most 9 windows a cell, 4 when halo ≤ tile/2),
        so a look's split is a gather and one stable sort (issue 29: the scan cost ~0.5 ms a
        call on the learning map, this ~0.05 ms). Fields above :data:`_TABLE_MAX_CELLS` scan."""
        cells = np.asarray(cells, dtype=np.intp)
        if cells.size == 0:
            return {}
        table = self._membership()
        if table is None:
            return self._split_scan(cells)
        tab_t, tab_l = table
        tt = tab_t[cells]
        valid = tt >= 0
        where, col = np.nonzero(valid)  # row-major: by position, then column
        tiles = tt[where, col]
        local = tab_l[cells[where], col]
        order = np.argsort(tiles, kind="stable")  # by tile; positions stay in input order
        tiles, where, local = tiles[order], where[order], local[order].astype(np.intp)
        cuts = (np.flatnonzero(tiles[1:] != tiles[:-1]) + 1).tolist()
        out = {}
        for i0, i1 in zip([0, *cuts], [*cuts, tiles.size]):
            out[int(tiles[i0])] = (where[i0:i1], local[i0:i1])
        return out

    def _membership(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(tiles (n, K), local indices (n, K)) of the windows each cell falls into, int32,
        -1 past a cell's last window; None above :data:`_TABLE_MAX_CELLS` cells."""
        table = getattr(self, "_table", False)
        if table is not False:
            return table
        n = self.grid.n
        if n > _TABLE_MAX_CELLS:
            self._table = None
            return None
        parts = self._split_scan(np.arange(n))
        tiles = np.concatenate([np.full(p.size, t, dtype=np.int32) for t, (p, _) in parts.items()])
        cells = np.concatenate([p for p, _ in parts.values()])
        local = np.concatenate([li for _, li in parts.values()]).astype(np.int32)
        order = np.argsort(cells, kind="stable")  # by cell, tiles increasing within one
        tiles, cells, local = tiles[order], cells[order], local[order]
        counts = np.bincount(cells, minlength=n)
        first = np.concatenate(([0], np.cumsum(counts)[:-1]))
        col = np.arange(cells.size) - first[cells]
        k = int(counts.max())
        tab_t = np.full((n, k), -1, dtype=np.int32)
        tab_l = np.full((n, k), -1, dtype=np.int32)
        tab_t[cells, col] = tiles
        tab_l[cells, col] = local
        for a in (tab_t, tab_l):
            a.setflags(write=False)
        self._table = (tab_t, tab_l)
        return self._table

    def _split_scan(self, cells: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """:meth:`split` by scanning the 3 × 3 tiles around each cell (no table)."""
        cells = np.asarray(cells, dtype=np.intp)
        if cells.size == 0:
            return {}
        g, T, h = self.grid, self.tile, self.halo
        iy, ix = np.divmod(cells, g.nx)
        pos = np.arange(cells.size)
        parts_t, parts_p = [], []
        for da in (-1, 0, 1):
            a = iy // T + da
            oky = (a >= 0) & (a < self.n_ty) & (iy >= a * T - h) & (iy < (a + 1) * T + h)
            if not oky.any():
                continue
            for db in (-1, 0, 1):
                b = ix // T + db
                ok = oky & (b >= 0) & (b < self.n_tx) & (ix >= b * T - h) & (ix < (b + 1) * T + h)
                if ok.any():
                    parts_t.append((a * self.n_tx + b)[ok])
                    parts_p.append(pos[ok])
        tiles = np.concatenate(parts_t)
        where = np.concatenate(parts_p)
        order = np.lexsort((where, tiles))
        tiles, where = tiles[order], where[order]
        a, b = np.divmod(tiles, self.n_tx)
        y0 = np.maximum(a * T - h, 0)
        x0 = np.maximum(b * T - h, 0)
        wx = np.minimum((b + 1) * T + h, g.nx) - x0
        local = ((iy[where] - y0) * wx + (ix[where] - x0)).astype(np.intp)
        cuts = np.flatnonzero(np.diff(tiles)) + 1
        starts = np.concatenate(([0], cuts))
        ends = np.concatenate((cuts, [tiles.size]))
        out = {}
        for i0, i1 in zip(starts.tolist(), ends.tolist()):
            out[int(tiles[i0])] = (where[i0:i1], local[i0:i1])
        return out


_PRIOR_BLOCKS: dict = {}
#: the window update's LAPACK/BLAS routines by the precision it computes in
_LAPACK = {np.float64: (lapack.dpotrf, lapack.dtrtrs, blas.dgemm),
           np.float32: (lapack.spotrf, lapack.strtrs, blas.sgemm)}


def _prior_block(wy: int, wx: int, length: float, signal_var: float) -> np.ndarray:
    """The Matérn 3/2 prior covariance of a wy × wx window (stationary: the same for every
    window of that size), float64, read-only, cached."""
    key = (wy, wx, length, signal_var)
    hit = _PRIOR_BLOCKS.get(key)
    if hit is None:
        yy, xx = np.divmod(np.arange(wy * wx), wx)
        d = np.hypot(yy[:, None] - yy[None, :], xx[:, None] - xx[None, :])
        hit = matern32(d, length, signal_var)
        hit.setflags(write=False)
        if len(_PRIOR_BLOCKS) > 32:
            _PRIOR_BLOCKS.clear()
        _PRIOR_BLOCKS[key] = hit
    return hit


def _kalman_block(mean: np.ndarray, cov: np.ndarray, li: np.ndarray, z: np.ndarray | None,
                  r: np.ndarray, dtype=np.float64) -> tuple[np.ndarray, np.ndarray]:
    """The Kalman update (4.2, 4.3) of one window through local indices ``li``: new arrays
    (the mean float64, the covariance in ``dtype``, the precision of the computation), the
    inputs untouched. S = P_UU + R = L Lᵀ, X = P_{:,U} L⁻ᵀ; μ⁺ = μ + X L⁻¹ (z − μ_U),
    P⁺ = P − X Xᵀ. LAPACK and BLAS are called directly (?potrf, ?trtrs, ?gemm: the routines
    scipy's wrappers call, so the same bits; a small window's update is mostly call overhead)."""
    potrf, trtrs, gemm = _LAPACK[dtype]
    p = np.array(cov, dtype=dtype)  # the one copy of the window (C order)
    m = li.size
    rows = p.take(li, axis=0)  # P_U (m, w)
    s = rows.take(li, axis=1)
    s.flat[::m + 1] += r
    chol, info = potrf(s, lower=1, clean=1, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"innovation covariance S (local_gp window) is not positive definite "
                                    f"(LAPACK potrf info={info})")
    xt, _ = trtrs(chol, rows, lower=1)  # (m, w): X^T = L^-1 P_U
    if z is not None:
        v = (np.asarray(z, dtype=np.float64) - mean[li]).astype(dtype, copy=False)
        y, _ = trtrs(chol, v, lower=1)
        mean = mean + xt.T @ y
    # P -= X X^T in place: p.T is p's F-ordered view and, P being symmetric, the same matrix
    out = gemm(-1.0, xt, xt, beta=1.0, c=p.T, trans_a=1, overwrite_c=1)
    if not np.shares_memory(out, p):  # (not expected: BLAS wrote a copy)
        p = np.ascontiguousarray(out)
    return np.asarray(mean, dtype=np.float64), p


class LocalGPMap:
    """A GP belief on overlapping local windows (see the module docstring).

    Args: as :class:`~ipp_gym.maps.GaussianProcessMap`, and
        tile_cells: the edge of a tile in cells (each tile's cells read their belief from its window).
        halo_cells: how far a window reaches past its tile, in cells (0 … tile_cells).
        dtype: how windows are stored, ``"float32"`` (half the memory) or ``"float64"``;
            updates and gains are computed in float64, sequential variances in this precision.
        compute: the precision of a look's window update, ``"float64"`` (default) or
            ``"float32"`` (the learning map's, issue 29: about twice as fast); the prior's
            pinning under buildings and the gains stay float64.
    """

    uncertainty_kind = "variance"

    def __init__(
        self,
        grid: Grid,
        noise: GaussianNoise | None = None,
        prior_mean: float = 0.1,
        log_length_cells: float = 1.3,
        log_sigma: float = 0.3,
        obstacle_mask: np.ndarray | None = None,
        obstacle_prior: float = 0.02,
        obstacle_noise_var: float = 1e-4,
        tile_cells: int = 12,
        halo_cells: int = 6,
        dtype: str = "float32",
        compute: str = "float64",
    ) -> None:
        if dtype not in _DTYPES:
            raise ValueError(f"local_gp.dtype must be one of {sorted(_DTYPES)}, got {dtype!r}")
        if compute not in _DTYPES:
            raise ValueError(f"local_gp.compute must be one of {sorted(_DTYPES)}, got {compute!r}")
        self.compute = compute
        self._compute = _DTYPES[compute]
        self.grid = grid
        self.noise = noise
        self.layout = TileLayout.shared(grid, int(tile_cells), int(halo_cells))
        self.length_cells = float(np.exp(log_length_cells))
        self.signal_var = float(np.exp(2 * log_sigma))
        self.prior_mean = float(prior_mean)
        self.obstacle_prior = float(obstacle_prior)
        self.obstacle_noise_var = float(obstacle_noise_var)
        self.dtype = dtype
        self._store = _DTYPES[dtype]
        mask = np.zeros(grid.n, dtype=bool) if obstacle_mask is None else np.asarray(obstacle_mask, dtype=bool)
        if mask.shape != (grid.n,):
            raise ValueError(f"obstacle_mask must have shape ({grid.n},), got {mask.shape}")
        self._obstacles = mask
        self._mean = np.full(grid.n, self.prior_mean)
        self._var = np.full(grid.n, self.signal_var)
        #: tile id -> (mean (w,), covariance (w, w)) of every window that differs from its prior
        self._tiles: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        #: recently read prior windows next to buildings (rebuilding one costs a Cholesky of its
        #: obstacle cells); shared by copies, bounded, not pickled
        self._fresh_cache: OrderedDict = OrderedDict()
        if mask.any():  # the pinned prior next to buildings, tile by tile: only the tile's own
            # cells' marginals (a window's full conditioning waits for its first read: _get)
            for t in self.layout.split(np.flatnonzero(mask)):
                self._pin_core(t)

    def _pin_core(self, t: int) -> None:
        """The pinned prior's mean and variance of tile ``t``'s own cells: the window's Matérn
        block conditioned on its obstacle cells' pseudo-readings (O), read on the core C only:
        μ_C = μ₀ + W_Cᵀ L⁻¹(z_O − μ₀), σ²_C = diag P_CC − ‖W_C‖² column by column, with
        S = P_OO + R = L Lᵀ and W_C = L⁻¹ P_OC. The same numbers as :meth:`_fresh`'s window
        on C (to rounding) for the core's columns alone: a reset of a world with new
        buildings costs a fraction of conditioning every window next to them."""
        _, _, wy, wx, cells, core_local, core_global = self.layout.window(t)
        here = self._obstacles[cells]
        # the result depends only on the window's shape, where the core sits in it, where its
        # obstacle cells are and the prior's constants: procedural worlds repeat these patterns
        # (a 4 m building's edge or corner at the same cell offset), so a reset reads them back
        key = (wy, wx, int(core_local[0]), core_local.size, np.packbits(here).tobytes(), self.length_cells,
               self.signal_var, self.prior_mean, self.obstacle_prior, self.obstacle_noise_var)
        hit = _PINNED.get(key)
        if hit is not None:
            try:
                _PINNED.move_to_end(key)
            except KeyError:  # dropped by another thread since the get: the values are still good
                pass
            self._mean[core_global], self._var[core_global] = hit
            return
        obst = np.flatnonzero(here)
        cov = _prior_block(wy, wx, self.length_cells, self.signal_var)
        rows = cov.take(obst, axis=0)
        s = rows.take(obst, axis=1)
        s.flat[::obst.size + 1] += self.obstacle_noise_var
        potrf, trtrs, _ = _LAPACK[np.float64]
        chol, info = potrf(s, lower=1, clean=1, overwrite_a=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"the obstacle pseudo-readings' covariance (local_gp window) is not positive "
                                        f"definite (LAPACK dpotrf info={info})")
        w, _ = trtrs(chol, rows.take(core_local, axis=1), lower=1)  # (m_O, C)
        y, _ = trtrs(chol, np.full(obst.size, self.obstacle_prior - self.prior_mean), lower=1)
        mean_c = self.prior_mean + w.T @ y
        var_c = np.maximum(np.diagonal(cov)[core_local] - np.einsum("ij,ij->j", w, w), 0.0)
        self._mean[core_global] = mean_c
        self._var[core_global] = var_c
        for a in (mean_c, var_c):
            a.setflags(write=False)
        _PINNED[key] = (mean_c, var_c)
        while len(_PINNED) > _PINNED_MAX:
            try:
                _PINNED.popitem(last=False)
            except KeyError:  # emptied by another thread
                break

    # ------------------------------------------------------------------ windows
    def _fresh(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Tile ``t``'s window at the prior: the Matérn block, conditioned on the pseudo-
        readings of its obstacle cells (float64)."""
        _, _, wy, wx, cells, _, _ = self.layout.window(t)
        cov = _prior_block(wy, wx, self.length_cells, self.signal_var)
        mean = np.full(cells.size, self.prior_mean)
        obst = np.flatnonzero(self._obstacles[cells])
        if obst.size:
            mean, cov = _kalman_block(mean, cov, obst, np.full(obst.size, self.obstacle_prior),
                                      np.full(obst.size, self.obstacle_noise_var))
        return mean, cov

    def _get(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Tile ``t``'s window now (its prior if never updated; not stored in the map)."""
        hit = self._tiles.get(t)
        if hit is not None:
            return hit
        cache = self._fresh_cache
        hit = cache.get(t)
        if hit is not None:
            cache.move_to_end(t)
            return hit
        hit = self._fresh(t)
        if hit[1].flags.writeable:  # conditioned on obstacles (a plain prior block is shared anyway)
            hit[1].setflags(write=False)
            cache[t] = hit
            if len(cache) > _FRESH_CACHE_WINDOWS:
                cache.popitem(last=False)
        return hit

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_fresh_cache"] = OrderedDict()
        return state

    def _write_core(self, t: int, mean_w: np.ndarray, cov_w: np.ndarray) -> None:
        _, _, _, _, _, core_local, core_global = self.layout.window(t)
        self._mean[core_global] = mean_w[core_local]
        self._var[core_global] = np.maximum(np.diagonal(cov_w)[core_local], 0.0)

    def _kalman(self, cells: np.ndarray, z: np.ndarray | None, r: np.ndarray) -> None:
        cells = np.asarray(cells, dtype=np.intp)
        for t, (pos, li) in self.layout.split(cells).items():
            mean_w, cov_w = self._get(t)
            mean_w, cov_w = _kalman_block(mean_w, cov_w, li, None if z is None else z[pos], r[pos], self._compute)
            self._write_core(t, mean_w, cov_w)
            self._tiles[t] = (mean_w, cov_w.astype(self._store, copy=False))

    @property
    def windows_stored(self) -> int:
        """How many windows differ from their prior (each holds a w × w block)."""
        return len(self._tiles)

    def nbytes(self) -> int:
        """Bytes held by the stored windows and the field-sized vectors."""
        return int(sum(m.nbytes + c.nbytes for m, c in self._tiles.values()) + self._mean.nbytes + self._var.nbytes)

    # ------------------------------------------------------------------ state
    @property
    def mean(self) -> np.ndarray:
        return self._mean

    @property
    def variance(self) -> np.ndarray:
        return self._var.copy()

    @property
    def uncertainty(self) -> np.ndarray:
        return self.variance

    def trace(self) -> float:
        return float(self._var.sum())

    def total_uncertainty(self) -> float:
        return self.trace()

    @property
    def uncertainty_scale(self) -> float:
        """The prior signal variance (the largest a cell's variance can be)."""
        return self.signal_var

    def mean_image(self) -> np.ndarray:
        return self.grid.to_image(self._mean)

    def uncertainty_image(self) -> np.ndarray:
        return self.grid.to_image(self._var)

    @classmethod
    def from_config(cls, cfg, grid: Grid, obstacle_mask: np.ndarray | None) -> "LocalGPMap":
        """The prior of a scenario's ``map`` section: ``type: local_gp``, the GP prior in
        ``map.gp`` (the same as the dense map's), the windows in ``map.local_gp``."""
        lp = cfg.local_gp
        return cls(grid, prior_mean=cfg.prior_mean, log_length_cells=cfg.gp.log_length_cells,
                   log_sigma=cfg.gp.log_sigma, obstacle_mask=obstacle_mask, obstacle_prior=cfg.obstacle_prior,
                   obstacle_noise_var=cfg.gp.obstacle_noise_var, tile_cells=lp.tile_cells,
                   halo_cells=lp.halo_cells, dtype=lp.dtype, compute=lp.compute)

    def copy(self) -> "LocalGPMap":
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out._mean = self._mean.copy()
        out._var = self._var.copy()
        out._tiles = dict(self._tiles)  # windows are shared: an update replaces, never writes into, them
        return out

    # ------------------------------------------------------------------ updates
    def update(self, measurement: Measurement) -> None:
        """Fuse one look (4.2, 4.3) with the noise σ²(h) of its height, window by window."""
        idx = np.asarray(measurement.cells, dtype=np.intp)
        if idx.size == 0:
            return
        r = np.full(idx.size, _noise_of(measurement, self.noise).variance(measurement.height))
        self._kalman(idx, np.asarray(measurement.values, dtype=float), r)

    def update_many(self, measurements: Sequence[Measurement]) -> None:
        for m in measurements:
            self.update(m)

    def predicted(self, shots: Sequence[Shot]) -> "LocalGPMap":
        """A copy after the shots' covariance update, mean unchanged (5.4)."""
        out = self.copy()
        idx, r = merge_shots(shots, self.noise)
        if idx.size:
            out._kalman(idx, None, r)
        return out

    def gain(self, shots: Sequence[Shot]) -> float:
        """tr(P) − tr(P⁺) of this map for predicted shots (see :meth:`gain_merged`)."""
        idx, r = merge_shots(shots, self.noise)
        return self.gain_merged(idx, r)

    def gain_merged(self, idx: np.ndarray, r: np.ndarray) -> float:
        """The drop of Σ variance when unique cells ``idx`` are observed with merged noise
        ``r``: per window they reach, tr(S⁻¹ P_UC P_CU) = ‖L⁻¹ P_UC‖²_F over the tile's own
        cells C (S = P_UU + R = L Lᵀ). Exact for this map; reads only those windows."""
        idx = np.asarray(idx, dtype=np.intp)
        r = np.asarray(r, dtype=float)
        total = 0.0
        for t, (pos, li) in self.layout.split(idx).items():
            _, cov = self._get(t)
            core = self.layout.window(t)[5]
            s = np.asarray(cov[np.ix_(li, li)], dtype=np.float64)
            s[np.diag_indices_from(s)] += r[pos]
            chol = _cholesky_lower(s, "innovation covariance S (local_gp window)")
            w = solve_triangular(chol, np.asarray(cov[np.ix_(li, core)], dtype=np.float64), lower=True,
                                 check_finite=False)
            total += float(np.einsum("ij,ij->", w, w))
        return total

    def sequential_variances(self, shots: Sequence[Shot]) -> list[np.ndarray]:
        """For each shot, its cells' variances after the *earlier* shots' predicted update,
        each cell read in its own tile's window (as :meth:`update` would leave it).

        Per window, on the block of the cells the shots see there only: read the variances a
        shot's own cells have, then condition the block on that shot (one shot at a time is
        the merged update: their information adds)."""
        cells_list = [np.asarray(s.cells, dtype=np.intp) for s in shots]
        out = [self._var[c].copy() for c in cells_list]
        sizes = [c.size for c in cells_list]
        if len(shots) < 2 or sum(sizes[1:]) == 0:
            return [np.maximum(v, 0.0) for v in out]
        allc = np.concatenate(cells_list)
        label = np.repeat(np.arange(len(shots)), sizes)
        r_of = np.repeat([_noise_of(s, self.noise).variance(s.height) if len(s.cells) else 1.0 for s in shots],
                         sizes)
        offs = np.concatenate(([0], np.cumsum(sizes)))
        owner = self.layout.owner(allc)
        gemm, trsm = blas.get_blas_funcs(("gemm", "trsm"), dtype=self._store)
        for t, (pos, loc) in self.layout.split(allc).items():
            lab = label[pos]
            owned = owner[pos] == t
            if not (owned & (lab > 0)).any():
                continue
            last = int(lab[owned].max())  # the last shot whose own cells are read here
            if int(lab.min()) >= last:
                continue  # no earlier shot in this window: the reads are the current variances
            # C: the cells the earlier shots see here (they condition); R: the last shot's own
            # cells (only their variances are read: a column each, never an R x R block)
            sel_c = lab < last
            sel_r = (lab == last) & owned
            lab_c, pos_c, own_c = lab[sel_c], pos[sel_c], owned[sel_c]
            qc, qci = np.unique(loc[sel_c], return_inverse=True)
            last_use = np.zeros(qc.size, dtype=np.intp)
            np.maximum.at(last_use, qci, lab_c)
            lr = loc[sel_r]
            cur = np.arange(qc.size)  # cells of C still in the block, and where
            at = np.arange(qc.size)
            _, cov = self._get(t)
            # in the windows' storage precision (float32 by default: the reads carry no more
            # digits than the stored covariances; tests/test_maps_local.py bounds the difference).
            # A window never updated is its float64 prior: read it in that precision too.
            st = self._store
            rows = cov.take(qc, axis=0)  # row gathers, then column takes (faster than ix_)
            pcc = rows.take(qc, axis=1).astype(st, copy=False)
            pcr = rows.take(lr, axis=1).astype(st, copy=False)
            dr = np.diagonal(cov)[lr].astype(st)
            for k in np.unique(lab_c).tolist():
                here = lab_c == k
                mine = here & own_c
                if k and mine.any():
                    out[k][pos_c[mine] - offs[k]] = np.diagonal(pcc)[at[qci[mine]]]
                # condition on shot k, keeping only the cells of C a later shot of C sees
                u = at[qci[here]]
                keep = cur[last_use[cur] > k]
                kp = at[keep]
                rows_u = pcc.take(u, axis=0)
                s_u = rows_u.take(u, axis=1)  # C order and symmetric: s_u.T is its F-order self
                s_u[np.diag_indices_from(s_u)] += r_of[pos_c[here]]
                chol = _cholesky_lower(s_u.T, "innovation covariance S (local_gp window)", overwrite=True)
                b = np.concatenate([rows_u.take(kp, axis=1), pcr.take(u, axis=0)], axis=1)
                # X = L^-1 B, as X^T = B^T L^-T (B^T is B's F-order view: solved in place)
                x = trsm(1.0, chol, b.T, side=1, lower=1, trans_a=1, overwrite_b=1).T
                xc, xr = x[:, :kp.size], x[:, kp.size:]
                dr -= np.einsum("ij,ij->j", xr, xr)
                if kp.size == 0:
                    break  # no later shot of C: R's variances are final
                if kp.size < cur.size:
                    pcr = pcr.take(kp, axis=0)
                    pcc = pcc.take(kp, axis=0).take(kp, axis=1)
                    cur = keep
                    at[cur] = np.arange(cur.size)
                # P_CR -= Xc^T Xr and P_CC -= Xc^T Xc, in place through their F-order views
                # (P_CC is symmetric, so its transpose is itself)
                pcr = gemm(-1.0, xr, xc, beta=1.0, c=pcr.T, trans_a=1, overwrite_c=1).T
                pcc = gemm(-1.0, xc, xc, beta=1.0, c=pcc.T, trans_a=1, overwrite_c=1).T
            out[last][pos[sel_r] - offs[last]] = dr
        return [np.maximum(v, 0.0) for v in out]


MAP_TYPES.register("local_gp", LocalGPMap)
