"""One flight model: what a UAV flies, sees and touches for a set of waypoints.

Both envs and every planner that predicts a flight use it, so they fly one thing:

1. the minimum-snap **plan** from the UAV's state through the waypoints;
2. the plan **cut at the remaining budget** (``truncated`` when the budget is reached);
3. the **first contact** along it (Alg. 4: samples every :data:`CONTACT_DT_S`, refined by
   bisection): an obstacle, the ground, a wall, leaving the flight band and, in a team
   planning context, coming within twice the radius of a teammate's planned flight
   (:class:`Teammates`). The UAV stops :data:`CONTACT_BACKOFF_S` before it (nothing passes
   through walls) and the flight is ``terminated``;
4. the **clearance samples** of the penalty: the flown samples, up to and including the
   contact's;
5. the **shots** at the sensor frequency, with the phase carried across plans.

:func:`fly` flies one UAV (SearchEnv, :meth:`~ipp_gym.envs.search.PlanningContext.flight`);
:func:`fly_team` flies a team's plans together (MultiSearchEnv: the step lasts until the
longest plan is flown, a UAV whose plan is shorter hovers, and the first contact of any
UAV, or of two UAVs with each other, stops everyone). The reward of a flight is
:meth:`ipp_gym.objectives.Objective.score` of its terms. Pure functions and frozen
dataclasses: nothing here holds or changes an episode's state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ipp_gym.trajectory import State, Trajectory, first_contact, measurement_times

if TYPE_CHECKING:  # pragma: no cover
    from ipp_gym.grid import Grid
    from ipp_gym.sensors import Sensor, Shot
    from ipp_gym.world import World

__all__ = [
    "BAND_MARGIN_M", "WALL_MARGIN_M", "CONTACT_DT_S", "CONTACT_BACKOFF_S", "MIN_CHARGED_TIME_S",
    "Flight", "TeamFlight", "Teammates", "fly", "fly_team", "plan_through", "contact_time",
    "sample_clearance", "shot_poses", "flight_path", "certified_clearance", "CERTIFY_DT_S",
]

#: [m] waypoints keep this far inside the flight band, so a plan's overshoot between
#: waypoints does not leave it and a plan ending on the band's edge can start the next.
BAND_MARGIN_M = 0.05
#: [m] extra distance from the walls, beyond the UAV radius, of the action's box.
WALL_MARGIN_M = 0.1
#: [s] sampling step of the contact check along a plan (Alg. 4).
CONTACT_DT_S = 0.05
#: [s] a flight stops this long before its first contact (on the contact's safe side).
CONTACT_BACKOFF_S = 1e-3
#: [s] a plan cut short within its first second is charged as one second (5.1's division).
MIN_CHARGED_TIME_S = 1.0
#: [s] budget tolerance: a plan at least this close to the remaining time reaches the budget.
_BUDGET_TOL_S = 1e-9
#: [s] tolerance of "at the same time" between contact events of a team step.
_EVENT_TOL_S = 1e-12
#: [s] spacing of a step's recorded path (``info["path"]``).
PATH_DT_S = 0.5
#: [s] sample spacing of :func:`certified_clearance` (at 5 m/s a sample every centimetre)
CERTIFY_DT_S = 0.002


# ---------------------------------------------------------------------- other bodies
@dataclass(frozen=True)
class Teammates:
    """Other UAVs to keep clear of: planned flights (each hovering at its end point
    afterwards, as the multi-UAV env flies it) and fixed positions. A UAV of ``radius`` is
    in contact with one when its centre is closer than twice the radius."""

    trajectories: tuple = ()
    positions: tuple = ()
    radius: float = 0.0

    def __bool__(self) -> bool:
        return bool(self.trajectories) or bool(self.positions)

    @property
    def horizon_s(self) -> float:
        """How long the teammates' flights last [s] (0 without any)."""
        return max([0.0] + [tr.duration for tr in self.trajectories])

    def clearance(self, times: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Distance [m] of the UAV at ``points`` (at ``times``) to the nearest teammate's
        surface (its centre distance less ``radius``): inf without teammates. Compare it
        with the UAV radius, as the world's signed distance."""
        out = np.full(len(times), np.inf)
        for tr in self.trajectories:
            q = np.atleast_2d(tr.position(times))
            out = np.minimum(out, np.linalg.norm(points - q, axis=1) - self.radius)
        for p in self.positions:
            out = np.minimum(out, np.linalg.norm(points - np.asarray(p), axis=1) - self.radius)
        return out


# ---------------------------------------------------------------------- the pieces
def plan_through(state: State, waypoints: np.ndarray, speed_mps: float, accel_mps2: float) -> Trajectory:
    """The minimum-snap plan from ``state`` through ``waypoints`` (K, 3) [m]."""
    return Trajectory.through(state, np.asarray(waypoints, dtype=float).reshape(-1, 3), speed_mps, accel_mps2)


def _shared_distance(world: "World"):
    """``world.signed_distance`` that remembers its first answer (the contact check's samples
    of the whole plan): the penalty reads the same points, or a prefix of them, and each
    point's distance is its own (per-row arithmetic), so the answer is the same bits."""
    first: list = []

    def distance(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=float)
        if first:
            q, d = first
            if p.ndim == 2 and len(p) <= len(q) and np.array_equal(p, q[:len(p)]):
                return d[:len(p)].copy()
        d = world.signed_distance(p)
        if not first:
            first[:] = [p.copy(), d.copy()]
        return d

    return distance


def contact_time(traj: Trajectory, world: "World", others: Teammates | None = None, *,
                 distance=None) -> float | None:
    """The first contact along ``traj`` [s] (Alg. 4, every :data:`CONTACT_DT_S`, bisected):
    an obstacle, the ground or a wall closer than the UAV radius, or leaving the flight band;
    with ``others``, also a teammate closer than twice the radius, checked on the same grid
    of sample times (without bisection) until the longest of the flights ends, the UAV
    hovering at its end point after ``traj``. None if nothing is touched."""
    r = world.uav_radius_m
    t = first_contact(traj, distance or world.signed_distance, r, CONTACT_DT_S, z_min=world.min_height_m,
                      z_max=world.max_height_m, clearance_at=world.signed_distance_at if world.boxes_only else None)
    if not others:
        return t
    horizon = max(traj.duration, others.horizon_s)
    times = np.arange(0.0, horizon + CONTACT_DT_S, CONTACT_DT_S)
    pts = np.atleast_2d(traj.position(times))
    bad = others.clearance(times, pts) < r
    if bad.any():
        tb = float(times[int(np.argmax(bad))])
        t = tb if t is None else min(t, tb)
    return t


def sample_clearance(traj: Trajectory, world: "World", *, t_contact: float | None = None, band: bool = False,
                     others: Teammates | None = None, distance=None) -> np.ndarray:
    """Signed clearance [m] of ``traj``'s samples (every :data:`CONTACT_DT_S`, both ends).

    Args:
        t_contact: keep only the samples up to the contact's: the first
            ``max(2, ceil(t_contact / dt) + 1)``.
        band: count leaving the flight band like touching (the band distance plus the UAV
            radius, so below the radius outside the band). The env's penalty does not (a
            band exit is a contact all the same); the IPP planner's score does.
        others: also the clearance to teammates (:meth:`Teammates.clearance`).
        distance: the world's signed distance to use (default ``world.signed_distance``).
    """
    times, pts = traj.sample(CONTACT_DT_S)
    if t_contact is not None:
        k = max(2, int(np.ceil(t_contact / CONTACT_DT_S)) + 1)
        times, pts = times[:k], pts[:k]
    d = (distance or world.signed_distance)(pts)
    if band:
        b = np.minimum(pts[:, 2] - world.min_height_m, world.max_height_m - pts[:, 2]) + world.uav_radius_m
        d = np.minimum(d, b)
    if others:
        d = np.minimum(d, others.clearance(times, pts))
    return d


def certified_clearance(traj: Trajectory, duration_s: float, world: "World", dt: float = CERTIFY_DT_S) -> float:
    """A lower bound [m] on the UAV's clearance along ``traj`` over ``[0, duration_s]``: to
    obstacles, danger zones, the ground and the walls (signed distance less the UAV radius)
    and to the flight band's edges. Positive: no contact anywhere on the leg, not only at
    samples.

    The env's contact check (Alg. 4, :func:`contact_time`) samples every
    :data:`CONTACT_DT_S` and bisects a sample in contact; a leg that grazes a corner between
    two clear samples passes it (by up to about a centimetre at 5 m/s, as the safety audit
    found). Here the leg is sampled every ``dt`` and each sample's clearance is lowered by
    half the distance the UAV can move between samples, ``v̂·dt/2`` with ``v̂`` the largest
    sampled speed plus the largest sampled acceleration times ``dt``: both distances are
    1-Lipschitz in position, so every point between two samples is within that of one of
    them. A planner that flies only legs with a positive bound never touches anything."""
    t_end = max(float(duration_s), 0.0)
    times = np.append(np.arange(0.0, t_end, dt), t_end)
    pts = np.atleast_2d(traj.position(times))
    speed = np.linalg.norm(np.atleast_2d(traj.velocity(times)), axis=1)
    accel = np.linalg.norm(np.atleast_2d(traj.derivative(times, 2)), axis=1)
    half = (float(speed.max()) + float(accel.max()) * dt) * dt / 2
    clear = world.signed_distance(pts) - world.uav_radius_m
    band = np.minimum(pts[:, 2] - world.min_height_m, world.max_height_m - pts[:, 2])
    return float(min(clear.min(), band.min())) - half


def shot_poses(traj: Trajectory, horizon_s: float, frequency_hz: float, phase_s: float
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(times, poses (n, 3), next_phase_s)`` of the shots over ``[0, horizon_s]`` along
    ``traj`` (hovering at its end after it), the phase carried from the last plan."""
    times, next_phase = measurement_times(horizon_s, frequency_hz, phase_s)
    poses = np.atleast_2d(traj.position(times)) if times.size else np.zeros((0, 3))
    return times, poses, next_phase


# ---------------------------------------------------------------------- the flight
@dataclass(frozen=True, eq=False)
class Flight:
    """One UAV's flight for one plan (see the module docstring).

    Attributes:
        plan: the full minimum-snap plan.
        flown: what is flown, followed for ``t_flown`` seconds (hovering at its end point
            when ``t_flown`` is longer: only in a team step): the plan cut at the budget and
            just before the first contact (``t_contact - CONTACT_BACKOFF_S``).
        t_flown: the flight's time [s] (what the episode's clock advances by).
        t_contact: the first contact along the budget-cut plan [s], or None.
        terminated: the flight ended in a contact.
        truncated: the flight reached the budget (never together with ``terminated``).
        contact: the penalty's kind for :meth:`~ipp_gym.objectives.Objective.score`:
            ``"obstacle"`` (the UAV's own contact ended it), ``"teammate"`` (another UAV
            came too close in a team step) or None.
        clearance: the clearance samples of the collision penalty [m].
        shot_times: the shots' times from the flight's start [s]; shot_poses: (n, 3).
        next_phase_s: time since the last shot at the end [s], for the next plan.
        end_state: the state the next plan starts from.
        camera: ``(sensor, grid, world, obstacle_mask)``, what :attr:`shots` are taken with.
        shots: (computed on first use) the looks at ``shot_poses`` as the sensor takes them.
    """

    plan: Trajectory
    flown: Trajectory
    t_flown: float
    t_contact: float | None
    terminated: bool
    truncated: bool
    contact: str | None
    clearance: np.ndarray
    shot_times: np.ndarray
    shot_poses: np.ndarray
    next_phase_s: float
    end_state: State
    camera: tuple = field(default=(), repr=False)

    @cached_property
    def shots(self) -> list["Shot"]:
        """The looks taken at ``shot_poses`` (``sensor.shot`` of each)."""
        sensor, grid, world, obstacle_mask = self.camera
        return [sensor.shot(p, grid, world, obstacle_mask) for p in self.shot_poses]

    def path(self, dt: float = PATH_DT_S) -> np.ndarray:
        """Positions along the flight every ``dt`` seconds and at its end, (N, 3)."""
        return flight_path(self.flown, self.t_flown, dt)


def flight_path(flown: Trajectory, t_flown: float, dt: float = PATH_DT_S) -> np.ndarray:
    """Positions along ``flown`` every ``dt`` seconds over ``[0, t_flown]`` and at
    ``t_flown``, (N, 3) (:meth:`Flight.path`)."""
    times = np.arange(0.0, t_flown, dt)
    if times.size == 0 or times[-1] < t_flown:  # sorted, distinct: append the end
        times = np.concatenate((times, [t_flown]))
    else:  # pragma: no cover - arange's last value rounded up to the end
        times = np.unique(np.concatenate([times, [t_flown]]))
    return np.atleast_2d(flown.position(times))


def _budget_cut(state, waypoints, remaining_s, world, speed_mps, accel_mps2, others=None, distance=None):
    """The plan, its time within the budget, whether it reaches the budget, the plan cut
    there, and the first contact along the cut plan."""
    plan = plan_through(state, waypoints, speed_mps, accel_mps2)
    t_fly = min(plan.duration, remaining_s)
    reaches_budget = plan.duration >= remaining_s - _BUDGET_TOL_S
    cut = plan.truncated(t_fly)
    return plan, t_fly, reaches_budget, cut, contact_time(cut, world, others, distance=distance)


def _end_state(flown: Trajectory, t_end: float, stopped: bool) -> State:
    """At rest at the end point when the plan is flown to its end or the UAV stopped (plans
    end at rest; the free end snap is not carried, it would bend the next plan), else the
    full state mid-plan (a team step cut short by another UAV's contact)."""
    if stopped or flown.duration <= t_end + _EVENT_TOL_S:
        return State(position=flown.position(t_end))
    return flown.state(t_end)


def _flight(plan, cut, flown, t_end, shot_horizon, *, t_contact, own_contact, terminated, truncated, contact,
            phase_s, camera, band=False, others=None, distance=None) -> Flight:
    """Assemble a Flight: the clearance (up to the own contact, else of ``cut`` up to
    ``t_end``), the shots along ``flown`` over ``[0, shot_horizon]``, the end state."""
    world = camera[2]
    if own_contact:
        clearance = sample_clearance(cut, world, t_contact=t_contact, band=band, others=others, distance=distance)
    else:
        clearance = sample_clearance(cut.truncated(min(cut.duration, t_end)), world, band=band, others=others,
                                     distance=distance)
    times, poses, next_phase = shot_poses(flown, shot_horizon, camera[0].frequency_hz, phase_s)
    return Flight(plan=plan, flown=flown, t_flown=t_end, t_contact=t_contact, terminated=terminated,
                  truncated=truncated, contact=contact, clearance=clearance, shot_times=times, shot_poses=poses,
                  next_phase_s=next_phase, end_state=_end_state(flown, t_end, terminated), camera=camera)


def fly(state: State, waypoints: np.ndarray, *, remaining_s: float, world: "World", sensor: "Sensor",
        grid: "Grid", obstacle_mask: np.ndarray, phase_s: float, speed_mps: float, accel_mps2: float,
        others: Teammates | None = None, stop_at_contact: bool = True, band_clearance: bool = False) -> Flight:
    """One UAV's flight through ``waypoints`` (K, 3) [m] from ``state``, as SearchEnv flies it.

    Args:
        remaining_s: flight time left [s]: the plan is cut there (``remaining_s=inf``: not
            cut, the whole plan is checked).
        phase_s: time since the last shot [s].
        others: teammates to keep clear of (a team planning context); the env's single UAV
            has none.
        stop_at_contact: stop just before the first contact (the env). False flies the whole
            budget-cut plan and only reports the contact (``t_contact``, ``terminated``; no
            penalty override: ``contact`` is None), the IPP planner's view of a candidate.
        band_clearance: count leaving the flight band in the clearance samples
            (:func:`sample_clearance`'s ``band``).
    """
    camera = (sensor, grid, world, obstacle_mask)
    distance = _shared_distance(world)
    plan, t_fly, truncated, cut, t_contact = _budget_cut(state, waypoints, remaining_s, world, speed_mps,
                                                         accel_mps2, others, distance)
    stopped = stop_at_contact and t_contact is not None
    flown = cut
    if stopped:
        t_fly = max(t_contact - CONTACT_BACKOFF_S, 0.0)
        truncated = False
        flown = cut.truncated(t_fly)
    return _flight(plan, cut, flown, t_fly, flown.duration, t_contact=t_contact, own_contact=stopped,
                   terminated=t_contact is not None, truncated=truncated, contact="obstacle" if stopped else None,
                   phase_s=phase_s, camera=camera, band=band_clearance, others=others, distance=distance)


@dataclass(frozen=True, eq=False)
class TeamFlight:
    """A team step (:func:`fly_team`): every UAV's :class:`Flight` (all with ``t_flown ==
    t_stop``), when the step ended, and the closest approach of any two UAVs in it [m]
    (every :data:`CONTACT_DT_S` and at the end; inf for one UAV)."""

    flights: tuple
    t_stop: float
    min_separation_m: float


def fly_team(states: Sequence[State], waypoints: Sequence[np.ndarray], *, remaining_s: float, world: "World",
             sensor: "Sensor", grid: "Grid", obstacle_mask: np.ndarray, phases: Sequence[float], speed_mps: float,
             accel_mps2: float) -> TeamFlight:
    """The team's plans flown together, as MultiSearchEnv flies a step.

    Every plan is cut at the budget as :func:`fly` cuts it; the step lasts until the longest
    is flown, a UAV whose plan is shorter hovering at its end point (its camera shooting on).
    Each UAV's own first contact (:func:`contact_time`) and the first time two UAVs come
    closer than twice the radius (every :data:`CONTACT_DT_S`, bisected) are events; the
    earliest stops everyone :data:`CONTACT_BACKOFF_S` before it, and the UAVs in it are
    terminated (``contact`` ``"obstacle"`` for their own contact, ``"teammate"`` for the
    other). The others fly on from their state then (mid-plan, not at rest).
    """
    camera = (sensor, grid, world, obstacle_mask)
    cut_plans = [_budget_cut(s, w, remaining_s, world, speed_mps, accel_mps2) for s, w in zip(states, waypoints)]
    plans = [c[0] for c in cut_plans]
    cuts = [c[3] for c in cut_plans]
    longest = max(p.duration for p in plans)
    horizon = min(longest, remaining_s)
    reaches_budget = longest >= remaining_s - _BUDGET_TOL_S
    events = {i: c[4] for i, c in enumerate(cut_plans) if c[4] is not None}
    sample_times, samples = _sample_positions(cuts, horizon)
    t_pair, pair = _first_separation_loss(cuts, sample_times, samples, 2 * world.uav_radius_m)
    t_event = min(list(events.values()) + ([t_pair] if t_pair is not None else []), default=None)
    hit: set[int] = set()
    if t_event is not None:
        hit = {i for i, t in events.items() if t <= t_event + _EVENT_TOL_S}
        if t_pair is not None and t_pair <= t_event + _EVENT_TOL_S:
            hit |= set(pair)
        t_stop = max(t_event - CONTACT_BACKOFF_S, 0.0)
    else:
        t_stop = horizon
    truncated = bool(reaches_budget and not hit and t_event is None)
    flights = []
    for i, (plan, cut) in enumerate(zip(plans, cuts)):
        own = i in events and i in hit
        contact = None
        if i in hit:
            contact = "obstacle" if i in events and events[i] <= t_event + _EVENT_TOL_S else "teammate"
        flights.append(_flight(plan, cut, cut, t_stop, t_stop, t_contact=events.get(i), own_contact=own,
                               terminated=i in hit, truncated=truncated, contact=contact, phase_s=phases[i],
                               camera=camera))
    return TeamFlight(flights=tuple(flights), t_stop=t_stop,
                      min_separation_m=_closest_approach(cuts, sample_times, samples, t_stop))


def _sample_positions(flown: list, horizon: float) -> tuple[np.ndarray, list]:
    """Every UAV's position every ``CONTACT_DT_S`` over ``[0, horizon]`` (hovering after its
    plan): the samples both the separation check and the closest approach read."""
    if len(flown) < 2 or horizon <= 0:
        return np.zeros(0), []
    times = np.arange(0.0, horizon + CONTACT_DT_S, CONTACT_DT_S)
    times[-1] = min(times[-1], horizon)
    return times, [np.atleast_2d(tr.position(times)) for tr in flown]


def _closest_approach(flown: list, times: np.ndarray, pos: list, t_end: float) -> float:
    """The smallest distance between any two UAVs over ``[0, t_end]`` of the step, from the
    samples before ``t_end`` and the positions at ``t_end``; inf for fewer than two UAVs."""
    if len(flown) < 2:
        return float("inf")
    keep = times < t_end
    best = np.inf
    ends = [np.atleast_2d(tr.position(np.array([t_end]))) for tr in flown]
    for a in range(len(flown)):
        pa = np.concatenate([pos[a][keep], ends[a]]) if pos else ends[a]
        for b in range(a + 1, len(flown)):
            pb = np.concatenate([pos[b][keep], ends[b]]) if pos else ends[b]
            best = min(best, float(np.linalg.norm(pa - pb, axis=1).min()))
    return best


def _first_separation_loss(flown: list, times: np.ndarray, pos: list, min_dist: float):
    """Earliest time two UAVs come closer than ``min_dist`` (each hovering after its plan),
    from the samples of :func:`_sample_positions`, refined by bisection; and the pair."""
    if not pos:
        return None, None
    best_t, best_pair = None, None
    for a in range(len(flown)):
        for b in range(a + 1, len(flown)):
            d = np.linalg.norm(pos[a] - pos[b], axis=1)
            bad = d < min_dist
            if bad.any():
                k = int(np.argmax(bad))
                if k == 0:
                    t = 0.0
                else:
                    lo, hi = float(times[k - 1]), float(times[k])
                    while hi - lo > 1e-3:
                        mid = 0.5 * (lo + hi)
                        if np.linalg.norm(flown[a].position(mid) - flown[b].position(mid)) < min_dist:
                            hi = mid
                        else:
                            lo = mid
                    t = hi
                if best_t is None or t < best_t:
                    best_t, best_pair = t, (a, b)
    return best_t, best_pair
