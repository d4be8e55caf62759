"""Minimum-snap polynomial trajectories through control waypoints (thesis 5.1, Alg. 4).

A UAV plan is a sequence of control points ``C = [c_0, c_1, ..., c_K]``; ``c_0`` is the
UAV's current position (thesis 5.1: "the first waypoint c1 represents the current UAV
location") and ``c_1..c_K`` are the waypoints a planner chooses. The trajectory joins them
with ``K`` polynomial segments of degree 9 that minimise the integral of squared snap
(Richter, Bry and Roy, "Polynomial trajectory planning for aggressive quadrotor flight in
dense indoor environments", ISRR 2013 / Springer 2016 -- the thesis's ref. [98]). The three
axes are independent problems that share one constraint matrix and one cost matrix, so
they are solved together as three right-hand sides.

Formulation
-----------
Decision variables
    For segment ``k`` (duration ``T_k``, start time ``t_k``) and each axis, the ten
    coefficients ``a_{k,j}`` of ``p_k(tau) = sum_j a_{k,j} tau**j`` in the *normalised*
    time ``tau = (t - t_k) / T_k`` in ``[0, 1]``. Working in normalised time keeps every
    constraint row and the cost matrix O(1) whatever the segment durations are (monomials
    in physical time are badly scaled for long or short segments). Real-time derivatives
    are ``d^m p / dt^m = T_k**-m d^m p / dtau^m``.

Cost
    ``J = sum_k int_0^{T_k} |p_k''''(t)|^2 dt = sum_k T_k**-7 a_k^T Q a_k`` per axis,
    with ``Q_ij = i!/(i-4)! j!/(j-4)! / (i + j - 7)`` for ``i, j >= 4`` (zero otherwise).

Constraints (all linear equalities ``A a = b``)
    * position at both ends of every segment: ``p_k(t_k) = c_k`` and
      ``p_k(t_{k+1}) = c_{k+1}`` -- every control point is hit exactly;
    * the start state: velocity, acceleration and jerk of the first segment at ``t = 0``
      equal the UAV's current ones (zeros by default). If ``State.snap`` is given (as it is
      in states returned by :meth:`Trajectory.state`) the start snap is fixed too, so a
      chain of plans is C4 at every replanning instant; with ``snap=None`` it is free;
    * continuity of derivatives 1..6 (= 2r - 2 for r = 4, snap) at every interior joint.
      This is exactly the smoothness of the true optimum: the minimiser of ``J`` over all
      functions through the waypoints satisfies ``p^(8) = 0`` on each segment
      (Euler--Lagrange), i.e. it is a C6 piecewise septic whose 7th derivative jumps at
      the joints (forcing C7 would raise the cost). So with a free start snap the
      degree-9 solution is that septic spline (the t**8 and t**9 coefficients come out
      ~0) and is also the minimum over the larger C4 class that Richter's formulation
      optimises over;
    * the end: velocity, acceleration and jerk at the last waypoint are fixed to zero by
      default (``end_at_rest=True``, stop-and-go), the end snap is free. This is what the
      thesis's released code does (IPP-SaR, a fork of ETH's tmplanner, calls
      ``makeStartOrEnd`` on the first and last control pose, fixing their derivatives to
      zero), it matches the thesis's loop (fly the plan, take the measurements, replan),
      and both time allocations below assume rest-to-rest segments.
      ``end_at_rest=False`` leaves them free (natural boundary conditions
      ``p'''' = p^(5) = p^(6) = 0`` at the end then follow from optimality) for continuous
      flight chained through :meth:`Trajectory.state`, but the UAV then arrives far faster
      than the reference speed: a single straight segment from rest ends at 3.5 times its
      mean speed (normalised profile ``(35 tau^4 - 21 tau^5 + 7 tau^6 - tau^7) / 20``),
      and from (-10, 0, 13) through (0, 5, 15), (8, -3, 10), (10, 10, 20) at 5 m/s the
      free end is reached at 20.7 m/s (default allocation; peak 4.5 m/s when ending at
      rest), a velocity the next plan would inherit.

Why degree 9
    It is the degree of the released planner (``kPolynomialCoefficients = 10``), it is
    the smallest degree that can hold position..snap at both ends of a segment (Richter's
    N = 2(r + 1) parametrisation), and it leaves room to fix the start snap when chaining
    plans. Degree 7 would suffice for the free-snap problem alone.

Minimum snap, as the thesis says
    The thesis (5.1) specifies minimum-snap segments; its released code sets
    ``kDerivativetoOptimize = ACCELERATION`` (minimum acceleration, velocity and
    acceleration zero at both ends). This module follows the text.

Solver
    The equality-constrained QP ``min a^T H a  s.t.  A a = b`` is solved through its KKT
    conditions by the null-space method: a QR factorisation of ``A^T`` gives a particular
    solution and an orthonormal basis ``Z`` of ``null(A)``; the reduced system
    ``(Z^T H Z) z = -Z^T H a_p`` is symmetric positive definite (snap vanishes only on
    cubics, and a piecewise cubic that is C3 with zero start position, velocity,
    acceleration and jerk is zero), solved by Cholesky for the three axes at once. This
    satisfies the constraints to machine precision (in normalised coefficients) even when
    the cost is badly scaled. Each constraint row is normalised to a unit maximum entry
    and the problem is solved relative to the start position. Positions are hit to
    ~1e-14 m and derivatives up to snap match at the joints to ~1e-9 relative; only
    next to a very short segment (the 0.1 s floor for a repeated waypoint) do the 5th
    and 6th derivatives match to just ~1e-5 relative, as a 0.1 s monomial segment
    carries them in its tiny high coefficients.

Time allocation
    Durations come from the straight-line length ``d`` of each segment, the reference
    speed ``v`` and acceleration ``a`` (defaults 5 m/s and 3 m/s^2):

    * ``"nfabian"`` (default): ``t = 2 d / v * (1 + 6.5 v / a * exp(-2 d / v))``, the
      ``estimateSegmentTimes(vertices, v, a, kFabianConstant = 6.5)`` heuristic of
      mav_trajectory_generation that the thesis's code (IPP-SaR ``tmplanner.cpp``,
      ``createPolynomialTrajectory``) calls. For a single rest-to-rest minimum-snap
      segment it keeps the peak speed below ``1.094 v`` at every length (the septic's
      peak speed is 2.1875 times its mean, and the heuristic's mean speed is at most
      ``v / 2``): a 20 m segment takes 8.03 s and peaks at 5.45 m/s and 2.3 m/s^2.
    * ``"velocity_ramp"``: ``computeTimeVelocityRamp``, the travel time of a trapezoidal
      velocity profile: ``t = 2 sqrt(d / a)`` if ``d < v^2 / a`` (``v`` never reached),
      else ``t = d / v + v / a``. A polynomial cannot follow a trapezoid, so the same
      20 m segment takes 5.67 s but peaks at 7.7 m/s and 4.7 m/s^2.

    Each time is multiplied by ``time_scale`` and then floored at 0.1 s
    (``kMinSegmentTime`` of ``estimateSegmentTimesVelocityRamp``; applied to both methods
    here, which also keeps zero-length segments well posed). Neither method looks at the
    start velocity. Explicit ``segment_times`` override the allocation.

Coefficient layout
    ``Trajectory.coefficients`` has shape ``(K, 3, 10)``: segment, axis (x, y, z),
    power; segment ``k`` is ``p_k(t) = sum_j coefficients[k, :, j] * (t - t_k)**j`` for
    ``t`` in ``[t_k, t_k + T_k]`` -- physical seconds measured from the segment's own start
    time ``t_k = knot_times[k]``, ascending powers.

Measurement times and phase carrying
    A sensor shooting at ``f`` Hz has period ``P = 1/f``. ``phase_s`` is the time already
    elapsed since the last shot when a plan starts (``0 <= phase_s < P``), so the first
    shot of the plan is at ``P - phase_s`` and then every ``P`` up to and including the
    duration; each time is computed as ``t0 + n P`` (no accumulation). The returned
    ``next_phase_s`` is ``duration - last_shot`` (or ``phase_s + duration`` if the plan
    has no shot), which is what the next plan takes as ``phase_s``: shots then stay
    exactly periodic in global time across consecutive plans. The very first plan of an
    episode uses ``phase_s = 0`` (a shot at the start pose, if wanted, is the caller's).
    (The released planner, when scoring a candidate, sampled each plan from its own
    t = 0 -- ``sampleWholeTrajectory(trajectory, 1 / f)`` -- i.e. without a phase.)

Collision checking (Alg. 4)
    :func:`first_contact` samples the trajectory every ``dt`` seconds (both ends
    included), evaluates a signed-distance ``clearance_fn`` on all samples at once, and
    bisects between the last safe and the first unsafe sample. A point is unsafe if its
    clearance is below the UAV radius (or not a number), or its height leaves the
    optional band ``[z_min, z_max]`` (a band on the UAV centre; the radius is not added).
    Obstacles thinner than the sample spacing can be missed, exactly as in Alg. 4 (the
    released code samples at 4 Hz with a 0.5 m radius; the default here is 0.05 s).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from itertools import accumulate
from math import factorial
from typing import Callable

import numpy as np
import scipy.linalg

__all__ = [
    "DEGREE",
    "MIN_SEGMENT_TIME_S",
    "State",
    "Trajectory",
    "first_contact",
    "is_collision_free",
    "NFABIAN_CONSTANT",
    "TIME_ALLOCATIONS",
    "allocate_segment_times",
    "nfabian_time",
    "velocity_ramp_time",
]

DEGREE = 9
"""Polynomial degree of every segment (10 coefficients)."""

MIN_SEGMENT_TIME_S = 0.1
"""Floor on allocated segment durations (``kMinSegmentTime`` of mav_trajectory_generation)."""

NFABIAN_CONSTANT = 6.5
"""``magic_fabian_constant`` of ``estimateSegmentTimes`` (``kFabianConstant`` in the thesis code)."""

_N_COEF = DEGREE + 1
_CONTINUITY_ORDERS = tuple(range(1, 7))  # 2r - 2 = 6 for minimum snap (r = 4)
_END_REST_ORDERS = (1, 2, 3)

ClearanceFn = Callable[[np.ndarray], np.ndarray]


def _falling(j: int, m: int) -> float:
    """Falling factorial ``j (j-1) ... (j-m+1)`` (the m-th derivative factor of t**j)."""
    if m > j:
        return 0.0
    return float(factorial(j) // factorial(j - m))


# _DERIV[m, j] = j!/(j-m)!  (zero for j < m)
_DERIV = np.array([[_falling(j, m) for j in range(_N_COEF)] for m in range(_N_COEF + 1)])

# Normalised snap Gram matrix: int_0^1 (d^4/dtau^4 tau^i)(d^4/dtau^4 tau^j) dtau.
_Q_SNAP = np.zeros((_N_COEF, _N_COEF))
for _i in range(4, _N_COEF):
    for _j in range(4, _N_COEF):
        _Q_SNAP[_i, _j] = _DERIV[4, _i] * _DERIV[4, _j] / (_i + _j - 7)
del _i, _j


def _vec3(value: object, name: str) -> np.ndarray:
    """Return ``value`` as a read-only float array of shape (3,) or raise ValueError."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a 3-vector of numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


#: up to this many times, :meth:`Trajectory.derivative` evaluates each in Python floats
#: (cheaper than the vectorised Horner's numpy calls; the same bits, tested)
_FEW_TIMES = 6

#: the default velocity, acceleration and jerk of a State: one read-only zero vector, shared
#: (a State's arrays are read-only copies, so every default may be this one)
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


def _zeros3() -> np.ndarray:
    return _ZERO3


@dataclass(frozen=True, eq=False)
class State:
    """Kinematic state of the UAV at the start of a plan.

    Attributes:
        position: Position [m], shape (3,).
        velocity: Velocity [m/s], shape (3,); zeros by default.
        acceleration: Acceleration [m/s^2], shape (3,); zeros by default.
        jerk: Jerk [m/s^3], shape (3,); zeros by default.
        snap: Snap [m/s^4], shape (3,), or None (default) to leave the start snap free
            in the optimisation. :meth:`Trajectory.state` fills it in, so a plan chained
            from a previous one is continuous up to snap at the replanning instant.

    All arrays are stored as read-only float copies. Two states compare equal when all
    their arrays are equal. States are not hashable.
    """

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=_zeros3)
    acceleration: np.ndarray = field(default_factory=_zeros3)
    jerk: np.ndarray = field(default_factory=_zeros3)
    snap: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "acceleration", "jerk"):
            value = getattr(self, name)
            if value is not _ZERO3:  # the shared default is already a valid read-only vector
                object.__setattr__(self, name, _vec3(value, f"State.{name}"))
        if self.snap is not None:
            object.__setattr__(self, "snap", _vec3(self.snap, "State.snap"))

    def derivatives(self) -> list[np.ndarray | None]:
        """Return ``[position, velocity, acceleration, jerk, snap]`` (snap may be None)."""
        return [self.position, self.velocity, self.acceleration, self.jerk, self.snap]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, State):
            return NotImplemented
        for a, b in zip(self.derivatives(), other.derivatives()):
            if (a is None) != (b is None):
                return False
            if a is not None and not np.array_equal(a, b):
                return False
        return True

    __hash__ = None  # type: ignore[assignment]


def _positive_finite(value: object, name: str) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from exc
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return x


def velocity_ramp_time(distance: float | np.ndarray, speed_mps: float, accel_mps2: float) -> np.ndarray:
    """Rest-to-rest trapezoidal-profile travel time (``computeTimeVelocityRamp``).

    Args:
        distance: Straight-line length(s) [m], >= 0.
        speed_mps: Reference (cruise) speed v [m/s], > 0.
        accel_mps2: Reference acceleration a [m/s^2], > 0.

    Returns:
        ``2 sqrt(d / a)`` where ``d < v^2 / a`` (triangular profile, v never reached),
        else ``d / v + v / a``; same shape as ``distance``. No minimum time is applied.
    """
    v, a, d = _allocation_args(distance, speed_mps, accel_mps2)
    return np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)


def nfabian_time(
    distance: float | np.ndarray,
    speed_mps: float,
    accel_mps2: float,
    magic_fabian_constant: float = NFABIAN_CONSTANT,
) -> np.ndarray:
    """mav_trajectory_generation's ``estimateSegmentTimes`` heuristic (the thesis code's).

    Args:
        distance: Straight-line length(s) [m], >= 0.
        speed_mps: Reference speed v [m/s], > 0.
        accel_mps2: Reference acceleration a [m/s^2], > 0.
        magic_fabian_constant: The heuristic's constant c (6.5 in the released code).

    Returns:
        ``2 d / v * (1 + c v / a * exp(-2 d / v))``; same shape as ``distance``. No
        minimum time is applied (the formula gives 0 for d = 0).
    """
    v, a, d = _allocation_args(distance, speed_mps, accel_mps2)
    c = float(magic_fabian_constant)
    if not np.isfinite(c) or c < 0:
        raise ValueError(f"magic_fabian_constant must be finite and >= 0, got {magic_fabian_constant!r}")
    return 2.0 * d / v * (1.0 + c * v / a * np.exp(-2.0 * d / v))


def _allocation_args(distance: object, speed_mps: object, accel_mps2: object) -> tuple[float, float, np.ndarray]:
    v = _positive_finite(speed_mps, "speed_mps")
    a = _positive_finite(accel_mps2, "accel_mps2")
    d = np.asarray(distance, dtype=float)
    if not np.isfinite(d).all() or (d < 0).any():
        raise ValueError("distance must be finite and non-negative")
    return v, a, d


_ALLOCATORS = {"nfabian": nfabian_time, "velocity_ramp": velocity_ramp_time}
TIME_ALLOCATIONS = tuple(_ALLOCATORS)
"""Names accepted by ``time_allocation``: ``"nfabian"`` (default) and ``"velocity_ramp"``."""


def allocate_segment_times(
    control_points: np.ndarray,
    speed_mps: float = 5.0,
    accel_mps2: float = 3.0,
    *,
    method: str = "nfabian",
    time_scale: float = 1.0,
    min_time_s: float = MIN_SEGMENT_TIME_S,
) -> np.ndarray:
    """Segment durations for consecutive control points.

    Args:
        control_points: Shape (K + 1, 3), the start position followed by the waypoints.
        speed_mps: Reference speed [m/s].
        accel_mps2: Reference acceleration [m/s^2].
        method: ``"nfabian"`` (:func:`nfabian_time`, the thesis code's) or
            ``"velocity_ramp"`` (:func:`velocity_ramp_time`).
        time_scale: Factor (> 0) applied to every time; > 1 flies slower.
        min_time_s: Floor applied after scaling (``kMinSegmentTime`` = 0.1 s).

    Returns:
        Shape (K,): ``max(time_scale * method_time(|c_{k+1} - c_k|), min_time_s)``.
    """
    if method not in _ALLOCATORS:
        raise ValueError(f"time_allocation must be one of {TIME_ALLOCATIONS}, got {method!r}")
    pts = np.asarray(control_points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
        raise ValueError(f"control_points must have shape (K+1, 3) with K >= 1, got {pts.shape}")
    scale = _positive_finite(time_scale, "time_scale")
    floor = _positive_finite(min_time_s, "min_time_s")
    step = pts[1:] - pts[:-1]  # np.diff
    d = np.sqrt(np.add.reduce(step * step, axis=1))  # numpy.linalg.norm's own arithmetic, inlined
    return np.maximum(scale * _ALLOCATORS[method](d, speed_mps, accel_mps2), floor)


def _imposed_orders(start: State) -> tuple[int, ...]:
    """The start derivative orders (1..4) the plan imposes: those the state carries."""
    derivs = start.derivatives()
    return tuple(m for m in range(1, 5) if derivs[m] is not None)


def _constraint_rows(times: np.ndarray, orders: tuple[int, ...], end_at_rest: bool
                     ) -> tuple[np.ndarray, list[tuple[str, int, float]]]:
    """The rows of A, each scaled by its largest entry, and what each row's right-hand side
    is: ``(kind, index, scale)`` with kind ``"point"`` (control point ``index``), ``"start"``
    (start derivative of order ``index``) or ``"zero"``. A depends on the times only through
    the ratios of the continuity rows (none for one segment)."""
    n_seg = times.shape[0]
    n = n_seg * _N_COEF
    rows: list[np.ndarray] = []
    kinds: list[tuple[str, int, float]] = []

    def add(row: np.ndarray, kind: str, index: int) -> None:
        scale = np.max(np.abs(row))
        rows.append(row / scale)
        kinds.append((kind, index, scale))

    def block(k: int) -> slice:
        return slice(k * _N_COEF, (k + 1) * _N_COEF)

    for k in range(n_seg):
        row = np.zeros(n)
        row[k * _N_COEF] = 1.0  # p_k(tau = 0)
        add(row, "point", k)
        row = np.zeros(n)
        row[block(k)] = 1.0  # p_k(tau = 1)
        add(row, "point", k + 1)

    for m in orders:
        row = np.zeros(n)
        row[m] = _DERIV[m, m]  # m! a_{0,m} = T_0^m * (d^m p / dt^m)(0)
        add(row, "start", m)

    for k in range(n_seg - 1):
        t_a, t_b = times[k], times[k + 1]
        g = min(t_a, t_b)
        for m in _CONTINUITY_ORDERS:
            row = np.zeros(n)
            row[block(k)] = _DERIV[m] * (g / t_a) ** m  # T_a^-m p_k^(m)(1), times g^m
            row[(k + 1) * _N_COEF + m] = -_DERIV[m, m] * (g / t_b) ** m
            add(row, "zero", 0)

    if end_at_rest:
        for m in _END_REST_ORDERS:
            row = np.zeros(n)
            row[block(n_seg - 1)] = _DERIV[m]
            add(row, "zero", 0)

    return np.array(rows), kinds


def _constraint_rhs(kinds: list[tuple[str, int, float]], rel_points: np.ndarray, times: np.ndarray,
                    start: State) -> np.ndarray:
    """The right-hand sides b (m, 3) of :func:`_constraint_rows`' rows."""
    derivs = start.derivatives()
    values = []
    for kind, index, _ in kinds:
        if kind == "point":
            values.append(rel_points[index])
        elif kind == "start":
            values.append(derivs[index] * times[0] ** index)
        else:
            values.append(_ZERO3)
    # each row over its scale: the same division, one call
    return np.array(values, dtype=float) / np.array([scale for _, _, scale in kinds], dtype=float)[:, None]


def _cost_matrix(times: np.ndarray) -> np.ndarray:
    """Block-diagonal snap cost in normalised coefficients, scaled by min(T)^7."""
    weights = (times.min() / times) ** 7
    return scipy.linalg.block_diag(*[w * _Q_SNAP for w in weights])


#: what a min-snap solve needs besides the right-hand sides, for the last few constraint
#: structures (one segment from rest repeats every plan: A, its QR and the reduced cost's
#: Cholesky factor are the same every time; the solve with them is unchanged, bit for bit)
_SOLVER_CACHE: dict = {}
_SOLVER_CACHE_SIZE = 32


def _solver(times: np.ndarray, orders: tuple[int, ...], end_at_rest: bool):
    """``(kinds, q1, r1, z, h, h_red, cho)`` of the constraint structure, cached."""
    n_seg = times.shape[0]
    if n_seg > 1:
        g = np.minimum(times[:-1], times[1:])
        ratios = np.concatenate([g / times[:-1], g / times[1:], times.min() / times])
        key = (n_seg, orders, end_at_rest, ratios.tobytes())
    else:
        key = (1, orders, end_at_rest)
    hit = _SOLVER_CACHE.get(key)
    if hit is not None:
        return hit
    a_mat, kinds = _constraint_rows(times, orders, end_at_rest)
    m, n = a_mat.shape
    q, r = scipy.linalg.qr(a_mat.T)  # A^T = Q R, Q (n, n), R (n, m)
    r1 = r[:m, :m]
    diag = np.abs(np.diag(r1))
    if diag.min() <= 1e-12 * diag.max():
        raise ValueError("degenerate trajectory constraints (linearly dependent); check segment_times")
    q1, z = q[:, :m], q[:, m:]
    h = _cost_matrix(times)
    h_red = z.T @ h @ z
    try:
        cho = scipy.linalg.cho_factor(h_red)
    except np.linalg.LinAlgError:  # pragma: no cover - only for pathological scaling
        cho = None
    hit = (kinds, q1, r1, z, h, h_red, cho)
    if len(_SOLVER_CACHE) >= _SOLVER_CACHE_SIZE:
        _SOLVER_CACHE.pop(next(iter(_SOLVER_CACHE)))
    _SOLVER_CACHE[key] = hit
    return hit


_TRTRS, _POTRS = scipy.linalg.lapack.get_lapack_funcs(("trtrs", "potrs"), (np.zeros((1, 1)),))


def _solve_rt(r: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.solve_triangular(r, b, trans="T")`` for upper-triangular float64
    ``r``: the LAPACK call it makes (on the transposed view when ``r`` is not
    F-contiguous), without its per-call checks; the same bits."""
    if r.flags.f_contiguous:
        x, info = _TRTRS(r, b, lower=0, trans=1, unitdiag=0)
    else:
        x, info = _TRTRS(r.T, b, lower=1, trans=0, unitdiag=0)
    if info != 0:  # pragma: no cover - R's diagonal is checked when it is factored
        raise np.linalg.LinAlgError(f"singular constraint factor (LAPACK dtrtrs info={info})")
    return x


def _cho_solve(cho: tuple, b: np.ndarray) -> np.ndarray:
    """``scipy.linalg.cho_solve(cho, b)`` for float64: its LAPACK call (dpotrs), without
    its per-call checks; the same bits."""
    c, lower = cho
    x, info = _POTRS(c, b, lower=lower)
    if info != 0:  # pragma: no cover
        raise ValueError(f"illegal value in {-info}th argument of internal potrs")
    return x


def _solve_min_snap(
    rel_points: np.ndarray, times: np.ndarray, start: State, end_at_rest: bool
) -> np.ndarray:
    """Normalised coefficients of the minimum-snap solution, shape (K, 3, 10)."""
    kinds, q1, r1, z, h, h_red, cho = _solver(times, _imposed_orders(start), bool(end_at_rest))
    b = _constraint_rhs(kinds, rel_points, times, start)
    x_p = q1 @ _solve_rt(r1, b)  # A x_p = b, x_p in range(A^T)
    g = z.T @ (h @ x_p)
    if cho is not None:
        step = _cho_solve(cho, g)
        step += _cho_solve(cho, g - h_red @ step)  # one refinement step
    else:  # pragma: no cover - only for pathological scaling
        step = np.linalg.lstsq(h_red, g, rcond=None)[0]
    x = x_p - z @ step  # (n, 3)
    return x.reshape(times.shape[0], _N_COEF, 3).transpose(0, 2, 1)


class Trajectory:
    """Piecewise-polynomial 3D trajectory (degree 9 per segment), evaluated vectorised.

    Build one with :meth:`through`; the constructor takes ready-made coefficients.

    Attributes:
        coefficients: Shape (K, 3, 10): segment, axis, ascending power in local physical
            time ``t - knot_times[k]`` (see the module docstring).
        segment_times: Shape (K,), segment durations [s] (>= 0; only :meth:`truncated`
            produces a zero-length segment).
        knot_times: Shape (K + 1,), cumulative segment start times, ``knot_times[0] = 0``.
        duration: Total flight time [s].
        degree: Polynomial degree (9).
    """

    def __init__(self, coefficients: np.ndarray, segment_times: np.ndarray) -> None:
        """Create a trajectory from physical-time coefficients.

        Args:
            coefficients: Shape (K, 3, D + 1), see the class docstring.
            segment_times: Shape (K,), non-negative finite durations [s].

        Raises:
            ValueError: On bad shapes or non-finite values.
        """
        coef = np.array(coefficients, dtype=float)
        times = np.array(segment_times, dtype=float).reshape(-1)
        if coef.ndim != 3 or coef.shape[1] != 3 or coef.shape[0] < 1:
            raise ValueError(f"coefficients must have shape (K, 3, D+1), got {coef.shape}")
        if times.shape != (coef.shape[0],):
            raise ValueError(
                f"segment_times must have shape ({coef.shape[0]},), got {np.shape(segment_times)}"
            )
        if not np.isfinite(coef).all():
            raise ValueError("coefficients must be finite")
        if not np.isfinite(times).all() or (times < 0).any():
            raise ValueError("segment_times must be finite and non-negative")
        self._set(coef, times)

    def _set(self, coef: np.ndarray, times: np.ndarray) -> None:
        self.coefficients = coef
        self.segment_times = times
        self.knot_times = np.array([0.0, *accumulate(times.tolist())])  # np.cumsum's sums, in order
        self.duration = float(self.knot_times[-1])
        self.degree = coef.shape[2] - 1
        self._dcoef: dict = {}
        self._samples: dict = {}
        for arr in (self.coefficients, self.segment_times, self.knot_times):
            arr.setflags(write=False)

    @classmethod
    def _checked(cls, coef: np.ndarray, times: np.ndarray) -> "Trajectory":
        """A trajectory of arrays already known valid (a cut of a valid one): the
        constructor less its checks. It makes them read-only; a valid trajectory's own
        (read-only) arrays, or views of them, may be shared."""
        out = object.__new__(cls)
        out._set(coef, times)
        return out

    # ------------------------------------------------------------------ construction
    @classmethod
    def through(
        cls,
        start: State | np.ndarray,
        waypoints: np.ndarray,
        speed_mps: float = 5.0,
        accel_mps2: float = 3.0,
        *,
        end_at_rest: bool = True,
        segment_times: np.ndarray | None = None,
        time_allocation: str = "nfabian",
        time_scale: float = 1.0,
    ) -> "Trajectory":
        """Minimum-snap trajectory from a start state through waypoints.

        Args:
            start: The UAV's current :class:`State`, or just its position (3,) (then it
                starts at rest with free snap).
            waypoints: Shape (K, 3), K >= 1, the control points after the start.
            speed_mps: Reference speed for time allocation [m/s].
            accel_mps2: Reference acceleration for time allocation [m/s^2].
            end_at_rest: Fix velocity, acceleration and jerk at the last waypoint to zero
                (default: stop-and-go as in the released planner); False leaves them free
                (natural end; see the module docstring for why that flies too fast).
            segment_times: Optional explicit durations, shape (K,), positive; overrides
                the allocation (and ``time_scale``).
            time_allocation: ``"nfabian"`` (default, the thesis code's heuristic) or
                ``"velocity_ramp"`` (trapezoidal profile); see :func:`allocate_segment_times`.
            time_scale: Factor on the allocated times (> 1 flies slower).

        Returns:
            The trajectory; ``position(knot_times[k + 1]) == waypoints[k]``.

        Raises:
            ValueError: Naming the offending argument (shape, non-finite values,
                non-positive speed, acceleration, time scale or segment times).
        """
        if not isinstance(start, State):
            start = State(position=_vec3(start, "start position"))
        try:
            wps = np.array(waypoints, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError("waypoints must be a numeric array of shape (K, 3)") from exc
        if wps.ndim != 2 or wps.shape[1] != 3 or wps.shape[0] < 1:
            hint = " (use waypoints.reshape(1, 3) for a single waypoint)" if wps.shape == (3,) else ""
            raise ValueError(f"waypoints must have shape (K, 3) with K >= 1, got {wps.shape}{hint}")
        bad = ~np.isfinite(wps).all(axis=1)
        if bad.any():
            raise ValueError(
                f"waypoints must be finite; non-finite (NaN/inf) values in rows {np.flatnonzero(bad).tolist()}"
            )
        speed = _positive_finite(speed_mps, "speed_mps")
        accel = _positive_finite(accel_mps2, "accel_mps2")
        points = np.concatenate((start.position[None, :], wps))
        if segment_times is None:
            times = allocate_segment_times(
                points, speed, accel, method=time_allocation, time_scale=time_scale
            )
        else:
            times = np.array(segment_times, dtype=float).reshape(-1) if np.ndim(segment_times) else None
            if times is None or times.shape != (wps.shape[0],):
                raise ValueError(
                    f"segment_times must have shape ({wps.shape[0]},), got {np.shape(segment_times)}"
                )
            if not np.all(np.isfinite(times)) or np.any(times <= 0):
                raise ValueError(f"segment_times must be positive and finite, got {times.tolist()}")
        rel = points - start.position
        norm_coef = _solve_min_snap(rel, times, start, bool(end_at_rest))
        coef = norm_coef / times[:, None, None] ** np.arange(_N_COEF)
        coef[:, :, 0] += start.position
        if not np.isfinite(coef).all():
            raise ValueError("coefficients must be finite")
        return cls._checked(coef, times)  # the shapes and the times are valid by construction

    # ------------------------------------------------------------------ evaluation
    def derivative(self, t: float | np.ndarray, order: int) -> np.ndarray:
        """Derivative of the given order at time(s) ``t``.

        Args:
            t: Scalar or array of shape (T,) [s]; clipped to ``[0, duration]``.
            order: Derivative order, 0 (position) .. degree; higher orders are zero.

        Returns:
            Shape (3,) for scalar ``t``, else (T, 3).
        """
        if isinstance(order, bool) or int(order) != order or order < 0:
            raise ValueError(f"order must be a non-negative integer, got {order!r}")
        order = int(order)
        if type(t) is float or type(t) is np.float64:  # one time, the common case: plain floats
            return self._derivative_at(float(t), order)
        tt = np.asarray(t, dtype=float)
        if tt.ndim > 1:
            raise ValueError(f"t must be a scalar or 1-D array, got shape {tt.shape}")
        if np.isnan(tt).any():
            raise ValueError("t must not contain NaN")
        flat = np.atleast_1d(tt)
        out = np.zeros((flat.shape[0], 3))
        if order <= self.degree:
            if flat.shape[0] <= _FEW_TIMES:  # a few times: each in Python floats (the same bits)
                for i, x in enumerate(flat.tolist()):
                    out[i] = self._derivative_at(x, order)
            else:
                dcoef = self._dcoef_of(order)
                t = np.minimum(np.maximum(flat, 0.0), self.duration)
                if len(self.segment_times) == 1:  # one segment: local time is t, one row of coefficients
                    s, coef = t, dcoef[0][:, :, None]  # (3, P, 1), the same for every time
                else:
                    idx = np.searchsorted(self.knot_times[1:-1], t, side="right")
                    s, coef = t - self.knot_times[idx], dcoef[idx].transpose(1, 2, 0).copy()  # (3, P, T)
                # Horner over powers, vectorised and in place, on (3, T): the times along the
                # inner axis (an inner axis of 3 costs numpy twice the time; the same operations)
                acc = np.zeros((3, flat.shape[0]))
                for j in range(coef.shape[1] - 1, -1, -1):
                    np.multiply(acc, s, out=acc)
                    np.add(acc, coef[:, j], out=acc)
                out = np.ascontiguousarray(acc.T)
        return out[0] if tt.ndim == 0 else out

    def _dcoef_of(self, order: int) -> np.ndarray:
        """The order-th derivative's coefficients (K, 3, P), once per trajectory (order 0:
        the coefficients themselves, which the falling factorials of order 0, all 1, leave
        as they are)."""
        dcoef = self._dcoef.get(order)
        if dcoef is None:
            dcoef = self.coefficients if order == 0 else \
                self.coefficients[:, :, order:] * _falling_row(self.degree, order)
            self._dcoef[order] = dcoef
        return dcoef

    def _derivative_at(self, t: float, order: int) -> np.ndarray:
        """:meth:`derivative` at one time ``t`` (a float): :meth:`_values_at` as an array."""
        return np.array(self._values_at(t, order))

    def _values_at(self, t: float, order: int) -> list[float]:
        """:meth:`derivative` at one time ``t`` (a float), in Python floats, as a list: the
        clamp to ``[0, duration]`` as ``np.minimum(np.maximum(t, 0), duration)`` (signed
        zeros included), the segment as ``np.searchsorted(..., side="right")``, then Horner's
        rule; the same IEEE operations, so the same bits as the array path (tested)."""
        if t != t:
            raise ValueError("t must not contain NaN")
        if order > self.degree:
            return [0.0, 0.0, 0.0]
        dcoef = self._dcoef_of(order)
        lists = self.__dict__.get("_lists")
        if lists is None:
            lists = self._lists = {}
        hit = lists.get(order)
        if hit is None:  # the interior knots and each segment's rows as Python lists, once
            hit = lists[order] = (self.knot_times[1:-1].tolist(), self.knot_times.tolist(), dcoef.tolist())
        inner, knots, rows_by_segment = hit
        t = t if t > 0.0 else 0.0  # np.maximum(-0.0, 0.0) is +0.0 (Python's max keeps -0.0)
        t = t if t < self.duration else self.duration
        k = bisect_right(inner, t)
        s1 = t - knots[k]
        vals = []
        for row in rows_by_segment[k]:
            v = 0.0
            for c in reversed(row):
                v = v * s1 + c
            vals.append(v)
        return vals

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Position at time(s) ``t`` (clipped to ``[0, duration]``): (3,) or (T, 3)."""
        return self.derivative(t, 0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity at time(s) ``t``: (3,) or (T, 3)."""
        return self.derivative(t, 1)

    def state(self, t: float) -> State:
        """Full state (position .. snap) at time ``t``, for chaining the next plan."""
        d = [self.derivative(float(t), m) for m in range(5)]
        return State(position=d[0], velocity=d[1], acceleration=d[2], jerk=d[3], snap=d[4])

    @property
    def start(self) -> State:
        """State at t = 0."""
        return self.state(0.0)

    @property
    def end_state(self) -> State:
        """State at t = duration."""
        return self.state(self.duration)

    @property
    def control_points(self) -> np.ndarray:
        """Positions at the knot times, shape (K + 1, 3): the start and the waypoints."""
        return self.position(self.knot_times)

    def sample(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Uniform samples including both ends.

        Args:
            dt: Maximum spacing [s], > 0; the actual spacing is ``duration / ceil(duration / dt)``.

        Returns:
            ``(times (N,), points (N, 3))``; N = 1 for a zero-length trajectory.
        """
        step = _positive_finite(dt, "dt")
        hit = self._samples.get(step)  # the contact check and the penalty sample alike
        if hit is None:
            if self.duration == 0.0:
                times = np.array([0.0])
            else:
                n = max(1, int(np.ceil(self.duration / step - 1e-9)))
                times = _linspace_from_zero(self.duration, n)
            hit = self._samples[step] = (times, self.position(times))
        return hit[0].copy(), hit[1].copy()

    def measurement_times(self, frequency_hz: float, phase_s: float = 0.0) -> tuple[np.ndarray, float]:
        """Shot times at the sensor frequency, with the phase carried across plans.

        Args:
            frequency_hz: Sensor frequency f [Hz], > 0; the period is P = 1 / f.
            phase_s: Time already elapsed since the last shot when this plan starts,
                in ``[0, P)``.

        Returns:
            ``(times, next_phase_s)``: the shot times ``P - phase_s + n P <= duration``
            (n = 0, 1, ...), and the time elapsed since the last shot at the end of this
            trajectory (``phase_s + duration`` if there was no shot), to pass as
            ``phase_s`` to the next plan.
        """
        return measurement_times(self.duration, frequency_hz, phase_s)

    # ------------------------------------------------------------------ cost, editing
    def snap_cost(self) -> float:
        """Exact integral of ``|snap(t)|^2`` over the whole trajectory [m^2 s^-7].

        Computed from the coefficients: per segment and axis
        ``sum_{i,j>=4} c_i c_j i!/(i-4)! j!/(j-4)! T^(i+j-7) / (i+j-7)``.
        """
        d = self.degree
        if d < 4:
            return 0.0
        j = np.arange(4, d + 1)
        f = np.array([_falling(int(k), 4) for k in j])
        total = 0.0
        for coef, t_seg in zip(self.coefficients, self.segment_times):
            if t_seg == 0.0:
                continue
            # snap(T tau) = sum_i c_i f_i T^(i-4) tau^(i-4); int_0^T = T int_0^1 d tau
            c = coef[:, 4:] * f * t_seg ** (j - 4.0)
            gram = 1.0 / (j[:, None] + j[None, :] - 7.0)  # int_0^1 tau^(i-4) tau^(k-4) d tau
            total += t_seg * float(np.einsum("ai,ij,aj->", c, gram, c))
        return total

    def truncated(self, t_end: float) -> "Trajectory":
        """The same path cut at ``t_end`` (e.g. where the UAV stops at a contact point).

        Args:
            t_end: Cut time [s]; values >= duration return an equal trajectory, 0 gives a
                zero-length trajectory that stays at the start.

        Returns:
            A trajectory with ``duration == min(t_end, duration)`` that coincides with this
            one on ``[0, t_end]``.
        """
        t = float(t_end)
        if not np.isfinite(t) or t < 0.0:
            raise ValueError(f"t_end must be finite and >= 0, got {t_end!r}")
        if t >= self.duration:
            out = Trajectory._checked(self.coefficients, self.segment_times)
            out._dcoef, out._samples = self._dcoef, self._samples  # the same polynomials
            return out
        k = int(np.searchsorted(self.knot_times[1:], t, side="left"))  # segment ending at/after t
        times = self.segment_times[: k + 1].copy()
        times[k] = t - self.knot_times[k]
        out = Trajectory._checked(self.coefficients[: k + 1], times)
        # the first k + 1 segments' polynomials are this one's: their derivative coefficients too
        out._dcoef = {order: d[: k + 1] for order, d in self._dcoef.items()}
        return out

    def __repr__(self) -> str:
        p0 = np.round(self.position(0.0), 3).tolist()
        p1 = np.round(self.position(self.duration), 3).tolist()
        return (
            f"Trajectory(segments={len(self.segment_times)}, duration={self.duration:.3f} s, "
            f"from {p0} to {p1})"
        )


def _linspace_from_zero(stop: float, n: int) -> np.ndarray:
    """``np.linspace(0.0, stop, n + 1)`` for ``n >= 1``, computed as numpy computes it
    (i · (stop / n), the subnormal-step branch included, + 0.0, the last value set to
    ``stop``) without its argument handling (tested equal, bit for bit)."""
    y = np.arange(0, n + 1, dtype=float)
    step = stop / n
    if step == 0:
        y /= n
        y *= stop
    else:
        y *= step
    y += 0.0
    y[-1] = stop
    return y


def measurement_times(duration: float, frequency_hz: float, phase_s: float = 0.0) -> tuple[np.ndarray, float]:
    """Shot times in ``[0, duration]`` at the sensor frequency with the phase carried
    (see :meth:`Trajectory.measurement_times`). Depends only on the duration, so a flight
    that hovers after its plan (the multi-UAV env) uses it with the step's duration."""
    duration = float(duration)
    period = 1.0 / _positive_finite(frequency_hz, "frequency_hz")
    phase = float(phase_s)
    if not math.isfinite(phase) or phase < 0.0 or phase >= period:
        raise ValueError(f"phase_s must be in [0, period={period}), got {phase_s!r}")
    first = period - phase
    if first > duration:
        return np.empty(0), phase + duration
    n = math.floor((duration - first) / period)
    while first + (n + 1) * period <= duration:
        n += 1
    while n > 0 and first + n * period > duration:
        n -= 1
    times = first + np.arange(n + 1) * period
    next_phase = min(max(duration - times[-1], 0.0), math.nextafter(period, 0.0))
    return times, float(next_phase)


def _falling_row(degree: int, order: int) -> np.ndarray:
    """``[j!/(j-order)! for j in order..degree]`` (coefficients of the order-th derivative)."""
    if degree < _DERIV.shape[1] and order < _DERIV.shape[0]:
        return _DERIV[order, order : degree + 1]
    return np.array([_falling(j, order) for j in range(order, degree + 1)])


# ---------------------------------------------------------------------- collision (Alg. 4)
def _unsafe(
    points: np.ndarray,
    clearance_fn: ClearanceFn,
    radius: float,
    z_min: float | None,
    z_max: float | None,
) -> np.ndarray:
    """Boolean mask of unsafe points (clearance < radius or NaN, or outside the z band)."""
    clearance = np.asarray(clearance_fn(points), dtype=float).reshape(-1)
    if clearance.shape[0] != points.shape[0]:
        raise ValueError(
            f"clearance_fn must return one value per point: got {clearance.shape[0]} for {points.shape[0]}"
        )
    bad = ~(clearance >= radius)
    if z_min is not None:
        bad |= points[:, 2] < z_min
    if z_max is not None:
        bad |= points[:, 2] > z_max
    return bad


def _check_collision_args(radius: float, z_min: float | None, z_max: float | None) -> float:
    r = float(radius)
    if not np.isfinite(r) or r < 0:
        raise ValueError(f"radius must be finite and >= 0, got {radius!r}")
    if z_min is not None and z_max is not None and not z_min <= z_max:
        raise ValueError(f"z_min must be <= z_max, got {z_min} > {z_max}")
    return r


def first_contact(
    traj: Trajectory,
    clearance_fn: ClearanceFn,
    radius: float,
    dt: float = 0.05,
    *,
    z_min: float | None = None,
    z_max: float | None = None,
    tol: float = 1e-3,
    clearance_at: Callable[[float, float, float], float] | None = None,
) -> float | None:
    """Earliest time the UAV touches an obstacle or leaves the flight band (Alg. 4).

    Args:
        traj: The trajectory.
        clearance_fn: Signed distance to the nearest obstacle (incl. ground and walls),
            ``points (N, 3) -> (N,)``, evaluated on all samples in one call.
        radius: UAV radius [m]; a point is in contact when its clearance is below it
            (a NaN clearance counts as contact).
        dt: Sample spacing [s] (Alg. 4's sampling); obstacles passed between two samples
            are not seen.
        z_min: Optional lowest allowed height of the UAV centre [m].
        z_max: Optional highest allowed height of the UAV centre [m].
        tol: Bisection stops when the bracket is at most this wide [s].
        clearance_at: Optional ``clearance_fn`` of one point in Python floats,
            ``(x, y, z) -> float``, giving the same value: the bisection then checks its
            midpoints one by one in floats (cheaper than the batched array check).

    Returns:
        None if every sample is safe; 0.0 if the start is unsafe; otherwise a time at
        which the UAV is in contact, at most ``tol`` after the last safe time found by
        bisection between the last safe and the first unsafe sample.
    """
    r = _check_collision_args(radius, z_min, z_max)
    tol = _positive_finite(tol, "tol")
    times, points = traj.sample(dt)
    bad = _unsafe(points, clearance_fn, r, z_min, z_max)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if i == 0:
        return 0.0
    if clearance_at is not None:
        return _bisect_contact_floats(traj, clearance_at, r, z_min, z_max, float(times[i - 1]), float(times[i]), tol)
    return _bisect_contact(traj, clearance_fn, r, z_min, z_max, float(times[i - 1]), float(times[i]), tol)


def _bisect_contact_floats(traj, clearance_at, r, z_min, z_max, lo: float, hi: float, tol: float) -> float:
    """:func:`_bisect_contact` one midpoint at a time in Python floats: the position by
    :meth:`Trajectory.derivative`'s float path, the clearance by ``clearance_at``, the
    verdict as :func:`_unsafe`'s; the same midpoints, verdicts and answer."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        x, y, z = traj._values_at(mid, 0)
        unsafe = not clearance_at(x, y, z) >= r or (z_min is not None and z < z_min) or (
            z_max is not None and z > z_max)
        if unsafe:
            hi = mid
        else:
            lo = mid
    return hi


#: bisection levels evaluated in one vectorised call (2^levels - 1 midpoints)
_BISECT_LEVELS = 6


def _bisect_contact(traj, clearance_fn, r, z_min, z_max, lo: float, hi: float, tol: float) -> float:
    """The bisection of :func:`first_contact` between the last safe time ``lo`` and the
    first unsafe ``hi``: halve while the bracket is wider than ``tol``, keeping the unsafe
    end. Every midpoint the halving could visit in its next :data:`_BISECT_LEVELS` steps is
    computed as the loop computes it (``0.5 * (lo + hi)`` of the same brackets) and checked
    in one call, then the loop walks them: the same midpoints and verdicts, so the same
    answer, bit for bit, as checking one midpoint at a time."""
    while hi - lo > tol:
        # the tree of brackets reachable in _BISECT_LEVELS steps, breadth first
        brackets = [(lo, hi)]
        mids: list[float] = []
        for _ in range(_BISECT_LEVELS):
            nxt = []
            for a, b in brackets:
                if b - a > tol:
                    m = 0.5 * (a + b)
                    mids.append(m)
                    nxt.extend(((a, m), (m, b)))
            brackets = nxt
            if not brackets:
                break
        verdict = dict(zip(mids, _unsafe(traj.position(np.array(mids)), clearance_fn, r, z_min, z_max).tolist()))
        for _ in range(_BISECT_LEVELS):
            if not hi - lo > tol:
                break
            mid = 0.5 * (lo + hi)
            if verdict[mid]:
                hi = mid
            else:
                lo = mid
    return hi


def is_collision_free(
    traj: Trajectory,
    clearance_fn: ClearanceFn,
    radius: float,
    dt: float = 0.05,
    *,
    z_min: float | None = None,
    z_max: float | None = None,
) -> bool:
    """True if no sample (spacing <= dt) is in contact or outside the band (Alg. 4)."""
    r = _check_collision_args(radius, z_min, z_max)
    _, points = traj.sample(dt)
    return not bool(_unsafe(points, clearance_fn, r, z_min, z_max).any())
