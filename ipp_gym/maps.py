"""Belief maps over the ground field: a Gaussian process and an occupancy grid.

Thesis 3.2, 4.2 and 4.3. Both maps share one small protocol (:class:`BeliefMap`): fuse a
:class:`~ipp_gym.sensors.Measurement`, predict the effect of :class:`~ipp_gym.sensors.Shot`
s without readings (for planning), report the mean, the per-cell uncertainty and its total,
and copy themselves. Neither knows about worlds, trajectories or Gymnasium.

Gaussian process (:class:`GaussianProcessMap`)
    Prior: constant mean over the cell centres with a Matérn 3/2 covariance (3.1), distances
    in cell units (the thesis's code: log-hyperparameters [1.3, 0.3], i.e. length e^1.3 ≈ 3.7
    cells and signal variance (e^0.3)² ≈ 1.82). Cells under opaque obstacles hold no
    targets: the prior is conditioned on a reading of ``obstacle_prior`` there with a tiny
    noise variance (GP regression 3.2), which lowers both the mean and the variance inside
    buildings and, through the correlations, the mean next to them (Fig. 3.2).

    Update: the Kalman filter 4.2–4.3 through the observed indices U only — never the dense
    H or K. With S = P_UU + R = L Lᵀ (Cholesky) and X = P_{:,U} L⁻ᵀ:

        μ⁺ = μ + X L⁻¹ (z − μ_U),        P⁺ = P − X Xᵀ.

    The rank-m downdate is a BLAS ``dsyrk`` on the upper triangle, which is the copy of P
    kept valid (the lower triangle is stale after an update; :attr:`covariance` mirrors it
    on request). Every call in this hot path goes to SciPy's BLAS/LAPACK (one library, see
    docs/architecture.md).

    Information gain of predicted shots without the posterior (5.2):
    tr(P) − tr(P⁺) = tr(S⁻¹ (P²)_UU) over the unique observed cells U, repeated looks of a
    cell merged into one with noise 1/Σ(1/r_i) (exact for the covariance: their
    information adds). P² is computed once per map state and cached.

    Precision (``dtype``): the covariance is stored and updated in float64 by default (the
    thesis's ids, the harness). ``dtype="float32"`` stores P and runs the update's BLAS
    (trsm, syrk, gemv) in single precision, about twice as fast (the O(n²m) downdate is the
    GP env's step cost); the prior and its obstacle pinning are computed in float64 and
    rounded once, the innovation covariance S and its Cholesky factor stay float64, and the
    mean, the variances and the trace are reported in float64. The learnable ``-v1`` GP ids
    use it. A method that needs double-precision work (the planner's gain, P²) upcasts. The
    thesis is silent on precision; the released code keeps P in double
    (tmplanner_continuous/include/tmplanner_continuous/grid_map.h, ``Eigen::MatrixXd``), as
    float64 does here: float32 is this project's speed choice for the learnable ids only.

Occupancy grid (:class:`OccupancyGridMap`)
    Independent Bernoulli cells in log-odds (3.4, 3.5), updated by l ← l + logit(P(t | z, h))
    (4.4) with the classifier's inverse model. As in the thesis's released code the prior
    term of 4.4 is not subtracted: the inverse model is relative to an uninformed 0.5 while
    the map starts at ``prior_mean`` (0.1; 0.02 under buildings) — subtracting logit(0.1) would
    make a "no target" reading raise the belief. Log-odds are clamped to ±``clamp_logodds``.
    Entropy (3.6, with the sign that makes it positive) is in nats. The predicted update
    takes each cell's most probable reading (z = 1 where p > 0.5) as 5.4 describes.

Time (``time_constant_s``, issue 30; a reconstruction: the thesis's field is "non-temporal",
l. 2109, and the released code has no predict step)
    With a time constant τ the belief is of a field that forgets: between looks every cell
    relaxes toward its prior (μ₀, P₀: the prior with its pinning under buildings). Over
    Δt, with a = e^(−Δt/τ):

    * GP: the field is μ₀ + d(t) with d an Ornstein–Uhlenbeck process of stationary
      covariance P₀, i.e. the separable space–time kernel P₀(x, x′)·e^(−|t−t′|/τ). Its Kalman
      predict is exact: μ ← μ₀ + a(μ − μ₀), P ← a²P + (1 − a²)P₀.
    * OG: each cell is a two-state Markov chain with stationary probability p₀ and
      relaxation time τ, whose exact predict is p ← p₀ + a(p − p₀) (in probabilities; the
      log-odds follow).

    Both are semigroups (Δt₁ then Δt₂ is Δt₁ + Δt₂) and return the prior as Δt → ∞
    (tests/test_moving.py). :func:`advance_to` moves a map to a time on the env's clock; a
    map without a time constant ignores it, bit for bit.
"""

from __future__ import annotations

from typing import Iterable, Protocol, Sequence, runtime_checkable

import numpy as np
from scipy.linalg import blas, lapack

from ipp_gym._numpy import clip
from ipp_gym.configio import PositiveFloat, check
from ipp_gym.grid import Grid
from ipp_gym.registry import Registry
from ipp_gym.sensors import GaussianNoise, InverseSensorModel, Measurement, Shot

__all__ = [
    "BeliefMap",
    "MAP_TYPES",
    "GaussianProcessMap",
    "OccupancyGridMap",
    "matern32",
    "merge_shots",
    "entropy",
    "advance_to",
]



def _elapse_interval(belief, dt_s: float) -> float | None:
    """Both maps' ``elapse`` preamble: ``dt_s`` checked (finite, >= 0, named in the error by
    the map's class); ``None`` once the clock has moved when nothing decays (no time
    constant, or ``dt_s`` 0), else the interval, the map then decaying and moving its clock."""
    dt = float(dt_s)
    if not (np.isfinite(dt) and dt >= 0):
        raise ValueError(f"{type(belief).__name__}.elapse: dt_s must be finite and >= 0, got {dt_s!r}")
    if belief.time_constant_s is None or dt == 0.0:
        belief.time_s = belief.time_s + dt
        return None
    return dt


@runtime_checkable
class BeliefMap(Protocol):
    """Everything the env, the metrics, the objectives and the planners call on a map.

    A new map type implements these and registers its class in :data:`MAP_TYPES` (with a
    ``from_config(map_config, grid, obstacle_mask)`` classmethod that builds its prior);
    nothing else in the library names map classes. A map never sees the sensor: each
    :class:`~ipp_gym.sensors.Shot` and :class:`~ipp_gym.sensors.Measurement` carries the
    models fusing it needs. Optional: ``sequential_variances(shots)`` (each shot's cell
    variances after the earlier shots), which the acquisition objective uses when present;
    without it the cells are read as independent Bernoulli variables (variance p(1 − p)).
    """

    grid: Grid
    #: what ``uncertainty`` is: "variance" (a covariance's diagonal) or "entropy" (nats);
    #: objectives that reduce one of them need a map of that kind
    uncertainty_kind: str

    @property
    def mean(self) -> np.ndarray: ...  # (n,) estimate of target occupancy

    @property
    def uncertainty(self) -> np.ndarray: ...  # (n,) variance (GP) or entropy (OG)

    @property
    def uncertainty_scale(self) -> float: ...  # what the observation divides uncertainty by (its prior maximum)

    def total_uncertainty(self) -> float: ...  # Σ uncertainty: what variance/entropy objectives reduce

    def trace(self) -> float: ...  # covariance trace (the OG's independent cells: Σ p(1 − p))

    def mean_image(self) -> np.ndarray: ...  # (ny, nx) mean, row 0 at y_min

    def uncertainty_image(self) -> np.ndarray: ...  # (ny, nx) uncertainty

    def update(self, measurement: Measurement) -> None: ...

    def predicted(self, shots: Sequence[Shot]) -> "BeliefMap": ...

    def gain(self, shots: Sequence[Shot]) -> float: ...  # total_uncertainty drop of the predicted update

    def copy(self) -> "BeliefMap": ...


#: map types by the name a scenario's ``map.type`` gives
MAP_TYPES: Registry[type] = Registry("map type")


def matern32(d: np.ndarray, length: float, signal_var: float) -> np.ndarray:
    """Matérn 3/2 kernel (3.1): σ²(1 + √3 d/l) exp(−√3 d/l)."""
    s = np.sqrt(3.0) * np.asarray(d, dtype=float) / length
    return signal_var * (1.0 + s) * np.exp(-s)


def entropy(p: np.ndarray) -> np.ndarray:
    """Bernoulli entropy in nats, 0 at p ∈ {0, 1}."""
    p = clip(np.asarray(p, dtype=float), 1e-300, 1.0)
    q = clip(1.0 - p, 1e-300, 1.0)
    return -(p * np.log(p) + q * np.log(q))


def _noise_of(look, default: GaussianNoise | None) -> GaussianNoise:
    """The noise model a shot or measurement carries, else the map's default."""
    noise = look.noise if look.noise is not None else default
    if noise is None:
        raise ValueError("this look carries no noise model and the map has no default: make shots with "
                         "Sensor.shot (measurements with Sensor.measure), or build the map with noise=...")
    return noise


def _classifier_of(look, default: InverseSensorModel | None) -> InverseSensorModel:
    """The inverse model a shot or measurement carries, else the map's default."""
    model = look.classifier if look.classifier is not None else default
    if model is None:
        raise ValueError("this look carries no classifier model and the map has no default: make shots with "
                         "Sensor.shot (measurements with Sensor.measure), or build the map with model=...")
    return model


def merge_shots(shots: Iterable[Shot], noise: GaussianNoise | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Unique cells of ``shots`` and the merged noise variance of each: 1/Σ(1/σ²(h_i)), with
    each shot's own noise model (``noise``: the default for shots that carry none)."""
    cells = []
    info = []
    for s in shots:
        if len(s.cells):
            cells.append(np.asarray(s.cells, dtype=np.intp))
            info.append(np.full(len(s.cells), 1.0 / _noise_of(s, noise).variance(s.height)))
    if not cells:
        return np.empty(0, dtype=np.intp), np.empty(0)
    c = np.concatenate(cells)
    w = np.concatenate(info)
    uniq, inv = np.unique(c, return_inverse=True)
    tot = np.zeros(len(uniq))
    np.add.at(tot, inv, w)
    return uniq, 1.0 / tot


def _cholesky_lower(s: np.ndarray, what: str, overwrite: bool = False) -> np.ndarray:
    """Lower Cholesky factor of the symmetric ``s`` in its own precision (LAPACK ?potrf);
    ``overwrite`` lets LAPACK factor an F-contiguous ``s`` in place. ``what`` names the
    matrix in the error."""
    (potrf,) = lapack.get_lapack_funcs(("potrf",), (s,))
    c, info = potrf(s, lower=1, clean=1, overwrite_a=int(overwrite))
    if info != 0:
        raise np.linalg.LinAlgError(f"{what} is not positive definite (LAPACK {potrf.typecode}potrf info={info})")
    return c


_PRIOR_CACHE: dict = {}

#: the covariance precisions of :class:`GaussianProcessMap` by name (``map.gp.dtype``, the
#: envs' ``gp_dtype``)
GP_DTYPES = {"float64": np.float64, "float32": np.float32}


def _matern_prior(grid: Grid, length: float, signal_var: float) -> np.ndarray:
    key = (grid, length, signal_var)
    hit = _PRIOR_CACHE.get(key)
    if hit is None:
        d = grid.distance_matrix_cells()
        hit = np.asfortranarray(matern32(d, length, signal_var))
        hit.setflags(write=False)
        if len(_PRIOR_CACHE) > 8:
            _PRIOR_CACHE.clear()
        _PRIOR_CACHE[key] = hit
    return hit


class GaussianProcessMap:
    """A GP belief over the field with Kalman updates (see the module docstring).

    Args:
        grid: the field.
        noise: the default noise model σ²(h), for looks that carry none (a hand-made
            ``Shot(cells, height)``); a sensor's shots and measurements carry their own.
        prior_mean: constant prior mean (0.1 in the thesis).
        log_length_cells: log of the Matérn length scale in cell units.
        log_sigma: log of the signal standard deviation.
        obstacle_mask: optional bool (n,): cells under buildings.
        obstacle_prior: the belief there.
        obstacle_noise_var: variance of the pseudo-reading that pins it.
        dtype: ``"float64"`` (default) or ``"float32"``: the covariance's storage and the
            update's precision (see the module docstring).
        time_constant_s: the time model's τ [s] (module docstring, "Time"), or None.
    """

    uncertainty_kind = "variance"
    #: the time model's correlation time [s] (None: a static field) and the map's clock [s]
    time_constant_s: float | None = None
    time_s: float = 0.0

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
        dtype: str = "float64",
        time_constant_s: float | None = None,
    ) -> None:
        if time_constant_s is not None:
            check(time_constant_s, PositiveFloat, "GaussianProcessMap.time_constant_s")
        if dtype not in GP_DTYPES:
            raise ValueError(f"GaussianProcessMap.dtype must be one of {list(GP_DTYPES)}, got {dtype!r}")
        self.grid = grid
        self.noise = noise
        self.length_cells = float(np.exp(log_length_cells))
        self.signal_var = float(np.exp(2 * log_sigma))
        self._mean = np.full(grid.n, float(prior_mean))
        self._cov = np.array(_matern_prior(grid, self.length_cells, self.signal_var), order="F", copy=True)
        # P² of this covariance, shared by every copy of the same state (a one-slot holder:
        # the first copy that needs P² computes it for the others, e.g. a team's planning
        # contexts; an update gives the changed map a new, empty holder)
        self._p2: dict = {}
        if obstacle_mask is not None and np.any(obstacle_mask):
            idx = np.flatnonzero(obstacle_mask)
            self._kalman(idx, np.full(idx.size, float(obstacle_prior)), np.full(idx.size, float(obstacle_noise_var)))
        if dtype != "float64":  # the prior and its pinning in float64, rounded once
            self._cov = np.asfortranarray(self._cov, dtype=GP_DTYPES[dtype])
            self._p2 = {}
        if time_constant_s is not None:  # the stationary state the field relaxes to (shared by every copy)
            self.time_constant_s = float(time_constant_s)
            self.time_s = 0.0
            self._prior_mean = self._mean.copy()
            self._prior_cov = self._cov.copy(order="F")
            for arr in (self._prior_mean, self._prior_cov):
                arr.setflags(write=False)

    @property
    def dtype(self) -> str:
        """The covariance's precision, ``"float64"`` or ``"float32"``."""
        return self._cov.dtype.name

    # ------------------------------------------------------------------ state
    @property
    def mean(self) -> np.ndarray:
        return self._mean

    @property
    def variance(self) -> np.ndarray:
        return np.diag(self._cov).astype(np.float64)

    @property
    def uncertainty(self) -> np.ndarray:
        return self.variance

    @property
    def covariance(self) -> np.ndarray:
        """The full symmetric covariance (a new float64 array)."""
        cov = self._cov.astype(np.float64, copy=False)
        up = np.triu(cov)
        return up + np.triu(cov, 1).T

    def trace(self) -> float:
        """tr(P), once per map state (kept in the state's shared holder, with P²)."""
        hit = self._p2.get("trace")
        if hit is None:
            if self._cov.dtype != np.float64:  # summed in float64
                hit = float(np.trace(self._cov, dtype=np.float64))
            else:
                hit = float(np.trace(self._cov))
            self._p2["trace"] = hit
        return hit

    def total_uncertainty(self) -> float:
        return self.trace()

    @property
    def uncertainty_scale(self) -> float:
        """The prior signal variance (the largest a cell's variance can be)."""
        return self.signal_var

    @classmethod
    def from_config(cls, cfg, grid: Grid, obstacle_mask: np.ndarray | None) -> "GaussianProcessMap":
        """The prior of a scenario's ``map`` section (``type: gp``, parameters in ``map.gp``);
        the readings' noise comes with each measurement."""
        return cls(grid, prior_mean=cfg.prior_mean, log_length_cells=cfg.gp.log_length_cells,
                   log_sigma=cfg.gp.log_sigma, obstacle_mask=obstacle_mask, obstacle_prior=cfg.obstacle_prior,
                   obstacle_noise_var=cfg.gp.obstacle_noise_var, dtype=cfg.gp.dtype,
                   time_constant_s=getattr(cfg, "time_constant_s", None))

    def mean_image(self) -> np.ndarray:
        return self.grid.to_image(self._mean)

    def uncertainty_image(self) -> np.ndarray:
        return self.grid.to_image(self.variance)

    def copy(self) -> "GaussianProcessMap":
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out._mean = self._mean.copy()
        out._cov = self._cov.copy(order="F")
        out._p2 = self._p2  # the same holder: P² (read-only) is shared until either map changes
        return out

    def __getstate__(self) -> dict:
        """Pickle the covariance as its upper triangle (the only part the map reads and
        updates: half the bytes) and without the P² cache (rebuilt on demand)."""
        state = dict(self.__dict__)
        n = self._cov.shape[0]
        iu = np.triu_indices(n)
        state["_cov"] = (n, self._cov[iu])
        if "_prior_cov" in state:
            state["_prior_cov"] = (n, self._prior_cov[iu])
        state["_p2"] = {}
        state.pop("_rows", None)  # (older pickles carried a row-index helper)
        return state

    def __setstate__(self, state: dict) -> None:
        state = {**state, "_cov": _unpack_upper(*state["_cov"]), "_p2": {}}
        if "_prior_cov" in state:
            state["_prior_cov"] = _unpack_upper(*state["_prior_cov"])
            state["_prior_cov"].setflags(write=False)
        self.__dict__.update(state)

    # ------------------------------------------------------------------ time
    def elapse(self, dt_s: float) -> None:
        """Predict the belief ``dt_s`` seconds on (module docstring, "Time"): with
        a = e^(−Δt/τ), μ ← μ₀ + a(μ − μ₀) and P ← a²P + (1 − a²)P₀. Without a time
        constant only the clock moves."""
        dt = _elapse_interval(self, dt_s)
        if dt is None:
            return
        a = float(np.exp(-dt / self.time_constant_s))
        self._mean = self._prior_mean + a * (self._mean - self._prior_mean)
        cov = self._cov
        cov *= cov.dtype.type(a * a)
        cov += cov.dtype.type(1.0 - a * a) * self._prior_cov
        self._p2 = {}
        self.time_s = self.time_s + dt

    # ------------------------------------------------------------------ updates
    def _cols(self, idx: np.ndarray) -> np.ndarray:
        """Full symmetric columns P[:, idx] from the valid upper triangle (F-ordered)."""
        a = np.asfortranarray(self._cov[:, idx])
        cov = self._cov
        # below the diagonal, column i of the symmetric P is row i of the upper triangle
        # (a contiguous tail per column: a slice each is ~3x faster than one boolean mask)
        for j, i in enumerate(idx.tolist()):
            a[i + 1:, j] = cov[i, i + 1:]
        return a

    def _block(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """P[rows][:, cols] of the full symmetric covariance, read from the upper triangle."""
        a = self._cov[np.ix_(rows, cols)]
        b = self._cov[np.ix_(cols, rows)].T
        return np.where(rows[:, None] <= cols[None, :], a, b).astype(np.float64, copy=False)

    def sequential_variances(self, shots: Sequence[Shot]) -> list[np.ndarray]:
        """For each shot, the variance of its cells after the *earlier* shots' predicted
        update (the first shot sees the current variance). Exact, and costs only small
        matrices: var_B = diag(P_BB) − diag(P_BA (P_AA + R_A)⁻¹ P_AB)."""
        out = []
        diag = np.diag(self._cov)
        for k, s in enumerate(shots):
            cells = np.asarray(s.cells, dtype=np.intp)
            var = diag[cells].astype(np.float64)
            if k and cells.size:
                idx, r = merge_shots(shots[:k], self.noise)
                if idx.size:
                    s_a = self._block(idx, idx)
                    s_a[np.diag_indices_from(s_a)] += r
                    chol = _cholesky_lower(s_a, "innovation covariance S")
                    w, info = lapack.dtrtrs(chol, self._block(idx, cells), lower=1)
                    var -= np.einsum("ij,ij->j", w, w)
            out.append(np.maximum(var, 0.0))
        return out

    def _kalman(self, idx: np.ndarray, z: np.ndarray | None, r: np.ndarray) -> None:
        idx = np.asarray(idx, dtype=np.intp)
        if idx.size == 0:
            return
        pu = self._cols(idx)
        s = pu[idx, :].astype(np.float64, copy=False) + np.diag(r)  # S and its factor in float64
        chol = _cholesky_lower(s, "innovation covariance S")
        trsm, syrk, gemv = blas.get_blas_funcs(("trsm", "syrk", "gemv"), (self._cov,))  # d... or s...
        x = trsm(1.0, chol.astype(self._cov.dtype, copy=False), pu, side=1, lower=1, trans_a=1,
                 overwrite_b=1)  # X = P_U L^-T
        if z is not None:
            v = np.asarray(z, dtype=float) - self._mean[idx]
            y, info = lapack.dtrtrs(chol, v, lower=1)
            self._mean = self._mean + gemv(1.0, x, y.astype(self._cov.dtype, copy=False))
        self._cov = syrk(-1.0, x, beta=1.0, c=self._cov, trans=0, lower=0, overwrite_c=1)
        self._p2 = {}

    def update(self, measurement: Measurement) -> None:
        """Fuse one look (4.2, 4.3) with the noise σ²(h) of its height."""
        idx = np.asarray(measurement.cells, dtype=np.intp)
        r = np.full(idx.size, _noise_of(measurement, self.noise).variance(measurement.height))
        self._kalman(idx, measurement.values, r)

    def update_many(self, measurements: Sequence[Measurement]) -> None:
        for m in measurements:
            self.update(m)

    def predicted(self, shots: Sequence[Shot]) -> "GaussianProcessMap":
        """A copy after the shots' covariance update, mean unchanged (5.4)."""
        out = self.copy()
        idx, r = merge_shots(shots, self.noise)
        out._kalman(idx, None, r)
        return out

    def p_squared(self) -> np.ndarray:
        """P², computed once per map state (the planning call's one O(n³) product) and
        shared with every copy of that state (:meth:`copy`)."""
        p2 = self._p2.get("p2")
        if p2 is None:
            full = np.asfortranarray(self.covariance)
            p2 = blas.dsymm(1.0, full, full, side=0, lower=0)
            p2.setflags(write=False)
            self._p2["p2"] = p2
        return p2

    def gain(self, shots: Sequence[Shot]) -> float:
        """tr(P) − tr(P⁺) for predicted shots, without forming P⁺ (see :meth:`gain_merged`)."""
        idx, r = merge_shots(shots, self.noise)
        return self.gain_merged(idx, r)

    def gain_merged(self, idx: np.ndarray, r: np.ndarray) -> float:
        """The gain of sorted unique cells ``idx`` observed with merged noise ``r``.

        tr(S⁻¹ A) with S = P_UU + diag(r) and A = (P²)_UU, both symmetric, is the sum of
        their elementwise product: one Cholesky factorisation and inverse of S (LAPACK
        potrf/potri, about m³ flops) and no n-sized work at all.
        """
        idx = np.asarray(idx, dtype=np.intp)
        if idx.size == 0:
            return 0.0
        p2 = self.p_squared()
        sub = self._cov[np.ix_(idx, idx)].astype(np.float64, copy=False)  # idx sorted: its upper triangle is valid
        s = np.triu(sub)
        s += np.triu(sub, 1).T
        s[np.diag_indices_from(s)] += r
        chol = _cholesky_lower(s, "innovation covariance S")
        inv, info = lapack.dpotri(chol, lower=1)  # lower triangle of S⁻¹
        if info != 0:
            raise np.linalg.LinAlgError(f"S could not be inverted (LAPACK dpotri info={info})")
        a = p2[np.ix_(idx, idx)]
        low = np.tril(inv)
        return float(2.0 * np.einsum("ij,ij->", low, a) - np.dot(np.diag(low), np.diag(a)))


class OccupancyGridMap:
    """An occupancy grid in log-odds with the classifier's inverse model (see module doc).

    Args:
        grid: the field.
        model: the default inverse model, for looks that carry none (a sensor's shots and
            measurements carry their own).
        prior_mean: prior occupancy probability (0.1 in the thesis; ``map.prior_mean``).
        obstacle_mask: optional bool (n,): cells under buildings.
        obstacle_prior: their probability (0.02, as the released code).
        clamp_logodds: log-odds are kept within ±clamp_logodds (``map.og.clamp_logodds``).
        time_constant_s: the time model's τ [s] (module docstring, "Time"), or None.
    """

    uncertainty_kind = "entropy"
    #: the time model's correlation time [s] (None: a static field) and the map's clock [s]
    time_constant_s: float | None = None
    time_s: float = 0.0

    def __init__(
        self,
        grid: Grid,
        model: InverseSensorModel | None = None,
        prior_mean: float = 0.1,
        obstacle_mask: np.ndarray | None = None,
        obstacle_prior: float = 0.02,
        clamp_logodds: float = 6.0,
        time_constant_s: float | None = None,
    ) -> None:
        if time_constant_s is not None:
            check(time_constant_s, PositiveFloat, "OccupancyGridMap.time_constant_s")
        if not _finite_logodds(prior_mean):
            raise ValueError(f"OccupancyGridMap.prior_mean must be in (0, 1), got {prior_mean}")
        check(clamp_logodds, PositiveFloat, "OccupancyGridMap.clamp_logodds")
        self.grid = grid
        self.model = model
        self.clamp = float(clamp_logodds)
        self._logodds = np.full(grid.n, _logit(prior_mean))
        if obstacle_mask is not None:
            self._logodds[np.asarray(obstacle_mask, dtype=bool)] = _logit(np.clip(obstacle_prior, 1e-6, 1 - 1e-6))
        np.clip(self._logodds, -self.clamp, self.clamp, out=self._logodds)
        if time_constant_s is not None:  # the stationary probabilities the cells relax to (shared by copies)
            self.time_constant_s = float(time_constant_s)
            self.time_s = 0.0
            self._prior_p = _sigmoid(self._logodds)
            self._prior_p.setflags(write=False)

    @property
    def logodds(self) -> np.ndarray:
        """The cells' log-odds (n,), a read-only view: change them with :meth:`update`, or
        assign a whole new array (``map.logodds = values``, clamped to ±clamp)."""
        view = self._logodds.view()
        view.flags.writeable = False
        return view

    @logodds.setter
    def logodds(self, values) -> None:
        arr = np.array(values, dtype=float).reshape(-1)
        if arr.shape != self._logodds.shape or not np.isfinite(arr).all():
            raise ValueError(f"OccupancyGridMap.logodds must be {self._logodds.shape[0]} finite numbers, "
                             f"got shape {np.shape(values)}")
        self._logodds = clip(arr, -self.clamp, self.clamp)
        self.__dict__.pop("_cache", None)

    def _derived(self, name: str) -> np.ndarray:
        """``mean``, ``uncertainty`` (entropy) or ``pq`` (p(1 − p), the trace's terms) of the
        current log-odds, computed once per map state
        (an env step reads them several times: metrics, reward, observation). Every write
        to the log-odds keeps the cache true (:meth:`update` refreshes the look's cells) or
        drops it."""
        cache = self.__dict__.get("_cache")
        if cache is None:
            cache = self._cache = {}
        value = cache.get(name)
        if value is None:
            mean = cache.get("mean")
            if mean is None:
                mean = cache["mean"] = _sigmoid(self._logodds)
            value = mean if name == "mean" else _DERIVED[name](mean)
            cache[name] = value
        return value

    @property
    def mean(self) -> np.ndarray:
        return self._derived("mean").copy()

    @property
    def uncertainty(self) -> np.ndarray:
        return self._derived("uncertainty").copy()

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_cache", None)  # derived values: recomputed on demand
        return state

    def total_uncertainty(self) -> float:
        return float(self._derived("uncertainty").sum())

    def trace(self) -> float:
        """Σ p(1 − p): the covariance trace of independent Bernoulli cells."""
        return float(self._derived("pq").sum())

    @property
    def uncertainty_scale(self) -> float:
        """ln 2, a Bernoulli cell's largest entropy in nats."""
        return float(np.log(2.0))

    @staticmethod
    def config_problems(cfg) -> list:
        """The map section's rules for an occupancy grid: priors strictly inside (0, 1)."""
        return [((name,), f"must be strictly between 0 and 1 for an og map (finite log-odds) (got {v:.6g})", v)
                for name, v in (("prior_mean", cfg.prior_mean), ("obstacle_prior", cfg.obstacle_prior))
                if not _finite_logodds(v)]

    @classmethod
    def from_config(cls, cfg, grid: Grid, obstacle_mask: np.ndarray | None) -> "OccupancyGridMap":
        """The prior of a scenario's ``map`` section (``type: og``, parameters in ``map.og``);
        the inverse model comes with each measurement."""
        return cls(grid, prior_mean=cfg.prior_mean, obstacle_mask=obstacle_mask,
                   obstacle_prior=cfg.obstacle_prior, clamp_logodds=cfg.og.clamp_logodds,
                   time_constant_s=getattr(cfg, "time_constant_s", None))

    def elapse(self, dt_s: float) -> None:
        """Predict the cells ``dt_s`` seconds on (module docstring, "Time"): with
        a = e^(−Δt/τ), p ← p₀ + a(p − p₀), each cell's two-state Markov chain. Without a
        time constant only the clock moves."""
        dt = _elapse_interval(self, dt_s)
        if dt is None:
            return
        a = float(np.exp(-dt / self.time_constant_s))
        p = self._prior_p + a * (self._derived("mean") - self._prior_p)
        self._logodds = clip(np.log(p) - np.log1p(-p), -self.clamp, self.clamp)
        self.__dict__.pop("_cache", None)
        self.time_s = self.time_s + dt

    def mean_image(self) -> np.ndarray:
        return self.grid.to_image(self.mean)

    def uncertainty_image(self) -> np.ndarray:
        return self.grid.to_image(self.uncertainty)

    def copy(self, *, cache: bool = True) -> "OccupancyGridMap":
        """An independent copy; with its own copy of the derived values unless ``cache``
        is False (a copy about to be changed wholesale)."""
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out._logodds = self._logodds.copy()
        derived = out.__dict__.pop("_cache", None)
        if cache and derived is not None:  # its own arrays (an update changes them in place)
            out._cache = {k: v.copy() for k, v in derived.items()}
        return out

    @staticmethod
    def _delta(model: InverseSensorModel, detections: np.ndarray, height: float) -> np.ndarray:
        p1, p0 = (float(p) for p in model._p1p0_at(height))
        return np.where(detections, _logit(p1), _logit(p0))

    def _apply(self, logodds: np.ndarray, look, detections: np.ndarray) -> None:
        cells = np.asarray(look.cells, dtype=np.intp)
        delta = self._delta(_classifier_of(look, self.model), detections, look.height)
        if cells.size < 2 or (cells[1:] > cells[:-1]).all():  # sorted, distinct (a footprint): one gather
            logodds[cells] = clip(logodds[cells] + delta, -self.clamp, self.clamp)
            return
        np.add.at(logodds, cells, delta)  # a cell listed twice is added twice
        logodds[cells] = clip(logodds[cells], -self.clamp, self.clamp)

    def update(self, measurement: Measurement) -> None:
        """Fuse one look: l ← clamp(l + logit P(t | z, h)) (4.4, prior term as the code),
        with the inverse model the measurement carries. The cached mean and entropy (see
        :meth:`_derived`) follow on the look's cells alone: both are elementwise, so the
        cells' new values are those a full recomputation gives (tested, bit for bit)."""
        self._apply(self._logodds, measurement, np.asarray(measurement.values) > 0.5)
        cache = self.__dict__.get("_cache")
        if cache is None:
            return
        if "mean" not in cache:  # (every other entry is derived from it)
            return
        cells = np.asarray(measurement.cells, dtype=np.intp)
        part = _sigmoid(self._logodds[cells])
        cache["mean"][cells] = part
        for name, of_mean in _DERIVED.items():
            if name in cache:
                cache[name][cells] = of_mean(part)

    def _predict_into(self, logodds: np.ndarray, shots: Sequence[Shot]) -> None:
        for s in shots:
            cells = np.asarray(s.cells, dtype=np.intp)
            if cells.size:
                self._apply(logodds, s, logodds[cells] > 0.0)

    def predicted(self, shots: Sequence[Shot]) -> "OccupancyGridMap":
        """A copy after each shot's most probable readings, in order (5.4)."""
        out = self.copy(cache=False)  # its log-odds change below
        self._predict_into(out._logodds, shots)
        return out

    def gain(self, shots: Sequence[Shot]) -> float:
        """H(before) − H(after) of the predicted update (5.3), on the touched cells only."""
        touched = [np.asarray(s.cells, dtype=np.intp) for s in shots if len(s.cells)]
        if not touched:
            return 0.0
        cells = np.unique(np.concatenate(touched))
        before = entropy(_sigmoid(self._logodds[cells])).sum()
        work = self._logodds.copy()
        self._predict_into(work, shots)
        after = entropy(_sigmoid(work[cells])).sum()
        return float(before - after)


MAP_TYPES.register("gp", GaussianProcessMap)
MAP_TYPES.register("og", OccupancyGridMap)


def advance_to(belief, t_s: float) -> None:
    """Move ``belief`` to time ``t_s`` [s] of the episode's clock: its ``elapse`` over the
    time since its own clock (``time_s``). A map without a time constant (or a map type
    without a time model) is left as it is."""
    if getattr(belief, "time_constant_s", None) is None:
        return
    dt = float(t_s) - float(belief.time_s)
    if dt > 0.0:
        belief.elapse(dt)


def _unpack_upper(n: int, packed: np.ndarray) -> np.ndarray:
    """The symmetric (n, n) F-ordered matrix whose upper triangle is ``packed``."""
    cov = np.zeros((n, n), dtype=packed.dtype, order="F")
    cov[np.triu_indices(n)] = packed
    cov += np.triu(cov, 1).T
    return np.asfortranarray(cov)


def _finite_logodds(p: float) -> bool:
    """A probability with finite log-odds: strictly inside (0, 1)."""
    return 0.0 < p < 1.0


def _logit(p):
    p = np.asarray(p, dtype=float)
    return np.log(p) - np.log1p(-p)


def _bernoulli_var(p: np.ndarray) -> np.ndarray:
    """p(1 − p) of probabilities clipped to [0, 1], cell by cell (the OG's trace terms)."""
    pm = clip(p, 0.0, 1.0)
    return pm * (1.0 - pm)


#: the occupancy grid's cached values derived cell by cell from its mean (see ``_derived``)
_DERIVED = {"uncertainty": entropy, "pq": _bernoulli_var}


def _sigmoid(x):
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=float)))

