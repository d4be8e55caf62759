"""Tests for ipp_gym.trajectory: minimum-snap trajectories, time allocation, Alg. 4."""

from __future__ import annotations

import pickle
from math import factorial

import numpy as np
import pytest
import scipy.linalg
import scipy.integrate
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from ipp_gym.trajectory import (
    MIN_SEGMENT_TIME_S,
    State,
    Trajectory,
    first_contact,
    is_collision_free,
    TIME_ALLOCATIONS,
    allocate_segment_times,
    nfabian_time,
    velocity_ramp_time,
)

START = np.array([-10.0, 0.0, 13.0])
WAYPOINTS = np.array([[0.0, 5.0, 15.0], [8.0, -3.0, 10.0], [10.0, 10.0, 20.0]])
MOVING = State(
    position=START,
    velocity=[1.0, 2.0, 0.0],
    acceleration=[0.5, 0.0, -1.0],
    jerk=[0.1, 0.2, 0.3],
)


# ----------------------------------------------------------------------------- helpers
def falling(j: int, m: int) -> float:
    return factorial(j) / factorial(j - m) if j >= m else 0.0


def segment_derivative_at(traj: Trajectory, k: int, s: float, m: int) -> np.ndarray:
    """m-th derivative of segment k's own polynomial at local time s (no lookup, no clipping)."""
    c = traj.coefficients[k]
    return sum(c[:, j] * falling(j, m) * s ** (j - m) for j in range(m, c.shape[1]))


def quadrature_snap_cost(traj: Trajectory) -> float:
    """Integral of |snap|^2 by Gauss-Legendre (exact: |snap|^2 has degree 10 per segment)."""
    nodes, weights = np.polynomial.legendre.leggauss(8)
    total = 0.0
    for t0, t_seg in zip(traj.knot_times[:-1], traj.segment_times):
        s = 0.5 * t_seg * (nodes + 1.0)
        # Evaluate the segment's own polynomial (avoids the knot lookup at the ends).
        k = int(np.searchsorted(traj.knot_times, t0 + 0.5 * t_seg) - 1)
        snap = np.stack([segment_derivative_at(traj, k, si, 4) for si in s])
        total += 0.5 * t_seg * float(weights @ np.sum(snap**2, axis=1))
    return total


def constraint_matrix(times, start_orders, continuity_orders, end_orders, deg=9):
    """Independent constraint matrix in per-segment normalised coefficients.

    Variables: a[k, j], with segment k = sum_j a[k, j] ((t - t_k) / T_k)**j. Rows: both
    end positions of each segment, start derivatives, continuity at interior joints, end
    derivatives. Each row is scaled (the null space does not depend on row scaling).
    """
    n_seg, n_c = len(times), deg + 1
    rows = []

    def row():
        return np.zeros(n_seg * n_c)

    def d_at(m, tau):  # d^m/dtau^m of the monomials at tau
        return np.array([falling(j, m) * tau ** (j - m) if j >= m else 0.0 for j in range(n_c)])

    for k in range(n_seg):
        for tau in (0.0, 1.0):
            r = row()
            r[k * n_c : (k + 1) * n_c] = d_at(0, tau)
            rows.append(r)
    for m in start_orders:
        r = row()
        r[:n_c] = d_at(m, 0.0)
        rows.append(r)
    for k in range(n_seg - 1):
        g = min(times[k], times[k + 1])
        for m in continuity_orders:
            r = row()
            r[k * n_c : (k + 1) * n_c] = d_at(m, 1.0) * (g / times[k]) ** m
            r[(k + 1) * n_c : (k + 2) * n_c] = -d_at(m, 0.0) * (g / times[k + 1]) ** m
            rows.append(r / np.abs(r).max())
    for m in end_orders:
        r = row()
        r[(n_seg - 1) * n_c :] = d_at(m, 1.0)
        rows.append(r / np.abs(r).max())
    return np.array(rows)


def perturbed(traj: Trajectory, null_basis: np.ndarray, weights: np.ndarray) -> Trajectory:
    """traj plus a null-space perturbation (normalised coefficients -> physical)."""
    n_seg, _, n_c = traj.coefficients.shape
    delta = (null_basis @ weights).reshape(n_seg, n_c, 3).transpose(0, 2, 1)
    delta = delta / traj.segment_times[:, None, None] ** np.arange(n_c)
    return Trajectory(traj.coefficients + delta, traj.segment_times)


def assert_constraints(traj: Trajectory, points: np.ndarray, start: State, cont: int, end_at_rest: bool):
    np.testing.assert_allclose(traj.position(traj.knot_times), points, atol=1e-8, rtol=0)
    s0 = traj.state(0.0)
    for m, name in enumerate(["position", "velocity", "acceleration", "jerk"]):
        np.testing.assert_allclose(getattr(s0, name), getattr(start, name), atol=1e-8, rtol=0)
    if start.snap is not None:
        np.testing.assert_allclose(s0.snap, start.snap, atol=1e-7, rtol=0)
    for k in range(len(traj.segment_times) - 1):
        for m in range(cont + 1):
            left = segment_derivative_at(traj, k, traj.segment_times[k], m)
            right = segment_derivative_at(traj, k + 1, 0.0, m)
            np.testing.assert_allclose(left, right, atol=1e-7 * max(1.0, np.abs(left).max()), rtol=0)
    if end_at_rest:
        for m in (1, 2, 3):
            np.testing.assert_allclose(traj.derivative(traj.duration, m), 0.0, atol=1e-8)


def check_optimal(traj, points, start, start_orders, cont_orders, end_orders, rng, n_trials=8):
    """cost(opt) < cost(opt + delta) for null-space delta, and the first-order term vanishes."""
    basis = scipy.linalg.null_space(constraint_matrix(traj.segment_times, start_orders, cont_orders, end_orders))
    assert basis.shape[1] > 0
    c0 = quadrature_snap_cost(traj)
    for _ in range(n_trials):
        w = rng.normal(size=(basis.shape[1], 3))
        w *= rng.uniform(0.01, 1.0) / np.linalg.norm(w)
        plus, minus = perturbed(traj, basis, w), perturbed(traj, basis, -w)
        assert_constraints(plus, points, start, max(cont_orders), bool(end_orders))
        cp, cm = quadrature_snap_cost(plus), quadrature_snap_cost(minus)
        curvature = 0.5 * (cp + cm) - c0  # = delta^T H delta > 0
        slope = 0.5 * (cp - cm)  # = gradient . delta, 0 at the optimum
        assert cp > c0 and cm > c0
        assert curvature > 0
        assert abs(slope) <= 1e-6 * curvature + 1e-9 * c0


# ----------------------------------------------------------------------------- formulation
@pytest.mark.parametrize("end_at_rest", [True, False])
@pytest.mark.parametrize("start", [State(START), MOVING], ids=["rest", "moving"])
def test_waypoints_start_state_and_continuity(start, end_at_rest):
    traj = Trajectory.through(start, WAYPOINTS, end_at_rest=end_at_rest)
    points = np.vstack([START, WAYPOINTS])
    assert traj.coefficients.shape == (3, 3, 10)
    assert traj.duration == pytest.approx(traj.segment_times.sum())
    np.testing.assert_allclose(traj.position(traj.knot_times), points, atol=1e-8, rtol=0)
    for k, wp in enumerate(WAYPOINTS):  # each segment's own polynomial ends at its waypoint
        np.testing.assert_allclose(segment_derivative_at(traj, k, traj.segment_times[k], 0), wp, atol=1e-8)
    s0 = traj.state(0.0)
    for name in ("position", "velocity", "acceleration", "jerk"):
        np.testing.assert_allclose(getattr(s0, name), getattr(start, name), atol=1e-10)
    # Derivatives 0..6 (up to 2r - 2) continuous at every interior joint, relative 1e-6.
    t = np.linspace(0.0, traj.duration, 401)
    for m in range(7):
        scale = max(np.abs(traj.derivative(t, m)).max(), 1e-12)
        for k in range(len(WAYPOINTS) - 1):
            left = segment_derivative_at(traj, k, traj.segment_times[k], m)
            right = segment_derivative_at(traj, k + 1, 0.0, m)
            assert np.abs(left - right).max() <= 1e-6 * scale, (m, k, left, right)
    if end_at_rest:
        for m in (1, 2, 3):
            np.testing.assert_allclose(traj.derivative(traj.duration, m), 0.0, atol=1e-9)
    else:  # natural end: snap and its next two derivatives vanish at the free end
        for m in (4, 5, 6):
            scale = np.abs(traj.derivative(t, m)).max()
            assert np.abs(traj.derivative(traj.duration, m)).max() <= 1e-7 * scale


def test_free_snap_solution_is_septic_spline():
    """With a free start snap, p^(8) = 0: the t^8, t^9 coefficients vanish."""
    for end_at_rest in (True, False):
        traj = Trajectory.through(MOVING, WAYPOINTS, end_at_rest=end_at_rest)
        norm = traj.coefficients * traj.segment_times[:, None, None] ** np.arange(10)
        assert np.abs(norm[:, :, 8:]).max() <= 1e-7 * np.abs(norm).max()


@pytest.mark.parametrize(
    "end_at_rest, expected",
    [
        (True, lambda u: 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7),
        (False, lambda u: (35 * u**4 - 21 * u**5 + 7 * u**6 - u**7) / 20),
    ],
    ids=["rest_to_rest", "free_end"],
)
def test_single_segment_matches_closed_form(end_at_rest, expected):
    """Rest start, one segment: the Euler-Lagrange solution is a known septic."""
    a, b = np.array([1.0, -2.0, 5.0]), np.array([7.0, 1.0, 9.0])
    traj = Trajectory.through(a, b[None], end_at_rest=end_at_rest)
    u = np.linspace(0.0, 1.0, 57)
    np.testing.assert_allclose(traj.position(u * traj.duration), a + np.outer(expected(u), b - a), atol=1e-10)


def test_straight_line_stays_on_line():
    direction = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])
    start = np.array([1.0, 2.0, 10.0])
    wps = start + np.outer([4.0, 9.0, 25.0], direction)
    for end_at_rest in (True, False):
        traj = Trajectory.through(start, wps, end_at_rest=end_at_rest)
        _, pts = traj.sample(0.01)
        rel = pts - start
        off_line = rel - np.outer(rel @ direction, direction)
        assert np.abs(off_line).max() < 1e-9
    # and two points: the path never leaves the segment between them
    traj = Trajectory.through(start, wps[-1:])
    s = (traj.sample(0.01)[1] - start) @ direction
    assert s.min() > -1e-9 and s.max() < 25.0 + 1e-9


# ----------------------------------------------------------------------------- optimality
def test_snap_cost_matches_quadrature():
    for start in (State(START), MOVING):
        for end_at_rest in (True, False):
            traj = Trajectory.through(start, WAYPOINTS, end_at_rest=end_at_rest)
            assert traj.snap_cost() == pytest.approx(quadrature_snap_cost(traj), rel=1e-10)
    # and a dense Simpson rule on the vectorised evaluation, through the knot lookup
    traj = Trajectory.through(MOVING, WAYPOINTS)
    t = np.linspace(0.0, traj.duration, 20001)
    dense = scipy.integrate.simpson(np.sum(traj.derivative(t, 4) ** 2, axis=1), x=t)
    assert traj.snap_cost() == pytest.approx(dense, rel=1e-4)


@pytest.mark.parametrize("end_at_rest", [True, False])
def test_optimal_against_null_space_perturbations(end_at_rest):
    rng = np.random.default_rng(7)
    points = np.vstack([START, WAYPOINTS])
    end = (1, 2, 3) if end_at_rest else ()
    traj = Trajectory.through(MOVING, WAYPOINTS, end_at_rest=end_at_rest)
    # against every trajectory in the QP's own feasible set (C6 joints) ...
    check_optimal(traj, points, MOVING, (1, 2, 3), range(1, 7), end, rng)
    # ... and, the start snap being free, against the larger C4 class of Richter's form
    check_optimal(traj, points, MOVING, (1, 2, 3), range(1, 5), end, rng)


def test_optimal_with_fixed_start_snap_and_chaining():
    rng = np.random.default_rng(11)
    first = Trajectory.through(MOVING, WAYPOINTS, end_at_rest=False)
    start = first.state(0.7 * first.duration)
    assert start.snap is not None
    wps = np.array([[12.0, 0.0, 14.0], [2.0, -8.0, 8.0]])
    traj = Trajectory.through(start, wps, end_at_rest=False)
    np.testing.assert_allclose(traj.state(0.0).snap, start.snap, atol=1e-7)
    check_optimal(traj, np.vstack([start.position, wps]), start, (1, 2, 3, 4), range(1, 7), (), rng)


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_wp=st.integers(1, 4),
    end_at_rest=st.booleans(),
)
def test_optimality_random_problems(seed, n_wp, end_at_rest):
    rng = np.random.default_rng(seed)
    start = State(
        position=rng.uniform(-15, 15, 3),
        velocity=rng.normal(0, 2, 3),
        acceleration=rng.normal(0, 1, 3),
        jerk=rng.normal(0, 0.5, 3),
    )
    wps = rng.uniform([-15, -15, 2], [15, 15, 26], size=(n_wp, 3))
    times = rng.uniform(1.0, 6.0, n_wp)
    traj = Trajectory.through(start, wps, end_at_rest=end_at_rest, segment_times=times)
    np.testing.assert_allclose(traj.segment_times, times)
    points = np.vstack([start.position, wps])
    end = (1, 2, 3) if end_at_rest else ()
    check_optimal(traj, points, start, (1, 2, 3), range(1, 7), end, rng, n_trials=3)
    assert traj.snap_cost() == pytest.approx(quadrature_snap_cost(traj), rel=1e-9)


def test_repeated_waypoint_is_well_posed():
    wps = np.array([[0.0, 5.0, 15.0], [0.0, 5.0, 15.0], [8.0, -3.0, 10.0]])
    traj = Trajectory.through(MOVING, wps)
    assert traj.segment_times[1] == pytest.approx(MIN_SEGMENT_TIME_S)
    np.testing.assert_allclose(traj.position(traj.knot_times), np.vstack([START, wps]), atol=1e-8)
    assert np.all(np.isfinite(traj.coefficients))


# ----------------------------------------------------------------------------- time allocation
def test_velocity_ramp_time_allocation():
    v, a = 5.0, 3.0
    long_d, short_d = 20.0, 4.0  # v^2 / a = 8.33 m
    assert velocity_ramp_time(long_d, v, a) == pytest.approx(long_d / v + v / a)
    assert velocity_ramp_time(short_d, v, a) == pytest.approx(2.0 * np.sqrt(short_d / a))
    # continuous at the switch distance d = v^2 / a
    d_switch = v * v / a
    assert velocity_ramp_time(d_switch * (1 - 1e-12), v, a) == pytest.approx(velocity_ramp_time(d_switch, v, a))
    start = np.zeros(3)
    wps = np.array([[long_d, 0.0, 0.0], [long_d, short_d, 0.0], [long_d, short_d, 0.0]])
    traj = Trajectory.through(start, wps, v, a, time_allocation="velocity_ramp")
    np.testing.assert_allclose(
        traj.segment_times, [long_d / v + v / a, 2.0 * np.sqrt(short_d / a), MIN_SEGMENT_TIME_S]
    )
    slow = Trajectory.through(start, wps, v, a, time_allocation="velocity_ramp", time_scale=2.0)
    np.testing.assert_allclose(slow.segment_times, [2 * (long_d / v + v / a), 4 * np.sqrt(short_d / a), 0.1])
    np.testing.assert_allclose(
        allocate_segment_times(np.vstack([start, wps]), 2.0, 1.0, method="velocity_ramp"),
        [20.0 / 2.0 + 2.0, 2.0 * np.sqrt(4.0), 0.1],
    )


def test_nfabian_time_allocation_is_default():
    v, a = 5.0, 3.0
    d = np.array([20.0, 4.0, 0.0])
    expected = 2 * d / v * (1 + 6.5 * v / a * np.exp(-2 * d / v))
    np.testing.assert_allclose(nfabian_time(d, v, a), expected)
    assert nfabian_time(20.0, v, a) == pytest.approx(8.029, abs=1e-3)
    start = np.zeros(3)
    wps = np.array([[20.0, 0.0, 0.0], [20.0, 4.0, 0.0], [20.0, 4.0, 0.0]])
    traj = Trajectory.through(start, wps)  # defaults: 5 m/s, 3 m/s^2, "nfabian"
    np.testing.assert_allclose(traj.segment_times, [expected[0], expected[1], MIN_SEGMENT_TIME_S])
    assert set(TIME_ALLOCATIONS) == {"nfabian", "velocity_ramp"}


@pytest.mark.parametrize("distance", [0.5, 3.0, 10.0, 20.0, 60.0])
def test_default_allocation_respects_reference_speed(distance):
    """Single rest-to-rest segment: peak speed = 2.1875 d / T <= 1.094 v."""
    traj = Trajectory.through(np.zeros(3), np.array([[distance, 0.0, 0.0]]))
    t = np.linspace(0.0, traj.duration, 2001)
    peak = np.linalg.norm(traj.velocity(t), axis=1).max()
    assert peak == pytest.approx(2.1875 * distance / traj.duration, rel=1e-5)
    assert peak <= 1.094 * 5.0


# ----------------------------------------------------------------------------- measurements
@pytest.mark.parametrize("frequency", [0.15, 1.0, 0.7])
def test_measurement_times_periodic_across_plans(frequency):
    period = 1.0 / frequency
    first = Trajectory.through(START, WAYPOINTS)
    second = Trajectory.through(first.state(first.duration), np.array([[0.0, 0.0, 10.0], [-5.0, 8.0, 12.0]]))
    third = Trajectory.through(second.state(second.duration), np.array([[-5.0, 8.2, 12.0]]))  # short plan
    offset, phase, shots = 0.0, 0.0, []
    for traj in (first, second, third):
        times, next_phase = traj.measurement_times(frequency, phase)
        if len(times):
            assert times[0] == pytest.approx(period - phase, abs=1e-12)
            assert times[-1] <= traj.duration
            assert next_phase == pytest.approx(traj.duration - times[-1], abs=1e-12)
        else:
            assert next_phase == pytest.approx(phase + traj.duration)
        assert 0.0 <= next_phase < period
        shots.extend(offset + times)
        offset += traj.duration
        phase = next_phase
    shots = np.array(shots)
    expected = np.arange(1, int(offset / period + 1e-9) + 1) * period
    np.testing.assert_allclose(shots, expected, atol=1e-9, rtol=0)
    np.testing.assert_allclose(np.diff(shots), period, atol=1e-9, rtol=0)


def test_measurement_times_edge_cases():
    traj = Trajectory.through(np.zeros(3), np.array([[1.0, 0.0, 0.0]]), segment_times=[2.0])
    times, phase = traj.measurement_times(1.0, 0.0)
    np.testing.assert_allclose(times, [1.0, 2.0])  # a shot exactly at the end is included
    assert phase == 0.0
    times, phase = traj.measurement_times(0.1, 0.5)  # no shot in this plan
    assert times.size == 0 and phase == pytest.approx(2.5)
    with pytest.raises(ValueError, match="phase_s"):
        traj.measurement_times(1.0, 1.0)
    with pytest.raises(ValueError, match="frequency_hz"):
        traj.measurement_times(0.0)


# ----------------------------------------------------------------------------- collisions
def rest_to_rest(u):
    return 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7


def analytic_crossing(fraction: float, duration: float) -> float:
    """Time at which the rest-to-rest septic covers `fraction` of its length."""
    return duration * scipy.optimize.brentq(lambda u: rest_to_rest(u) - fraction, 0.0, 1.0, xtol=1e-14)


def test_first_contact_plane_and_box():
    start, goal, radius = np.array([0.0, 0.0, 10.0]), np.array([20.0, 0.0, 10.0]), 0.5
    traj = Trajectory.through(start, goal[None])
    expected = analytic_crossing((12.0 - radius) / 20.0, traj.duration)

    def plane(points):  # half-space x >= 12 is solid
        return 12.0 - points[:, 0]

    lo, hi = np.array([12.0, -2.0, 0.0]), np.array([14.0, 2.0, 20.0])

    def box(points):  # exact signed distance to an axis-aligned box
        q = np.abs(points - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)

    for fn in (plane, box):
        t = first_contact(traj, fn, radius)
        assert t is not None and abs(t - expected) <= 1e-3
        assert fn(traj.position(np.array([t])))[0] < radius  # a time that really is in contact
        assert not is_collision_free(traj, fn, radius)
    # the same box seen from a path that passes beside it
    beside = Trajectory.through(np.array([0.0, 4.0, 10.0]), np.array([[20.0, 4.0, 10.0]]))
    assert first_contact(beside, box, radius) is None
    assert is_collision_free(beside, box, radius)
    # the start already in contact
    assert first_contact(traj, lambda p: np.zeros(len(p)), radius) == 0.0


def test_first_contact_height_band():
    traj = Trajectory.through(np.array([0.0, 0.0, 10.0]), np.array([[0.0, 0.0, 20.0]]))
    free = lambda p: np.full(len(p), 100.0)  # noqa: E731
    t = first_contact(traj, free, 0.5, z_max=15.0)
    assert abs(t - 0.5 * traj.duration) <= 1e-3  # the rest-to-rest septic is at mid-height at T/2
    assert first_contact(traj, free, 0.5, z_min=2.0, z_max=26.0) is None
    down = Trajectory.through(np.array([0.0, 0.0, 10.0]), np.array([[0.0, 0.0, 0.0]]))
    t = first_contact(down, free, 0.5, z_min=2.0)
    assert abs(t - analytic_crossing(0.8, down.duration)) <= 1e-3
    assert not is_collision_free(down, free, 0.5, z_min=2.0)
    nan_world = lambda p: np.full(len(p), np.nan)  # noqa: E731
    assert first_contact(traj, nan_world, 0.5) == 0.0  # unknown clearance is not safe


# ----------------------------------------------------------------------------- editing, sampling
def test_truncated_and_sample():
    traj = Trajectory.through(MOVING, WAYPOINTS, end_at_rest=False)
    for t_end in (0.3, traj.knot_times[1], 0.5 * (traj.knot_times[1] + traj.knot_times[2]), traj.duration):
        cut = traj.truncated(t_end)
        assert cut.duration == pytest.approx(t_end)
        t = np.linspace(0.0, t_end, 77)
        np.testing.assert_allclose(cut.position(t), traj.position(t), atol=1e-10)
        np.testing.assert_allclose(cut.derivative(t, 3), traj.derivative(t, 3), atol=1e-8)
    assert len(traj.truncated(traj.knot_times[1]).segment_times) == 1
    zero = traj.truncated(0.0)
    assert zero.duration == 0.0
    np.testing.assert_allclose(zero.position(5.0), START)
    assert zero.sample(0.1)[0].tolist() == [0.0]
    times, pts = traj.sample(0.05)
    assert times[0] == 0.0 and times[-1] == traj.duration
    assert np.diff(times).max() <= 0.05 + 1e-12
    np.testing.assert_allclose(pts, traj.position(times))
    np.testing.assert_allclose(traj.position(-1.0), traj.position(0.0))  # clipped
    np.testing.assert_allclose(traj.position(1e9), traj.position(traj.duration))
    assert traj.position(1.0).shape == (3,) and traj.derivative(np.array([1.0, 2.0]), 9).shape == (2, 3)
    np.testing.assert_allclose(traj.derivative(1.0, 10), 0.0)


def test_pickle_round_trip():
    traj = Trajectory.through(MOVING, WAYPOINTS)
    clone = pickle.loads(pickle.dumps(traj))
    t = np.linspace(0.0, traj.duration, 50)
    np.testing.assert_array_equal(clone.position(t), traj.position(t))
    np.testing.assert_array_equal(clone.segment_times, traj.segment_times)
    # equal up to summation order (numpy's SIMD reductions depend on memory alignment)
    assert clone.snap_cost() == pytest.approx(traj.snap_cost(), rel=1e-13)
    state = traj.state(1.0)
    assert pickle.loads(pickle.dumps(state)) == state


def test_state_validation_and_equality():
    s = State([1, 2, 3])
    assert s == State(np.array([1.0, 2.0, 3.0]))
    assert s != State([1, 2, 3], velocity=[0, 0, 1])
    assert s != State([1, 2, 3], snap=[0, 0, 0])
    with pytest.raises(ValueError, match="velocity"):
        State([0, 0, 0], velocity=[1, 2])
    with pytest.raises(ValueError, match="position"):
        State([0, np.nan, 0])
    with pytest.raises(ValueError):
        s.position[0] = 5.0  # read-only


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(waypoints=np.array([[0.0, np.nan, 1.0]])), "finite"),
        (dict(waypoints=np.array([[0.0, 1.0, 1.0], [np.inf, 0.0, 0.0]])), r"rows \[1\]"),
        (dict(waypoints=np.zeros((2, 2))), "shape"),
        (dict(waypoints=np.zeros(3)), "reshape"),
        (dict(waypoints=np.zeros((0, 3))), "K >= 1"),
        (dict(speed_mps=0.0), "speed_mps"),
        (dict(speed_mps=np.nan), "speed_mps"),
        (dict(accel_mps2=-1.0), "accel_mps2"),
        (dict(time_scale=0.0), "time_scale"),
        (dict(time_allocation="trapezoid"), "time_allocation"),
        (dict(segment_times=[1.0, 2.0]), "segment_times"),
        (dict(segment_times=[0.0]), "segment_times"),
        (dict(start=np.array([0.0, np.nan, 0.0])), "start position"),
        (dict(start=np.zeros(2)), "start position"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = dict(start=np.zeros(3), waypoints=np.array([[1.0, 2.0, 3.0]]))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Trajectory.through(args.pop("start"), args.pop("waypoints"), **args)


def test_bad_collision_arguments():
    traj = Trajectory.through(np.zeros(3), np.array([[1.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="radius"):
        first_contact(traj, lambda p: np.ones(len(p)), -1.0)
    with pytest.raises(ValueError, match="one value per point"):
        first_contact(traj, lambda p: np.ones(3), 0.5)
    with pytest.raises(ValueError, match="dt"):
        is_collision_free(traj, lambda p: np.ones(len(p)), 0.5, dt=0.0)


# ---------------------------------------------------------------------- the step's fast paths
def _bits(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=float)).view(np.int64)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 3))
def test_cached_min_snap_solve_is_the_uncached_solve_bit_for_bit(seed, k):
    """The solver cache keys on the constraint structure (segments, imposed start orders,
    the time ratios): a plan solved after others, with the factorisations cached, has the
    same coefficients, to the bit, as the same plan solved with an empty cache."""
    from ipp_gym import trajectory as tj

    rng = np.random.default_rng(seed)
    plans = [(State(position=rng.uniform(-10, 10, 3)) if rng.random() < 0.5 else
              State(position=rng.uniform(-10, 10, 3), velocity=rng.normal(size=3), snap=rng.normal(size=3)),
              rng.uniform(-10, 10, (k, 3))) for _ in range(4)]
    tj._SOLVER_CACHE.clear()
    warm = [Trajectory.through(s, w) for s, w in plans]
    assert tj._SOLVER_CACHE
    for (s, w), tr in zip(plans, warm):
        tj._SOLVER_CACHE.clear()
        cold = Trajectory.through(s, w)
        np.testing.assert_array_equal(_bits(tr.coefficients), _bits(cold.coefficients))


def test_one_time_evaluation_is_the_vectorised_one_bit_for_bit():
    """derivative() at one time (Horner in Python floats) gives the bits of the vectorised
    evaluation, every order (past the degree too), on one and on several segments, at the
    ends, the knots and -0.0, for a float, a numpy float and a 0-d array alike."""
    for wps in (WAYPOINTS[:1], WAYPOINTS):
        tr = Trajectory.through(MOVING, wps)
        ts = np.concatenate([np.linspace(-0.5, tr.duration + 0.5, 41), tr.knot_times, [-0.0, 0.0]])
        for order in range(tr.degree + 3):
            vec = tr.derivative(ts, order)
            for one in (np.array([tr.derivative(float(t), order) for t in ts]),
                        np.array([tr.derivative(np.float64(t), order) for t in ts]),
                        np.array([tr.derivative(np.array(t), order) for t in ts])):
                assert one.shape == vec.shape
                np.testing.assert_array_equal(_bits(vec), _bits(one))
            for few in range(1, 8):  # a few times at once: evaluated one by one
                np.testing.assert_array_equal(_bits(tr.derivative(ts[:few], order)), _bits(vec[:few]))
    with pytest.raises(ValueError, match="NaN"):
        tr.derivative(float("nan"), 0)


def test_samples_are_remembered_but_handed_out_as_copies():
    tr = Trajectory.through(State(position=START), WAYPOINTS)
    t1, p1 = tr.sample(0.05)
    p1[:] = 0.0
    t1[:] = -1.0
    t2, p2 = tr.sample(0.05)
    assert t2[0] == 0.0 and np.isclose(t2[-1], tr.duration)
    np.testing.assert_allclose(p2[0], START)
    np.testing.assert_allclose(p2, tr.position(t2))


def _plain_first_contact(traj, fn, radius, dt, tol=1e-3):
    """Alg. 4 as first written: samples, then one midpoint at a time."""
    times, points = traj.sample(dt)
    bad = ~(fn(points) >= radius)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    if i == 0:
        return 0.0
    lo, hi = float(times[i - 1]), float(times[i])
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if not fn(traj.position(np.array([mid])))[0] >= radius:
            hi = mid
        else:
            lo = mid
    return hi


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), tol=st.sampled_from([1e-3, 1e-5, 0.02]))
def test_batched_bisection_finds_the_one_at_a_time_contact_exactly(seed, tol):
    """first_contact checks several bisection levels' midpoints in one call: the contact
    time is exactly (==) the one-midpoint-at-a-time bisection's, for brackets that need
    fewer or more levels than one batch holds."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-5, 5, 3)
    radius = rng.uniform(1, 6)

    def sphere(points):
        return np.linalg.norm(np.atleast_2d(points) - centre, axis=1) - radius

    tr = Trajectory.through(State(position=rng.uniform(-12, 12, 3)), rng.uniform(-12, 12, (2, 3)))
    want = _plain_first_contact(tr, sphere, 0.5, 0.05, tol)
    got = first_contact(tr, sphere, 0.5, 0.05, tol=tol)
    assert got == want


def test_sample_times_are_numpys_linspace_bit_for_bit():
    from ipp_gym.trajectory import _linspace_from_zero

    rng = np.random.default_rng(2)
    for stop in [0.0, 5e-324, 1e-310, 0.05, 1.0, 7.3, 150.0, *rng.uniform(0, 200, 300)]:
        for n in (1, 2, 3, 7, 146, int(rng.integers(1, 4000))):
            np.testing.assert_array_equal(_bits(_linspace_from_zero(float(stop), n)), _bits(np.linspace(0.0, float(stop), n + 1)))
