"""The 3D world the UAV flies in: bounds, obstacles, signed distance and line of sight.

Thesis 3.3 and Alg. 1. The world never knows about maps, sensors or Gymnasium.

Two distance fields matter:

* :meth:`World.signed_distance` — the collision field (the ESDF role): every solid
  obstacle (danger zones included), the ground plane z = 0 and the four boundary walls.
  A pose is clear when its value is at least the UAV radius.
* :meth:`World.sight_distance` — only the *opaque* obstacles; the field the camera's rays
  are sphere-traced through (danger zones are transparent, the ground is the target).

Both are exact for the primitives (no voxelisation), negative inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from ipp_gym.configio import NonNegativeFloat, PositiveFloat, check
from ipp_gym.geometry import Bounds, Box, Cylinder, Obstacle, Sphere, _readonly, as_points

__all__ = ["World", "random_boxes", "random_cylinders", "random_start"]

_TRACE_EPS = 1e-4  # [m] a ray closer than this to an opaque surface has hit it
_GROUND_TOL = 1e-2  # [m] a hit this close to the ground is the ground point itself
_MAX_TRACE_STEPS = 96
#: [m] a ray farther than this from every opaque bounding box is visible without a trace
#: (ten times _TRACE_EPS: the trace can only block a ray within _TRACE_EPS of a surface)
_CLEAR_MARGIN = 1e-3


def band_problem(min_height_m: float, max_height_m: float) -> str | None:
    """Why ``[min_height_m, max_height_m]`` is no flight band, or None (the one place the
    rule is written: the World and the scenario's ``flight`` section)."""
    if min_height_m < max_height_m:
        return None
    return f"must be < max_height_m ({max_height_m:.6g}) (got {min_height_m:.6g}): inverted flight heights"


@dataclass(frozen=True)
class World:
    """Bounds, obstacles and the flight band.

    Attributes:
        bounds: the field and the world's height.
        obstacles: boxes, spheres and cylinders.
        min_height_m, max_height_m: the flight band [m] (a limit, not an obstacle); the
            scenario's ``flight.min_height_m`` and ``flight.max_height_m``.
        uav_radius_m: radius of the smallest sphere enclosing the UAV [m] (``flight.uav_radius_m``).
    """

    bounds: Bounds
    obstacles: tuple[Obstacle, ...] = ()
    min_height_m: float = 2.0
    max_height_m: float = 26.0
    uav_radius_m: float = 0.5
    _boxes: tuple = field(init=False, repr=False, compare=False)
    _sight_boxes: tuple = field(init=False, repr=False, compare=False)
    _boxes_only: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        check(self.min_height_m, NonNegativeFloat, "World.min_height_m")
        problem = band_problem(self.min_height_m, self.max_height_m)
        if problem:
            raise ValueError(f"World.min_height_m {problem}")
        check(self.uav_radius_m, PositiveFloat, "World.uav_radius_m")
        object.__setattr__(self, "_boxes", (_pack_boxes(self.obstacles, False), _pack_boxes(self.obstacles, True)))
        object.__setattr__(self, "_sight_boxes", _opaque_bounds(self.obstacles, _CLEAR_MARGIN, self._boxes[1]))
        object.__setattr__(self, "_boxes_only", all(isinstance(ob, Box) for ob in self.obstacles))

    # ------------------------------------------------------------------ distances
    def obstacle_distance(self, points: np.ndarray, opaque_only: bool = False) -> np.ndarray:
        """Signed distance to the nearest obstacle (no ground, no walls); +inf if none."""
        p = as_points(points)
        boxes = self._boxes[1 if opaque_only else 0]
        if boxes is not None:
            best = _box_distance(p, *boxes)
            if self._boxes_only:
                return best
        else:
            best = np.full(len(p), np.inf)
        for ob in self.obstacles:
            if isinstance(ob, Box) or (opaque_only and not ob.opaque):
                continue
            best = np.minimum(best, ob.signed_distance(p))
        return best

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Collision field: min over obstacles, the ground plane and the boundary walls."""
        p = as_points(points)
        d = np.minimum(self.obstacle_distance(p), p[:, 2])
        return np.minimum(d, self.bounds.wall_distance(p))

    @property
    def boxes_only(self) -> bool:
        """Every obstacle is a box: :meth:`signed_distance_at` then runs in Python floats."""
        return self._boxes_only

    def signed_distance_at(self, x: float, y: float, z: float) -> float:
        """:meth:`signed_distance` of one point, the same value. In a world of boxes
        (:attr:`boxes_only`) it runs in Python floats, operation for operation (the nearest
        box as :func:`_box_distance`, the ground, the walls); otherwise through
        :meth:`signed_distance`."""
        if not self._boxes_only:
            return float(self.signed_distance(np.array([[x, y, z]], dtype=float))[0])
        boxes = self._box_floats
        d = _box_distance_at(x, y, z, *boxes) if boxes else math.inf
        d = d if d < z else z  # np.minimum(obstacle, p_z)
        w = self.bounds.wall_distance_at(x, y)
        return d if d < w else w

    @cached_property
    def _box_floats(self) -> tuple:
        """Every box's centre and half-size as Python lists, once (``signed_distance_at``)."""
        boxes = self._boxes[0]
        return (boxes[0].tolist(), boxes[1].tolist()) if boxes is not None else ()

    def sight_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance to the nearest opaque obstacle (what blocks the camera)."""
        return self.obstacle_distance(points, opaque_only=True)

    def is_clear(self, points: np.ndarray, radius: float | None = None) -> np.ndarray:
        """True where a UAV of ``radius`` (default: the UAV's) centred at the point is clear."""
        r = self.uav_radius_m if radius is None else radius
        return self.signed_distance(points) >= r

    def in_flight_band(self, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        return (p[:, 2] >= self.min_height_m - 1e-9) & (p[:, 2] <= self.max_height_m + 1e-9)

    # ------------------------------------------------------------------ visibility
    def line_of_sight(self, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Whether each target point is visible from ``origin`` through opaque obstacles.

        Alg. 1 of the thesis, vectorised over all targets: each ray is sphere-traced on the
        sight distance field, jumping ahead by the distance to the nearest opaque obstacle.
        A ray that comes within ``_TRACE_EPS`` of a surface is blocked unless it is already
        at the ground (the target itself). Rays that have not resolved after
        ``_MAX_TRACE_STEPS`` jumps (grazing an edge) are settled by the exact segment test.

        Args:
            origin: (3,) camera position [m].
            targets: (M, 3) points, usually ground-cell centres at z = 0.

        Returns:
            bool (M,).
        """
        o = np.asarray(origin, dtype=float).reshape(3)
        g = as_points(targets)
        m = len(g)
        visible = np.zeros(m, dtype=bool)
        if m == 0:
            return visible
        if not any(ob.opaque for ob in self.obstacles):
            return np.ones(m, dtype=bool)
        # Rays that pass farther than _CLEAR_MARGIN from every opaque obstacle's bounding
        # box never come within _TRACE_EPS of a surface: the trace below would march them to
        # the end and call them visible, so they are visible without it (exactly the same
        # answer, per ray; the trace only runs on the rest).
        lo, hi = self._sight_boxes
        subset = None
        if len(lo) > 8:
            # only boxes that meet the rays' bounding box can meet a ray (the same answer;
            # on a large field most buildings are far from one look)
            seg_lo = np.minimum(o, g.min(axis=0))
            seg_hi = np.maximum(o, g.max(axis=0))
            near = np.all(lo <= seg_hi, axis=1) & np.all(hi >= seg_lo, axis=1)
            lo, hi = lo[near], hi[near]
            if self._boxes_only:
                # and the sphere trace needs only their distances: a box that does not meet
                # the rays' bounding box grown by _CLEAR_MARGIN is never within _TRACE_EPS of
                # a ray point, so leaving it out never changes a hit; it only lets the trace
                # take longer (still safe) jumps. (_sight_boxes and the packed opaque boxes
                # list the same boxes in the same order when every obstacle is a box.)
                c, h = self._boxes[1]
                subset = (c[near], h[near])
        clear = _segments_clear(o, g, lo, hi)
        if clear.all():
            return np.ones(m, dtype=bool)
        visible[clear] = True
        rest = np.flatnonzero(~clear)
        # Rays that cross deep into an opaque box, above the ground tolerance and before
        # their end, are blocked: the trace, which never jumps past a surface, meets that
        # box (or an earlier obstacle, higher up) before the crossing and calls them
        # blocked (exactly the same answer, per ray; see _segments_surely_blocked).
        opaque_boxes = self._boxes[1] if subset is None else subset
        if opaque_boxes is not None and rest.size:
            t_start = self.uav_radius_m if self._sight_start_inside(o, subset) else 0.0
            sure = _segments_surely_blocked(o, g[rest], *opaque_boxes, t_start)
            rest = rest[~sure]
        if rest.size:
            visible[rest] = self._trace_sight(o, g[rest], subset)
        return visible

    def _sight_start_inside(self, o: np.ndarray, boxes: tuple | None) -> bool:
        """Whether the trace of :meth:`_trace_sight` starts a UAV radius along each ray (the
        camera within ``_TRACE_EPS`` of an opaque surface, Alg. 1 line 3)."""
        d0 = self.sight_distance(o[None, :])[0] if boxes is None else _box_distance(o[None, :], *boxes)[0]
        return bool(d0 < _TRACE_EPS)

    def _trace_sight(self, o: np.ndarray, g: np.ndarray, boxes: tuple | None = None,
                     vectorised: bool | None = None, return_t: bool = False):
        """The sphere trace of :meth:`line_of_sight` (each ray on its own), on the distance to
        the opaque obstacles, or only to ``boxes`` (centres, half-sizes) where given.

        A few rays among boxes (what is left after the slab tests: one or two grazing rays
        that march all :data:`_MAX_TRACE_STEPS` steps) are traced one by one in Python floats
        (:func:`_trace_ray_boxes`: the same operations, the same bits, tested against this
        vectorised trace); ``vectorised`` forces one or the other. ``return_t`` also returns
        each ray's distance where the trace stopped (for the tests)."""
        box_set = boxes if boxes is not None else (self._boxes[1] if self._boxes_only else None)
        if vectorised is None:
            vectorised = box_set is None or len(g) > _FEW_RAYS
        if not vectorised and box_set is not None:
            start = self.uav_radius_m if self._sight_start_inside(o, boxes) else 0.0
            centres, halves = box_set[0].tolist(), box_set[1].tolist()
            visible = np.zeros(len(g), dtype=bool)
            stops = np.zeros(len(g))
            for i, target in enumerate(g.tolist()):
                ok, stops[i], settled = _trace_ray_boxes(o.tolist(), target, centres, halves, start)
                if not settled:  # the exact segment test from where the trace stopped
                    ok = self._exact_rest(o, g[i:i + 1], stops[i:i + 1])[0]
                visible[i] = ok
            return (visible, stops) if return_t else visible
        if boxes is None:
            sight_distance = self.sight_distance
        else:
            def sight_distance(p: np.ndarray) -> np.ndarray:
                return _box_distance(p, *boxes)
        m = len(g)
        visible = np.zeros(m, dtype=bool)
        seg = g - o
        length = np.linalg.norm(seg, axis=1)
        length_safe = np.maximum(length, 1e-12)
        direction = seg / length_safe[:, None]
        t = np.zeros(m)
        if self._sight_start_inside(o, boxes):
            # Alg. 1, line 3: start just outside the obstacle the camera touches.
            t[:] = self.uav_radius_m
        active = np.ones(m, dtype=bool)
        zero = length < _GROUND_TOL
        visible[zero] = True
        active[zero] = False
        for _ in range(_MAX_TRACE_STEPS):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            p = o + t[idx, None] * direction[idx]
            d = sight_distance(p)
            at_end = t[idx] >= length[idx] - _GROUND_TOL
            near_ground = p[:, 2] <= _GROUND_TOL
            hit = d < _TRACE_EPS
            done_visible = at_end | (hit & near_ground)
            done_blocked = hit & ~done_visible
            visible[idx[done_visible]] = True
            active[idx[done_visible | done_blocked]] = False
            go = ~(done_visible | done_blocked)
            t[idx[go]] = np.minimum(t[idx[go]] + d[go], length[idx[go]])
        rest = np.flatnonzero(active)
        if rest.size:
            visible[rest] = self._exact_rest(o, g[rest], t[rest])
        return (visible, t) if return_t else visible

    def _exact_rest(self, o: np.ndarray, g: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Visibility of the rays o → g the trace left unresolved at distances ``t``: the
        exact segment test from there to just short of the target."""
        seg = g - o
        length_safe = np.maximum(np.linalg.norm(seg, axis=1), 1e-12)
        direction = seg / length_safe[:, None]
        start = o + t[:, None] * direction
        end = g - direction * _GROUND_TOL
        return ~self.segments_blocked(start, end)

    def segments_blocked(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Exact test: does each segment start→end cross an opaque obstacle?"""
        a = as_points(starts)
        b = as_points(ends)
        if len(a) == 1 and len(b) > 1:
            a = np.repeat(a, len(b), axis=0)
        blocked = np.zeros(len(a), dtype=bool)
        for ob in self.obstacles:
            if ob.opaque:
                blocked |= _segment_hits(ob, a, b)
        return blocked

    def points_visible_from(self, origin: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Whether a UAV at ``origin`` can fly straight to each point without contact.

        The straight segment is swept by the UAV's sphere: sphere tracing on the collision
        field minus the radius (the "visible from the current pose" test of Alg. 6/7).
        """
        o = np.asarray(origin, dtype=float).reshape(3)
        g = as_points(points)
        if len(g) == 0:
            return np.zeros(0, dtype=bool)
        start_ok = bool(self.signed_distance(o[None, :])[0] >= self.uav_radius_m)
        return self._fly_straight(np.broadcast_to(o, g.shape), g, start_ok)

    def segments_flyable(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """:meth:`points_visible_from` for many origins: whether the UAV can fly straight from
        each start to its end without contact (one start with many ends: from that start)."""
        a = as_points(starts)
        g = as_points(ends)
        if len(a) == 1 and len(g) > 1:
            a = np.broadcast_to(a[0], g.shape)
        if len(a) != len(g):
            raise ValueError(f"segments_flyable: {len(a)} starts for {len(g)} ends")
        if len(g) == 0:
            return np.zeros(0, dtype=bool)
        return self._fly_straight(a, g, self.signed_distance(a) >= self.uav_radius_m)

    def _fly_straight(self, o: np.ndarray, g: np.ndarray, start_ok) -> np.ndarray:
        """Sphere tracing of the segments o[i] → g[i] (both (m, 3)) on the collision field
        minus the UAV's radius: True where the sphere reaches g[i] without contact.
        ``start_ok``: whether each start (or the one start) is clear of contact."""
        m = len(g)
        ok = np.zeros(m, dtype=bool)
        seg = g - o
        length = np.linalg.norm(seg, axis=1)
        direction = seg / np.maximum(length, 1e-12)[:, None]
        r = self.uav_radius_m
        t = np.zeros(m)
        active = (self.signed_distance(g) >= r) & start_ok
        for _ in range(4 * _MAX_TRACE_STEPS):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            p = o[idx] + t[idx, None] * direction[idx]
            d = self.signed_distance(p) - r
            reached = t[idx] >= length[idx] - 1e-9
            hit = d < -1e-9
            ok[idx[reached & ~hit]] = True
            active[idx[reached | hit]] = False
            go = ~(reached | hit)
            step = np.maximum(d[go], 1e-3)
            t[idx[go]] = np.minimum(t[idx[go]] + step, length[idx[go]])
        return ok

    # ------------------------------------------------------------------ the field
    def obstacle_mask(self, cell_centers_xy: np.ndarray, height: float = 0.01) -> np.ndarray:
        """Ground cells covered by an opaque obstacle standing on them (no targets there)."""
        c = np.asarray(cell_centers_xy, dtype=float)
        pts = np.concatenate([c, np.full((len(c), 1), height)], axis=1)
        return self.sight_distance(pts) < 0

    def grid_obstacle_mask(self, grid, height: float = 0.01) -> np.ndarray:
        """:meth:`obstacle_mask` of ``grid``'s cell centres, the same booleans. In a world of
        boxes the centres' lattice is used: a point is inside a box (signed distance < 0)
        exactly when |p − c| − h < 0 on all three axes, which per box is a row test times
        a column test, the same IEEE operations as :func:`_box_distance` on those
        coordinates (issue 29: a reset's mask in ~0.1 ms instead of ~1 ms). In any other
        world it is :meth:`obstacle_mask` itself."""
        if not self._boxes_only:
            return self.obstacle_mask(grid.centers, height)
        boxes = self._boxes[1]
        mask = np.zeros((grid.ny, grid.nx), dtype=bool)
        if boxes is not None:
            xs, ys = grid.center_axes
            z = float(height)
            for (cx, cy, cz), (hx, hy, hz) in zip(boxes[0].tolist(), boxes[1].tolist()):
                if not abs(z - cz) - hz < 0:
                    continue
                cols = np.flatnonzero(np.abs(xs - cx) - hx < 0)
                rows = np.flatnonzero(np.abs(ys - cy) - hy < 0)
                if cols.size and rows.size:  # |x − c| − h is unimodal in x, so each test passes on one run
                    mask[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1] = True
        return mask.ravel()

    def with_obstacles(self, extra: Sequence[Obstacle]) -> "World":
        return World(self.bounds, self.obstacles + tuple(extra), self.min_height_m, self.max_height_m, self.uav_radius_m)


def _opaque_bounds(obstacles, margin: float, opaque_boxes=None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (K, 3): the opaque obstacles' axis-aligned bounding boxes grown by
    ``margin`` on every side. ``opaque_boxes``: their packed (centres, half sizes)
    (:func:`_pack_boxes`), used at once when every opaque obstacle is a box."""
    if opaque_boxes is not None and all(type(ob) is Box for ob in obstacles if ob.opaque):
        c, half = opaque_boxes  # (lower − margin, upper + margin), as below: lower = c − size / 2
        return _readonly((c - half) - margin), _readonly((c + half) + margin)
    lo, hi = [], []
    for ob in obstacles:
        if not ob.opaque:
            continue
        (x0, y0), (x1, y1) = (np.asarray(v, dtype=float) for v in ob.xy_extent())
        z0, z1 = ob.z_extent()
        lo.append([x0 - margin, y0 - margin, z0 - margin])
        hi.append([x1 + margin, y1 + margin, z1 + margin])
    return _readonly(np.reshape(lo, (-1, 3))), _readonly(np.reshape(hi, (-1, 3)))


#: at most this many rays left for the sphere trace are traced one by one in Python floats
_FEW_RAYS = 4


def _box_distance_at(p0: float, p1: float, p2: float, centres: list, halves: list) -> float:
    """:func:`_box_distance` of one point, in Python floats: per box |p − c| − h, the
    norm of its positive part as numpy sums three squares (left to right) plus the
    non-positive part of its largest component; the nearest box. Signed zeros may differ
    where they cannot change a sum or a comparison."""
    best = math.inf
    for (c0, c1, c2), (h0, h1, h2) in zip(centres, halves):
        q0, q1, q2 = abs(p0 - c0) - h0, abs(p1 - c1) - h1, abs(p2 - c2) - h2
        o0 = q0 if q0 > 0.0 else 0.0
        o1 = q1 if q1 > 0.0 else 0.0
        o2 = q2 if q2 > 0.0 else 0.0
        top = max(q0, q1, q2)
        d = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2) + (top if top < 0.0 else 0.0)
        if d < best:
            best = d
    return best


def _trace_ray_boxes(o: list, g: list, centres: list, halves: list, start: float) -> tuple[bool, float, bool]:
    """One ray of :meth:`World._trace_sight` among boxes, in Python floats, operation for
    operation: ``(visible, t, settled)``; an unsettled ray (the step budget ran out at
    distance ``t``) goes to the exact segment test."""
    s0, s1, s2 = g[0] - o[0], g[1] - o[1], g[2] - o[2]
    length = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    if length < _GROUND_TOL:
        return True, 0.0, True
    ls = length if length > 1e-12 else 1e-12
    d0, d1, d2 = s0 / ls, s1 / ls, s2 / ls
    t = start
    for _ in range(_MAX_TRACE_STEPS):
        p2 = o[2] + t * d2
        d = _box_distance_at(o[0] + t * d0, o[1] + t * d1, p2, centres, halves)
        hit = d < _TRACE_EPS
        if t >= length - _GROUND_TOL or (hit and p2 <= _GROUND_TOL):
            return True, t, True
        if hit:
            return False, t, True
        t = t + d
        if not t < length:
            t = length
    return False, t, False


def _segments_clear(o: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """True for each segment o → g[i] that misses every box [lo[k], hi[k]] (the slab test,
    closed boxes: touching counts as meeting)."""
    m = len(g)
    if not len(lo):
        return np.ones(m, dtype=bool)
    d = g.T - o[:, None]  # (3, m): the segments' directions on coordinate rows
    t0, t1 = _slab_rows(o, d, lo[0], hi[0])
    clear = ~(t0 <= t1)
    for k in range(1, len(lo)):
        t0, t1 = _slab_rows(o, d, lo[k], hi[k])
        clear &= ~(t0 <= t1)
    return clear


#: [m] how deep a ray must cross into a box for the slab test to call it blocked without
#: the trace (far above the distance field's rounding, ~1e-15 m)
_SURE_DEPTH = 1e-6


def _segments_surely_blocked(o: np.ndarray, g: np.ndarray, c: np.ndarray, h: np.ndarray, t_start: float
                             ) -> np.ndarray:
    """True for each ray o → g[i] that the sphere trace of :meth:`World._trace_sight` is
    certain to call blocked: it descends (g below o), and it enters one of the boxes
    (centres ``c``, half-sizes ``h``) shrunk by ``_SURE_DEPTH`` at a distance along the ray
    beyond ``t_start`` (where the trace starts), short of its last ``_GROUND_TOL``, and
    higher than ``_GROUND_TOL`` above the ground.

    Why the trace agrees: its jumps are the distance to the nearest obstacle, so it never
    passes the first surface on the ray, and before that crossing it comes within
    ``_TRACE_EPS`` of a surface (or runs out of steps, and the exact segment test from
    there finds the crossing). Every point before the crossing is higher than it (the ray
    descends) and short of the end, so the hit is neither "at the ground" nor "at the end":
    blocked. Rays this does not settle are traced as before."""
    m = len(g)
    sure = np.zeros(m, dtype=bool)
    d = g.T - o[:, None]  # (3, m), coordinate rows
    length = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])  # numpy.linalg.norm's sum, left to right
    ok = (d[2] < 0.0) & (length > 2 * _GROUND_TOL)
    if not ok.any():
        return sure
    lo_all = c - h + _SURE_DEPTH
    hi_all = c + h - _SURE_DEPTH
    for k in range(len(c)):
        lo, hi = lo_all[k], hi_all[k]
        if (lo >= hi).any():
            continue  # thinner than twice the depth: leave it to the trace
        enter, leave = _slab_rows(o, d, lo, hi, closed=False, clip=False)  # the shrunk box, open
        at = enter * length
        z = o[2] + enter * d[2]
        sure |= (ok & (enter < leave) & (at > t_start + _SURE_DEPTH) & (at < length - _GROUND_TOL - _SURE_DEPTH)
                 & (z > _GROUND_TOL + _SURE_DEPTH))
    return sure


#: below this many point-box pairs :func:`_box_distance` takes every box at once
_BOX_BATCH_PAIRS = 1 << 16


def _box_distance(p: np.ndarray, c: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Signed distance of points p (N, 3) to the nearest of the boxes with centres c (K, 3)
    and half-sizes h (K, 3)."""
    # on the three coordinate rows of the points (long inner loops: an (N, K, 3) array's
    # inner axis of 3 costs numpy twice the time); the same operations as |p − c| − h,
    # numpy.linalg.norm of its positive part (three squares summed left to right), plus the
    # non-positive part of its largest component, then the nearest box. Few points (a
    # sphere trace's active rays): every box at once on (K, 3, N) arrays, a dozen numpy calls
    # instead of a dozen per box; many: box by box. The same IEEE operations either way, and
    # the minimum over boxes is exact in any order: the same bits (tested).
    pt = np.ascontiguousarray(p.T)
    if len(c) * pt.shape[1] <= _BOX_BATCH_PAIRS:
        q = np.abs(pt[None, :, :] - c[:, :, None]) - h[:, :, None]  # (K, 3, N)
        o = np.maximum(q, 0.0)
        o *= o
        d = np.sqrt(o[:, 0] + o[:, 1] + o[:, 2]) + np.minimum(np.maximum(np.maximum(q[:, 0], q[:, 1]), q[:, 2]), 0.0)
        return d.min(axis=0)
    best = None
    for ck, hk in zip(c, h):
        q = np.abs(pt - ck[:, None]) - hk[:, None]
        o = np.maximum(q, 0.0)
        o *= o
        d = np.sqrt(o[0] + o[1] + o[2]) + np.minimum(np.maximum(np.maximum(q[0], q[1]), q[2]), 0.0)
        best = d if best is None else np.minimum(best, d)
    return best


def _pack_boxes(obstacles, opaque_only: bool):
    boxes = [ob for ob in obstacles if isinstance(ob, Box) and (ob.opaque or not opaque_only)]
    if not boxes:
        return None
    return _readonly(np.stack([b.center_m for b in boxes])), _readonly(np.stack([b.size_m / 2 for b in boxes]))


def _segment_hits(ob: Obstacle, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact segment–primitive intersection, vectorised over segments a→b."""
    d = b - a
    if isinstance(ob, Box):
        return _slab_hits(a, d, ob.lower, ob.upper)
    if isinstance(ob, Sphere):
        f = a - ob.center_m
        qa = np.einsum("ij,ij->i", d, d)
        qb = 2 * np.einsum("ij,ij->i", f, d)
        qc = np.einsum("ij,ij->i", f, f) - ob.radius_m**2
        return _quadratic_hits(qa, qb, qc)
    if isinstance(ob, Cylinder):
        # Clip to the slab z_min..z_max, then test the 2D disc on the clipped part.
        lo = np.array([-np.inf, -np.inf, ob.z_min])
        hi = np.array([np.inf, np.inf, ob.z_max])
        t0, t1 = _slab_interval(a, d, lo, hi)
        ok = t0 <= t1
        fa = a[:, :2] - ob.center_m
        dd = d[:, :2]
        qa = np.einsum("ij,ij->i", dd, dd)
        qb = 2 * np.einsum("ij,ij->i", fa, dd)
        qc = np.einsum("ij,ij->i", fa, fa) - ob.radius_m**2
        disc = qb**2 - 4 * qa * qc
        with np.errstate(invalid="ignore", divide="ignore"):
            sq = np.sqrt(np.maximum(disc, 0))
            r0 = np.where(qa > 0, (-qb - sq) / (2 * qa), np.where(qc <= 0, -np.inf, np.inf))
            r1 = np.where(qa > 0, (-qb + sq) / (2 * qa), np.where(qc <= 0, np.inf, -np.inf))
        r_ok = (disc >= 0) | (qa == 0)
        lo_t = np.maximum(t0, r0)
        hi_t = np.minimum(t1, r1)
        return ok & r_ok & (lo_t <= hi_t)
    raise TypeError(f"unknown obstacle type {type(ob).__name__}")


def _slab_interval(a, d, lo, hi, *, closed: bool = True, clip: bool = True):
    """Where segments a + s·d (s in [0, 1]) enter and leave the box [lo, hi]: ``(t0, t1)``,
    each (m,), a miss when t0 > t1. ``closed``: a segment on a face is inside; ``clip``:
    the interval cut to [0, 1] (False: the whole line's, for where a ray enters). ``a`` is
    (3,) or (m, 3), ``d`` (m, 3); computed on coordinate rows (:func:`_slab_rows`)."""
    a = np.asarray(a, dtype=float)
    rows = a if a.ndim == 1 else np.ascontiguousarray(a.T)
    return _slab_rows(rows, np.ascontiguousarray(np.asarray(d, dtype=float).T), np.asarray(lo, dtype=float),
                      np.asarray(hi, dtype=float), closed=closed, clip=clip)


def _slab_rows(a, d, lo, hi, *, closed: bool = True, clip: bool = True):
    """:func:`_slab_interval` with the starts ``a`` ((3,) or (3, m)) and directions ``d``
    (3, m) on coordinate rows: numpy's inner axis runs along the m segments (an inner axis
    of 3 costs it more than the arithmetic); the same operations per element."""
    lo_c, hi_c = lo[:, None], hi[:, None]
    a_c = a[:, None] if a.ndim == 1 else a
    par = d == 0
    has_par = par.any()
    if has_par:  # (rare: a ray parallel to a face)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            ta = (lo_c - a_c) * inv
            tb = (hi_c - a_c) * inv
    else:  # no zero direction: nothing to divide by zero, no 0 * inf
        inv = 1.0 / d
        ta = (lo_c - a_c) * inv
        tb = (hi_c - a_c) * inv
    tmin = np.minimum(ta, tb)
    tmax = np.maximum(ta, tb)
    # Axis with zero direction: inside the slab -> (-inf, inf), outside -> empty.
    if has_par:
        inside = ((a_c >= lo_c) & (a_c <= hi_c)) if closed else ((a_c > lo_c) & (a_c < hi_c))
        tmin = np.where(par, np.where(inside, -np.inf, np.inf), tmin)
        tmax = np.where(par, np.where(inside, np.inf, -np.inf), tmax)
    # the NaN-ignoring max and min over the three axes (numpy.nanmax/nanmin's fmax/fmin,
    # axis by axis: the same operands in the same order; only a tie of -0.0 and +0.0 could
    # come out with the other sign, which no caller can see: the times are compared, or
    # scaled and added to a nonzero)
    t0 = np.fmax(np.fmax(tmin[0], tmin[1]), tmin[2])
    t1 = np.fmin(np.fmin(tmax[0], tmax[1]), tmax[2])
    if clip:
        t0, t1 = np.maximum(t0, 0.0), np.minimum(t1, 1.0)
    return t0, t1


def _slab_hits(a, d, lo, hi):
    t0, t1 = _slab_interval(a, d, lo, hi)
    return t0 <= t1


def _quadratic_hits(qa, qb, qc):
    disc = qb**2 - 4 * qa * qc
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r0 = (-qb - sq) / (2 * qa)
        r1 = (-qb + sq) / (2 * qa)
    return (disc >= 0) & (r1 >= 0) & (r0 <= 1)


def random_boxes(
    bounds: Bounds,
    count: int,
    footprint: tuple[float, float],
    height: float,
    rng: np.random.Generator,
    keep_clear: Sequence[tuple[np.ndarray, float]] = (),
    keep_uncovered_xy: Sequence[tuple[np.ndarray, np.ndarray]] = (),
    max_tries: int = 10_000,
) -> tuple[Box, ...]:
    """Draw ``count`` boxes on the ground at random positions inside the field (thesis 6.3).

    Args:
        bounds: the field; boxes lie fully inside it.
        count: number of boxes.
        footprint: (sx, sy) base size [m].
        height: box height [m].
        rng: the generator every draw comes from.
        keep_clear: (point, clearance) pairs: each point keeps at least that distance
            from every box (the start pose with the UAV radius).
        keep_uncovered_xy: (lo_xy, hi_xy) rectangles no box may overlap (the targets).
        max_tries: rejection-sampling limit.

    Raises:
        ValueError: if the boxes cannot be placed within ``max_tries`` draws.
    """
    sx, sy = footprint
    if count < 0 or sx <= 0 or sy <= 0 or height <= 0:
        raise ValueError(f"random_boxes needs count >= 0 and positive sizes, got {count}, {footprint}, {height}")
    if sx > bounds.x_max - bounds.x_min or sy > bounds.y_max - bounds.y_min:
        raise ValueError(f"footprint {footprint} does not fit in the field")
    boxes: list[Box] = []
    tries = 0
    while len(boxes) < count:
        tries += 1
        if tries > max_tries:
            raise ValueError(
                f"could not place {count} boxes of footprint {footprint} in {max_tries} tries; "
                "the field is too crowded"
            )
        cx = rng.uniform(bounds.x_min + sx / 2, bounds.x_max - sx / 2)
        cy = rng.uniform(bounds.y_min + sy / 2, bounds.y_max - sy / 2)
        box = Box(center_m=[cx, cy, height / 2], size_m=[sx, sy, height])
        if any(box.signed_distance(np.asarray(p)[None, :])[0] < r for p, r in keep_clear):
            continue
        lo_b, hi_b = box.xy_extent()
        if any(np.all(lo_b < hi) and np.all(np.asarray(lo) < hi_b) for lo, hi in keep_uncovered_xy):
            continue
        boxes.append(box)
    return tuple(boxes)


def random_cylinders(
    bounds: Bounds,
    count: int,
    radius_m: tuple[float, float],
    height: float,
    rng: np.random.Generator,
    keep_clear: Sequence[tuple[np.ndarray, float]] = (),
    max_tries: int = 10_000,
) -> tuple[Cylinder, ...]:
    """Draw ``count`` transparent cylinders standing on the ground: danger zones at random
    positions (thesis 3.3.1: "a central location and a critical radius", a high cylinder
    for planning, transparent while mapping).

    Each radius is drawn uniformly in ``radius_m`` = (min, max), then the axis uniformly
    where the whole disc lies inside the field; a draw is kept when every ``keep_clear``
    (point, clearance) pair keeps that distance from it. Every draw comes from ``rng`` in
    that order (radius, x, y).

    Raises:
        ValueError: a disc does not fit in the field, or ``max_tries`` draws were not enough.
    """
    r_lo, r_hi = float(radius_m[0]), float(radius_m[1])
    if count < 0 or not 0 < r_lo <= r_hi or height <= 0:
        raise ValueError(f"random_cylinders needs count >= 0, 0 < radius min <= max and a positive height, "
                         f"got {count}, {radius_m}, {height}")
    if 2 * r_hi > min(bounds.x_max - bounds.x_min, bounds.y_max - bounds.y_min):
        raise ValueError(f"a disc of radius {r_hi:g} m does not fit in the field")
    out: list[Cylinder] = []
    tries = 0
    while len(out) < count:
        tries += 1
        if tries > max_tries:
            raise ValueError(f"could not place {count} danger zones of radius {radius_m} in {max_tries} tries; "
                             "the field is too crowded")
        r = r_lo + rng.random() * (r_hi - r_lo)
        cx = rng.uniform(bounds.x_min + r, bounds.x_max - r)
        cy = rng.uniform(bounds.y_min + r, bounds.y_max - r)
        cyl = Cylinder(center_m=[cx, cy], radius_m=r, z_min=0.0, z_max=height, opaque=False)
        if any(cyl.signed_distance(np.asarray(p)[None, :])[0] < c for p, c in keep_clear):
            continue
        out.append(cyl)
    return tuple(out)


def random_start(world: World, rng: np.random.Generator, clearance_m: float = 0.5,
                 height_m: tuple[float, float] | None = None, max_tries: int = 10_000) -> np.ndarray:
    """A start position drawn uniformly over the field (x, y) and ``height_m`` (z; default
    the flight band), redrawn until the UAV there keeps ``clearance_m`` beyond its radius
    from every obstacle (danger zones included), the ground and the walls. Draws x, y, z
    from ``rng`` in that order.

    Raises:
        ValueError: no clear position in ``max_tries`` draws.
    """
    b = world.bounds
    lo_z, hi_z = height_m if height_m is not None else (world.min_height_m, world.max_height_m)
    need = world.uav_radius_m + float(clearance_m)
    for _ in range(max_tries):
        p = np.array([rng.uniform(b.x_min, b.x_max), rng.uniform(b.y_min, b.y_max), rng.uniform(lo_z, hi_z)])
        if float(world.signed_distance(p[None, :])[0]) >= need:
            return p
    raise ValueError(f"no start clear of the obstacles by {need:g} m found in {max_tries} draws")
