"""Coverage planner: an obstacle-aware lawnmower at a fixed altitude (thesis 6.5.2).

The route is planned once, in :meth:`CoveragePlanner.reset`, and then flown leg by leg.

Tracks
    Boustrophedon tracks run along y at the altitude ``h``. Their spacing follows the
    camera footprint: ``2·h·tan(θx/2)·(1 − overlap)`` (θx = the first FoV angle, which
    spans x), the first track half a spacing from the field's x_min edge, as many tracks
    as it takes for the last footprint to reach x_max. Along y each track runs from half
    a footprint length (``h·tan(θy/2)``) inside the field's y_min edge to as far inside
    y_max, so its footprint reaches both edges. Track positions are clamped to the
    flyable volume (the env's action box).

Obstacles
    At the altitude each obstacle that reaches within ``r + margin`` of the flight plane
    (``r`` = UAV radius) becomes a convex polygon inflated by ``r + margin``: boxes as
    rectangles, spheres (their cross-section at ``h``) and cylinders (danger zones are
    solid for flight) as regular n-gons circumscribing the inflated circle. Obstacles
    whose top lies below ``h − r − margin`` (or bottom above ``h + r + margin``) are flown
    over (under). The tracks are clipped against the polygons, and consecutive coverage
    points are joined by the shortest path on the visibility graph of the polygons'
    vertices (all-pairs shortest paths with :func:`scipy.sparse.csgraph.shortest_path`).
    Where no such path exists, the same search with the tight inflation
    ``r + TIGHT_MARGIN_M`` is tried (gaps the margin closes), then a hop over obstacles
    that end below the band's top (climb vertically to just above them, cross, descend);
    points still unreachable are skipped.

Repairs
    Where obstacles cut a track, the strip behind them can be missed. An end of a track
    that lies behind an obstacle is replaced by the nearest free point beyond it on the
    track's line (or, if the obstacle reaches the wall, on the end's row within half a
    footprint of the track). After the lawnmower, up to ``max_repairs`` extra visits go
    to the free lattice points whose footprint holds the most cells still unseen (by the
    footprint rectangle; line of sight is not modelled here), when a path reaches them.

Start
    From the start pose the UAV climbs or descends vertically to the altitude when that
    leg is clear; otherwise it routes at the start height to the nearest coverage point
    (or graph vertex) above or below which the vertical leg is clear; failing that it
    covers at the start height. The lawnmower is entered at the track end nearest the
    start (4 orientations tried).

Safety
    Every graph edge and every leg of the route is checked with
    ``world.points_visible_from`` (the UAV's sphere swept along the segment) while the
    route is built, every leg flown (``waypoints``) in both directions at the end (an
    AssertionError if one failed: a construction bug); an unreachable coverage point is
    skipped (listed in ``skipped``). ``act`` checks each leg once more as the env will fly it
    (:func:`ipp_gym.baselines.random_sampling.checked_leg`: the float32 action mapped back to
    metres, the env's own plan and contact check). Should the UAV not be at rest (an env
    that chains plans through their full end state), it first hovers for one step; should
    a leg still fail, it goes on to the next route point that is safe, then hovers: it
    never flies a leg the world rejects.

Passes and the end of the route
    The thesis flies the lawnmower once, from and back to the same point: "The start and
    end locations of the UAV are set to be (−10m,0m,h) for both the cases, where h is the
    altitude at which coverage is done" (thesis 6.5.2, thesis.txt l. 1753-1755), and "Multiple
    measurements at same location is crucial towards increasing the accuracy of the
    detection, which a coverage planner lacks" (l. 1768-1769). The released code does the
    same: ``tmPlanner::setupPlanner`` (tmplanner_continuous/src/tmplanner.cpp, branch
    ``optimization_method == "coverage_planning"``) asks the external
    ``/mav_coverage_planning/plan_path`` service for one path with ``start_pose`` =
    ``goal_pose`` = ``initial_position`` (tmplanner_continuous/parameters/coverage_goals.yaml
    and the call in src/test/simulate_coverage_planner.py: both (−10, 0, 13)), and
    ``tmPlanner::createNewPlan`` flies its sampled points one by one
    (``coverage_point++``) with no wrap-around: the path is never repeated. So by default
    (``passes=1``, ``return_to_start=True``) the UAV flies (``waypoints``): the way onto the
    altitude, one coverage pass (tracks, then the repairs), then the way back — routed like
    every other connection (:class:`_Router`) — to the point above the start at the
    altitude, ``(x0, y0, h)``: (−10, 0, h) for the scenarios' start (−10, 0, 13). (The
    track pattern itself came from the external ``mav_coverage_planning`` package, which
    the repository does not include; the tracks above are this module's own.) Where that
    point is not free (an obstacle under the start reaches the altitude) the UAV returns
    to where it reached the altitude (the end of the way up or down; a reconstruction);
    where no path gets back, it ends where the pass ended (a warning). ``passes=k`` flies
    the coverage part k times, alternating direction (forward, reversed, forward, ...)
    before returning (a benchmark variant, not the thesis's). ``passes=None`` is the
    previous behaviour, kept for reproducing earlier numbers: when the pass is done the
    coverage part is flown back in reverse, then forward again, and so on until the budget
    ends (``return_to_start`` is then never reached).

After the route (reconstruction)
    With ``land=True`` (the default) the UAV lands once back at the end point: the agent
    reports ``finished`` and the rollout ends the episode there (:class:`BaseAgent`), so no
    picture is taken after the route — the thesis's "multiple measurements at same location
    ... which a coverage planner lacks" (l. 1768-1769). The released code does not say what
    follows the goal: its ``createNewPlan`` indexes ``sampled_plan.points[coverage_point]``
    past the end of the path unchecked, its landing plan (``tmPlannerNode::landCallback``,
    which stops the map updates) is only sent when ``createNewPlan`` returns false, which
    the coverage branch never does, and the trial ends on the time budget
    (``tmPlannerNode::planningTimerCallback``: ``isBudgetSpent`` → exit) or when
    simulate_coverage_planner.py shuts the launch files down. Landing is therefore a
    reconstruction of the thesis's "start and end locations". With ``land=False`` the UAV
    hovers at the end point until the budget ends, its camera shooting at the sensor
    frequency (repeated looks of the footprint under it). Nothing is random: the seed is
    accepted and unused.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.sparse.csgraph import shortest_path

from ipp_gym.agents.base import BaseAgent
from ipp_gym.agents.safety import safe_hover_action
from ipp_gym.baselines.random_sampling import checked_leg
from ipp_gym.geometry import Box, Cylinder, Sphere

__all__ = ["CoveragePlanner", "inflated_polygons"]

#: [m] tolerance of the polygon tests (a segment may touch a polygon's boundary)
_EPS = 1e-7
#: [m] consecutive route points closer than this are merged
_MERGE_M = 1e-6
#: [m] clearance beyond the UAV radius of the fallback routes through narrow gaps
TIGHT_MARGIN_M = 0.05
#: candidate points tried when the vertical leg at the start is blocked
_MAX_APPROACH_CANDIDATES = 64


# --------------------------------------------------------------------------- 2D geometry
def inflated_polygons(world, height: float, inflate: float, sides: int = 12) -> list[np.ndarray]:
    """Convex polygons (CCW vertex arrays (V, 2)) of the obstacles at ``height``, each
    inflated by ``inflate`` [m]; obstacles farther than ``inflate`` below or above the
    plane are left out (flown over or under)."""
    polys: list[np.ndarray] = []
    k = np.arange(sides)
    unit = np.stack([np.cos(2 * np.pi * k / sides), np.sin(2 * np.pi * k / sides)], axis=1)
    stretch = 1.0 / math.cos(math.pi / sides)  # circumscribe the circle
    for ob in world.obstacles:
        if isinstance(ob, Box):
            z0, z1 = ob.z_extent()
            if z1 <= height - inflate or z0 >= height + inflate:
                continue
            lo, hi = ob.lower[:2] - inflate, ob.upper[:2] + inflate
            polys.append(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]))
        elif isinstance(ob, Sphere):
            dz = abs(height - ob.center_m[2])
            rho2 = (ob.radius_m + inflate) ** 2 - dz**2
            if rho2 <= 0:
                continue
            polys.append(ob.center_m[:2] + math.sqrt(rho2) * stretch * unit)
        elif isinstance(ob, Cylinder):
            if ob.z_max <= height - inflate or ob.z_min >= height + inflate:
                continue
            polys.append(ob.center_m + (ob.radius_m + inflate) * stretch * unit)
        else:  # pragma: no cover - World only holds these three
            raise TypeError(f"unknown obstacle type {type(ob).__name__}")
    return polys


@dataclass(frozen=True)
class _Polygons:
    """Convex polygons packed as half-planes ``n·x <= c`` (padded rows never bind)."""

    normals: np.ndarray  # (P, V, 2)
    offsets: np.ndarray  # (P, V)

    @classmethod
    def pack(cls, polys: list[np.ndarray]) -> "_Polygons":
        vmax = max((len(p) for p in polys), default=1)
        normals = np.zeros((len(polys), vmax, 2))
        offsets = np.ones((len(polys), vmax))
        for i, v in enumerate(polys):
            e = np.roll(v, -1, axis=0) - v
            n = np.stack([e[:, 1], -e[:, 0]], axis=1)
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            normals[i, : len(v)] = n
            offsets[i, : len(v)] = np.einsum("ij,ij->i", n, v)
        return cls(normals, offsets)

    @property
    def count(self) -> int:
        return len(self.normals)

    def strictly_inside(self, xy: np.ndarray) -> np.ndarray:
        """(N, P): point strictly inside polygon (deeper than ``_EPS``)."""
        if self.count == 0:
            return np.zeros((len(xy), 0), dtype=bool)
        s = np.einsum("pvk,nk->npv", self.normals, xy) - self.offsets[None]
        return np.all(s < -_EPS, axis=2)

    def cut_intervals(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameter intervals (S, P) of each segment a→b strictly inside each polygon
        (Cyrus–Beck); empty intervals have t0 >= t1."""
        d = b - a
        num = self.offsets[None] - np.einsum("pvk,sk->spv", self.normals, a)  # (S, P, V)
        den = np.einsum("pvk,sk->spv", self.normals, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        t0 = np.where(den < -1e-12, t, -np.inf).max(axis=2, initial=-np.inf)
        t1 = np.where(den > 1e-12, t, np.inf).min(axis=2, initial=np.inf)
        parallel_out = np.any((np.abs(den) <= 1e-12) & (num <= _EPS), axis=2)
        t0 = np.maximum(t0, 0.0)
        t1 = np.minimum(t1, 1.0)
        t1 = np.where(parallel_out, -np.inf, t1)
        return t0, t1

    def segments_cross(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(S,): whether each segment a→b enters a polygon's interior, ignoring polygons
        that contain either endpoint (a UAV starting within the margin may leave it; the
        world check decides)."""
        if self.count == 0 or len(a) == 0:
            return np.zeros(len(a), dtype=bool)
        t0, t1 = self.cut_intervals(a, b)
        length = np.linalg.norm(b - a, axis=1)[:, None]
        with np.errstate(invalid="ignore"):  # −inf · 0 (an empty interval, a zero-length segment) is nan: not cut
            cut = (t1 - t0) * length > _EPS
        cut &= ~self.strictly_inside(a) & ~self.strictly_inside(b)
        return cut.any(axis=1)


class _Plane:
    """The visibility graph of the inflated obstacles at one height."""

    def __init__(self, world, height: float, inflate: float, sides: int, lo_xy, hi_xy) -> None:
        self.world = world
        self.z = float(height)
        self.lo_xy = np.asarray(lo_xy, dtype=float)
        self.hi_xy = np.asarray(hi_xy, dtype=float)
        self.polygon_list = inflated_polygons(world, height, inflate, sides)
        self.polys = _Polygons.pack(self.polygon_list)
        verts = np.concatenate(self.polygon_list) if self.polygon_list else np.zeros((0, 2))
        keep = np.all((verts >= self.lo_xy) & (verts <= self.hi_xy), axis=1)
        keep &= ~self.polys.strictly_inside(verts).any(axis=1)
        verts = verts[keep]
        if len(verts):
            keep = world.signed_distance(self._lift(verts)) >= world.uav_radius_m
            verts = verts[keep]
        self.nodes = verts
        n = len(verts)
        w = np.full((n, n), np.inf)
        for i in range(n):
            j = np.arange(i + 1, n)
            ok = self._visible(verts[i], verts[j])
            w[i, j[ok]] = np.linalg.norm(verts[j[ok]] - verts[i], axis=1)
        w = np.minimum(w, w.T)
        dense = np.where(np.isfinite(w), w, 0.0)
        if n:
            self.dist, self.pred = shortest_path(dense, method="D", directed=False, return_predecessors=True)
        else:
            self.dist, self.pred = np.zeros((0, 0)), np.zeros((0, 0), dtype=int)

    def _lift(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(xy)
        return np.concatenate([xy, np.full((len(xy), 1), self.z)], axis=1)

    def free(self, xy: np.ndarray) -> np.ndarray:
        """Points in the flyable rectangle, outside every polygon and world-clear."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        ok = np.all((xy >= self.lo_xy - 1e-9) & (xy <= self.hi_xy + 1e-9), axis=1)
        ok &= ~self.polys.strictly_inside(xy).any(axis=1)
        ok &= self.world.signed_distance(self._lift(xy)) >= self.world.uav_radius_m
        return ok

    def _visible(self, p_xy: np.ndarray, q_xy: np.ndarray) -> np.ndarray:
        """(M,): straight legs p→q_j at this height clear of the polygons and the world."""
        q_xy = np.atleast_2d(q_xy)
        if len(q_xy) == 0:
            return np.zeros(0, dtype=bool)
        a = np.repeat(np.atleast_2d(p_xy), len(q_xy), axis=0)
        ok = ~self.polys.segments_cross(a, q_xy)
        if ok.any():
            idx = np.flatnonzero(ok)
            ok[idx] = self.world.points_visible_from(self._lift(p_xy)[0], self._lift(q_xy[idx]))
        return ok

    def path(self, p: np.ndarray, q: np.ndarray) -> list[np.ndarray] | None:
        """The shortest polygon-free path from ``p`` to ``q`` (3D points at this height):
        the points after ``p`` ending with ``q``, or None if there is none."""
        p_xy, q_xy = np.asarray(p, dtype=float)[:2], np.asarray(q, dtype=float)[:2]
        if np.linalg.norm(q_xy - p_xy) < _MERGE_M:
            return [self._lift(q_xy)[0]]
        if self._visible(p_xy, q_xy[None])[0]:
            return [self._lift(q_xy)[0]]
        n = len(self.nodes)
        if n == 0:
            return None
        dp = np.where(self._visible(p_xy, self.nodes), np.linalg.norm(self.nodes - p_xy, axis=1), np.inf)
        dq = np.where(self._visible(q_xy, self.nodes), np.linalg.norm(self.nodes - q_xy, axis=1), np.inf)
        total = dp[:, None] + self.dist + dq[None, :]
        u, v = np.unravel_index(np.argmin(total), total.shape)
        if not np.isfinite(total[u, v]):
            return None
        chain = [v]
        while chain[-1] != u:
            chain.append(self.pred[u, chain[-1]])
        chain.reverse()
        return [self._lift(self.nodes[i])[0] for i in chain] + [self._lift(q_xy)[0]]

    def free_pieces(self, a_xy: np.ndarray, b_xy: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The parts of the segment a→b outside every polygon, in order from a."""
        a_xy, b_xy = np.asarray(a_xy, dtype=float), np.asarray(b_xy, dtype=float)
        if self.polys.count:
            t0, t1 = self.polys.cut_intervals(a_xy[None], b_xy[None])
            cuts = sorted((lo, hi) for lo, hi in zip(t0[0], t1[0]) if hi > lo)
        else:
            cuts = []
        pieces, t = [], 0.0
        for lo, hi in cuts:
            if lo > t:
                pieces.append((t, lo))
            t = max(t, hi)
        if t < 1.0 or not pieces and not cuts:
            pieces.append((t, 1.0))
        out = []
        for lo, hi in pieces:
            pa, pb = a_xy + lo * (b_xy - a_xy), a_xy + hi * (b_xy - a_xy)
            if self.free(np.stack([pa, pb])).all():
                out.append((pa, pb))
        return out


class _Router:
    """Collision-free connections between points at one height ``z``.

    In order: the shortest path around the obstacles inflated by ``r + margin``; the same
    with the tight inflation ``r + TIGHT_MARGIN_M`` (gaps narrower than the margin allows,
    still world-checked); and, if ``transit`` is set, a hop over the obstacles that end
    below the flyable band's top: straight up to just above them, across (around what
    still stands there), straight down.
    """

    def __init__(self, world, z: float, inflate: float, sides: int, lo, hi, transit: bool) -> None:
        self.world, self.z, self.inflate, self.sides = world, float(z), float(inflate), sides
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        self._planes: dict[tuple[float, float], _Plane] = {}
        self.main = self.plane(self.z, self.inflate)
        self.heights: list[float] = []
        if transit:
            tight = world.uav_radius_m + TIGHT_MARGIN_M
            tops = set()
            for ob in world.obstacles:
                z0, z1 = ob.z_extent()
                if z1 > self.z - self.inflate and z0 < self.z + self.inflate:  # blocks at z
                    tops.add(round(z1 + self.inflate + 0.05, 6))
            self.heights = sorted(t for t in tops if self.z < t <= self.hi[2] and t - self.inflate + tight <= self.hi[2] + 1e-9)

    def plane(self, z: float, inflate: float) -> _Plane:
        key = (round(float(z), 9), round(float(inflate), 9))
        if key not in self._planes:
            self._planes[key] = _Plane(self.world, z, inflate, self.sides, self.lo[:2], self.hi[:2])
        return self._planes[key]

    def _in_plane(self, z: float, p, q) -> list[np.ndarray] | None:
        legs = self.plane(z, self.inflate).path(p, q)
        if legs is None:
            legs = self.plane(z, self.world.uav_radius_m + TIGHT_MARGIN_M).path(p, q)
        return legs

    def connect(self, p: np.ndarray, q: np.ndarray) -> list[np.ndarray] | None:
        """Points after ``p`` ending with ``q`` (both at this height), or None."""
        legs = self._in_plane(self.z, p, q)
        if legs is not None:
            return legs
        vis = self.world.points_visible_from
        for zt in self.heights:
            p_up, q_up = np.array([p[0], p[1], zt]), np.array([q[0], q[1], zt])
            if not (vis(p, p_up[None])[0] and vis(p_up, p[None])[0] and vis(q_up, q[None])[0] and vis(q, q_up[None])[0]):
                continue
            across = self._in_plane(zt, p_up, q_up)
            if across is not None:
                return [p_up] + across + [q]
        return None


# --------------------------------------------------------------------------- the agent
class CoveragePlanner(BaseAgent):
    """A boustrophedon at a fixed altitude with footprint spacing, routed around the
    obstacles it cannot fly over (see the module docstring).

    Attributes (after :meth:`reset`):
        route: (N, 3) the planned route, start first: the way onto the altitude and one
            coverage pass (tracks, then repairs); consecutive points are straight legs.
            ``route[coverage_start:]`` is the pass (the same for every ``passes``).
        waypoints: (M, 3) what is flown, in order, start first; consecutive points are
            straight legs. With a finite ``passes``: ``route``, the further passes
            (alternately reversed), then the way back to ``goal``; the UAV hovers after its
            last point. With ``passes=None``: ``route`` itself, flown back and forth
            (ping-pong from ``coverage_start``) until the budget ends.
        coverage_start: index in ``route`` (and ``waypoints``) of the first coverage point.
        pass_end: index of the last point of the first pass, ``len(route) - 1``.
        goal: (3,) the end point the route returns to, or None (``passes=None``,
            ``return_to_start=False``, or no path back).
        track_x: (T,) x of the tracks [m]; spacing_m: the track spacing [m].
        altitude: the altitude flown [m] (the parameter, clamped to the flyable band).
        skipped: coverage points no collision-free path reaches.
    """

    name = "coverage"

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)

        altitude_m: float = Field(10.0, gt=0.0, le=1000.0,
                                  description="[m] flight altitude of the lawnmower (thesis best: 10 m, Fig. 6.9)")
        overlap: float = Field(0.0, ge=0.0, lt=0.9,
                               description="[-] fraction of the footprint width shared by neighbouring tracks")
        margin_m: float = Field(0.3, ge=0.0, le=10.0,
                                description="[m] clearance beyond the UAV radius the route keeps from obstacles")
        polygon_sides: int = Field(12, ge=4, le=64,
                                   description="sides of the polygons circumscribing round obstacles")
        max_repairs: int = Field(8, ge=0, le=100,
                                 description="extra visits for cells the tracks' footprint misses (0: none)")
        repair_step_m: float = Field(0.5, gt=0.05, le=10.0,
                                     description="[m] lattice step of the repair visits' candidates")
        region_x_m: tuple[float, float] | None = Field(
            None, description="[m] cover only this x range of the field (a team divides the field in strips)")
        passes: int | None = Field(
            1, ge=1, le=1000,
            description="coverage passes, alternating direction (thesis: 1, l. 1753-1755, 1768-1769; the "
                        "released code never repeats its path); None: repeat until the budget ends (the "
                        "previous behaviour)")
        return_to_start: bool = Field(
            True, description="after the last pass, route back to (x0, y0, h) above the start (thesis: start = "
                              "end = (-10, 0, h), l. 1753-1755; coverage_goals.yaml: goal_pose = start_pose); "
                              "Unused when passes is None")
        land: bool = Field(
            True, description="land once the route is done: the episode ends there and no more pictures are taken "
                              "(a reconstruction of the thesis's end location); false: hover until the budget ends")

    @classmethod
    def check_scenario(cls, params: "CoveragePlanner.Params", scenario) -> list[tuple[str, str]]:
        """``(param, problem)`` for each parameter that cannot hold in ``scenario`` (a
        :class:`~ipp_gym.config.ScenarioConfig`): the harness validates every agent of an
        experiment against every scenario with this, before any trial runs."""
        out = []
        lo, hi = scenario.flight.min_height_m, scenario.flight.max_height_m
        if not lo <= params.altitude_m <= hi:
            out.append(("altitude_m", f"{params.altitude_m:g} m is outside the flight band [{lo:g}, {hi:g}] m"))
        if params.region_x_m is not None:
            x0, x1 = scenario.field.x_m
            a, b = params.region_x_m
            if not (a < b and x0 <= a and b <= x1):
                out.append(("region_x_m", f"[{a:g}, {b:g}] m is not an x range inside the field [{x0:g}, {x1:g}] m"))
        return out

    def __init__(self, params: Params | None = None) -> None:
        super().__init__()
        self.params = params if params is not None else self.Params()
        self.route = np.zeros((0, 3))
        self.waypoints = np.zeros((0, 3))
        self.coverage_start = 0
        self.pass_end = 0
        self.goal: np.ndarray | None = None
        self._router: _Router | None = None
        self.track_x = np.zeros(0)
        self.spacing_m = float("nan")
        self.altitude = float("nan")
        self.skipped: list[np.ndarray] = []
        self._order: list[int] = []
        self._cycle: list[int] = []
        self._k = 0
        self.n_settles = 0
        self.n_unsafe = 0
        self.n_advances = 0

    # ------------------------------------------------------------------ planning
    def reset(self, context: Any, seed: int | None = None) -> None:
        super().reset(context, seed)
        if context is None:
            raise ValueError("CoveragePlanner needs the env's planning context")
        lo, hi = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
        h = float(self.params.altitude_m)
        if not lo[2] <= h <= hi[2]:
            warnings.warn(f"coverage altitude {h} m is outside the flyable band [{lo[2]:.2f}, {hi[2]:.2f}] m; "
                          "clamped", RuntimeWarning, stacklevel=2)
            h = float(np.clip(h, lo[2], hi[2]))
        start = np.asarray(context.position, dtype=float)
        # where obstacles are found in flight the route is planned on what has been seen
        # (unknown space as free: the lawnmower's pattern over the field) and every leg is
        # checked on the known world as flown (unknown space as occupied; act)
        optimistic = getattr(context.world, "optimistic", None)
        self._finds_obstacles = callable(optimistic)
        if self._finds_obstacles:
            context = dataclasses.replace(context, world=optimistic())
        route, k0 = self._plan(context, h, start)
        if route is None:  # no way up or down to the altitude: cover at the start height
            warnings.warn(f"no collision-free way from the start to {h} m; covering at the start height "
                          f"{start[2]:.2f} m", RuntimeWarning, stacklevel=2)
            h = float(np.clip(start[2], lo[2], hi[2]))
            route, k0 = self._plan(context, h, start)
            if route is None:
                route, k0 = start[None, :], 0
        self.coverage_start = k0
        self.pass_end = len(route) - 1
        self.altitude = h
        self.goal = None
        n = len(route)
        self.route = route
        if self.params.passes is None:  # the previous behaviour: ping-pong until the budget ends
            self.waypoints = route
            back = list(range(n - 2, k0 - 1, -1))
            self._cycle = (back + list(range(k0 + 1, n))) if n - k0 > 1 else []
        else:
            self.waypoints = self._unrolled(route, k0, h, start)
            self._cycle = []
        self._check_route(context.world)
        self._order = list(range(1, len(self.waypoints)))
        self._k = 0
        self.n_settles = 0
        self.n_unsafe = 0
        self.n_advances = 0
        self._detours = 0

    def _unrolled(self, route: np.ndarray, k0: int, h: float, start: np.ndarray) -> np.ndarray:
        """``route`` (the way up and one pass) with the coverage part ``route[k0:]`` flown
        ``passes`` times, alternating direction, then (``return_to_start``) the way back to
        the point above the start at ``h`` (or, where it is not free, to where the route
        reached ``h``): the whole route flown."""
        pts = [q for q in route]
        part = route[k0:]
        for i in range(1, self.params.passes):
            seq = part[::-1] if i % 2 else part
            pts.extend(seq[1:])
        if self.params.return_to_start and len(part):
            router = self._router
            goal = np.array([start[0], start[1], h])
            if not router.main.free(goal[None, :2])[0]:  # where the route reached the altitude
                goal = route[int(np.argmax(np.abs(route[:, 2] - h) < _MERGE_M))]
            legs = router.connect(pts[-1], goal)
            if legs is None:
                warnings.warn(f"no collision-free way back from {np.round(pts[-1], 3).tolist()} to "
                              f"{np.round(goal, 3).tolist()}; the route ends where the last pass ends",
                              RuntimeWarning, stacklevel=3)
            else:
                pts.extend(legs)
                self.goal = np.asarray(goal, dtype=float).copy()
        return _dedupe(np.array(pts))

    def _plan(self, context, h: float, start: np.ndarray):
        world, grid, cam = context.world, context.grid, context.sensor.camera
        p = self.params
        lo, hi = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
        inflate = world.uav_radius_m + p.margin_m
        router = _Router(world, h, inflate, p.polygon_sides, lo, hi, transit=True)
        self._router = router
        plane = router.main

        # tracks along y, spaced by the footprint width
        hx, hy = cam.half_extent(h)
        s = 2.0 * hx * (1.0 - p.overlap)
        x0, x1 = (grid.x_min, grid.x_max) if p.region_x_m is None else (
            max(grid.x_min, min(p.region_x_m)), min(grid.x_max, max(p.region_x_m)))
        width = x1 - x0
        n_tracks = max(1, math.ceil((width - s / 2 - hx) / s + 1 - 1e-9))
        xs = np.clip(x0 + s / 2 + s * np.arange(n_tracks), lo[0], hi[0])
        y_a, y_b = grid.y_min + hy, grid.y_max - hy
        if y_a > y_b:
            y_a = y_b = (grid.y_min + grid.y_max) / 2
        y_a, y_b = float(np.clip(y_a, lo[1], hi[1])), float(np.clip(y_b, lo[1], hi[1]))
        self.track_x, self.spacing_m = xs, s

        # the free parts of each track (ascending y)
        tracks = [_track_pieces(plane, x, y_a, y_b, lo[1], hi[1], hx) for x in xs]

        # four orientations; enter at the end nearest the start
        best = None
        for order in (range(len(xs)), range(len(xs) - 1, -1, -1)):
            for up_first in (True, False):
                pts = []
                for i, t in enumerate(order):
                    pieces = tracks[t]
                    up = up_first == (i % 2 == 0)
                    seq = pieces if up else [(b, a) for a, b in reversed(pieces)]
                    for pa, pb in seq:
                        pts.extend([pa, pb])
                if not pts:
                    continue
                dist = float(np.linalg.norm(pts[0] - start[:2]))
                if best is None or dist < best[0] - 1e-9:
                    best = (dist, pts)
        coverage = [np.array([q[0], q[1], h]) for q in best[1]] if best is not None else []

        # the way onto the altitude
        route = [start.copy()]
        above = np.array([start[0], start[1], h])
        if abs(start[2] - h) < _MERGE_M:
            pass
        elif world.points_visible_from(start, above[None])[0] and world.points_visible_from(above, start[None])[0]:
            route.append(above)
        else:
            approach = self._approach(context, start, h, inflate, coverage, plane)
            if approach is None:
                return None, 0
            route.extend(approach)
        self.skipped = []
        k0 = len(route) - 1
        first = True
        for q in coverage:
            legs = router.connect(route[-1], q)
            if legs is None:
                self.skipped.append(q)
                continue
            route.extend(legs)
            if first:
                k0, first = len(route) - 1, False
        if not first and p.max_repairs > 0:
            route.extend(self._repairs(context, router, route[k0:], h, hx, hy))
        return _dedupe(np.array(route)), self._index_after_dedupe(route, k0)

    def _repairs(self, context, router: _Router, coverage_route: list[np.ndarray], h: float,
                 hx: float, hy: float) -> list[np.ndarray]:
        """Extra visits for the cells the lawnmower's footprint missed (behind obstacles).

        Greedy: of the free points of a ``repair_step_m`` lattice at the altitude, fly to
        the one whose footprint holds the most missed cells (the nearest on ties) if a
        collision-free path reaches it, until nothing missed can be seen or
        ``max_repairs`` visits are added.
        """
        p = self.params
        cells = context.grid.centers[~np.asarray(context.obstacle_mask, dtype=bool)]
        if p.region_x_m is not None:
            cells = cells[(cells[:, 0] >= min(p.region_x_m)) & (cells[:, 0] <= max(p.region_x_m))]
        seen = _footprint_union(cells, _samples(np.array(coverage_route)), hx, hy)
        if seen.all():
            return []
        lo, hi = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
        gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1e-9, p.repair_step_m),
                             np.arange(lo[1], hi[1] + 1e-9, p.repair_step_m))
        cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
        cand = cand[router.plane(h, context.world.uav_radius_m + TIGHT_MARGIN_M).free(cand)]
        out: list[np.ndarray] = []
        cur = coverage_route[-1]
        while len(out) < p.max_repairs and len(cand) and not seen.all():
            missed = cells[~seen]
            hits = ((np.abs(cand[:, None, 0] - missed[None, :, 0]) <= hx + 1e-9)
                    & (np.abs(cand[:, None, 1] - missed[None, :, 1]) <= hy + 1e-9)).sum(axis=1)
            useful = hits > 0
            cand, hits = cand[useful], hits[useful]
            if not len(cand):
                break
            d = np.linalg.norm(cand - cur[:2], axis=1)
            order = np.lexsort((d, -hits))
            for j in order[:16]:  # a few tries before dropping unreachable candidates
                q = np.array([cand[j, 0], cand[j, 1], h])
                legs = router.connect(cur, q)
                if legs is not None:
                    break
            else:
                cand = np.delete(cand, order[:16], axis=0)
                continue
            seen |= _footprint_union(cells, _samples(np.array([cur] + legs)), hx, hy)
            out.extend(legs)
            cur = legs[-1]
            cand = np.delete(cand, j, axis=0)
        return out

    @staticmethod
    def _index_after_dedupe(route: list[np.ndarray], k: int) -> int:
        """Index of ``route[k]`` once near-duplicate neighbours are merged."""
        return len(_dedupe(np.array(route[: k + 1]))) - 1

    def _approach(self, context, start, h, inflate, coverage, plane_h) -> list[np.ndarray] | None:
        """Route at the start height to a point whose vertical leg to ``h`` is clear."""
        world = context.world
        lo, hi = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
        router0 = _Router(world, start[2], inflate, self.params.polygon_sides, lo, hi, transit=False)
        plane0 = router0.main
        cands = [q[:2] for q in coverage[:1]]
        rest = [q[:2] for q in coverage[1:]] + list(plane_h.nodes) + list(plane0.nodes)
        rest.sort(key=lambda c: float(np.linalg.norm(c - start[:2])))
        for c in (cands + rest)[:_MAX_APPROACH_CANDIDATES]:
            low_pt = np.array([c[0], c[1], start[2]])
            high_pt = np.array([c[0], c[1], h])
            if not (world.points_visible_from(low_pt, high_pt[None])[0]
                    and world.points_visible_from(high_pt, low_pt[None])[0]):
                continue
            legs = router0.connect(start, low_pt)
            if legs is None:
                continue
            return legs + [high_pt]
        return None

    def _check_route(self, world) -> None:
        """Every leg flown, both ways, must be collision free (true by construction)."""
        r = self.waypoints
        for a, b in zip(r[:-1], r[1:]):
            ok_ab = world.points_visible_from(a, b[None])[0]
            ok_ba = world.points_visible_from(b, a[None])[0]
            if not (ok_ab and ok_ba):  # pragma: no cover - a bug in the construction
                raise AssertionError(f"coverage route leg {a.tolist()} -> {b.tolist()} is not collision free")

    # ------------------------------------------------------------------ flying
    def _target_index(self) -> int | None:
        if self._k < len(self._order):
            return self._order[self._k]
        if not self._cycle:
            return None
        return self._cycle[(self._k - len(self._order)) % len(self._cycle)]

    @property
    def finished(self) -> bool:
        """True once the route is flown and the planner lands (``land``; never with
        ``passes=None``, whose route repeats until the budget ends)."""
        return bool(self.params.land and self.params.passes is not None and len(self.waypoints) >= 2
                    and self._target_index() is None)

    def act(self, observation: Any, context: Any) -> np.ndarray:
        if len(self.waypoints) < 2:
            return safe_hover_action(context)
        # the planned leg; a settling hover first if the UAV is not at rest; should a leg
        # ever fail as flown, the next route point that is safe
        horizon = len(self._order) + 2 * len(self._cycle) + 1
        for _ in range(horizon):
            i = self._target_index()
            if i is None:
                break
            target = self.waypoints[i]
            if np.linalg.norm(target - context.position) < _MERGE_M:
                self._k += 1
                continue
            action, settle = checked_leg(context, target)
            if action is not None:
                self._k += 1
                self._detours = 0
                return action
            if settle:
                self.n_settles += 1
                return safe_hover_action(context)
            if getattr(context, "teammates", ()) and context.world.points_visible_from(
                    context.position, np.asarray(target, dtype=float)[None])[0]:
                # clear of the world but not of a teammate's flight: wait for it to pass
                self.n_unsafe += 1
                return safe_hover_action(context)
            if getattr(self, "_finds_obstacles", False):
                # the way on may lie in space not yet seen: fly the longest safe part of the
                # straight leg toward the route point, and look again from there
                action = toward(context, target)
                if action is None and self._detours < MAX_DETOURS:
                    action = detour(context, target)  # round what blocks the straight way
                    self._detours += action is not None
                if action is not None:
                    self.n_advances += 1
                    return action
            self.n_unsafe += 1
            self._k += 1
            self._detours = 0
        return safe_hover_action(context)


#: the fractions of a leg :func:`toward` tries, longest first
TOWARD_FRACTIONS = (0.75, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05, 0.02)


#: the detours :meth:`CoveragePlanner.act` flies toward one route point before it skips it
MAX_DETOURS = 8
_DIRECTIONS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)],
                       dtype=float)
_DIRECTIONS /= np.linalg.norm(_DIRECTIONS, axis=1, keepdims=True)


def detour(context: Any, target: np.ndarray, lengths=(2.0, 1.5, 1.0), min_progress_m: float = 0.25) -> np.ndarray | None:
    """A straight leg of one of ``lengths`` [m] along one of the 26 axis and diagonal
    directions that brings the UAV at least ``min_progress_m`` nearer ``target`` and is safe
    as flown (:func:`checked_leg`), the one ending nearest the target; None if there is none."""
    pos = np.asarray(context.position, dtype=float)
    goal = np.asarray(target, dtype=float)
    ends = (pos + np.asarray(lengths, dtype=float)[:, None, None] * _DIRECTIONS[None]).reshape(-1, 3)
    lo, hi = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
    ends = ends[np.all((ends >= lo) & (ends <= hi), axis=1)]
    left = np.linalg.norm(ends - goal, axis=1)
    keep = left <= np.linalg.norm(goal - pos) - min_progress_m
    for i in np.flatnonzero(keep)[np.argsort(left[keep], kind="stable")]:
        action, _ = checked_leg(context, ends[i])
        if action is not None:
            return action
    return None


def toward(context: Any, target: np.ndarray, min_leg_m: float = 0.5) -> np.ndarray | None:
    """The straight-leg action to the farthest of :data:`TOWARD_FRACTIONS` of the way to
    ``target`` that is safe as flown (:func:`checked_leg` on the context's world), at least
    ``min_leg_m`` long; None if there is none."""
    pos = np.asarray(context.position, dtype=float)
    seg = np.asarray(target, dtype=float) - pos
    length = float(np.linalg.norm(seg))
    for f in TOWARD_FRACTIONS:
        if f * length < min_leg_m:
            break
        action, _ = checked_leg(context, pos + f * seg)
        if action is not None:
            return action
    return None


def _track_pieces(plane: _Plane, x: float, y_a: float, y_b: float, y_lo: float, y_hi: float,
                  reach: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The pieces (xy start, xy end; ascending y) of the track x, y_a..y_b to fly.

    Its parts outside the inflated obstacles, and where an end of the track lies behind
    an obstacle, a point from which the footprint still sees that end of the strip: the
    nearest free point beyond the obstacle along the line, or, if the obstacle reaches
    the wall, the nearest free point on the end's row within ``reach`` of the track.
    """
    full = plane.free_pieces(np.array([x, y_lo]), np.array([x, y_hi]))
    free = [(float(a[1]), float(b[1])) for a, b in full]
    out = [(np.array([x, max(a, y_a)]), np.array([x, min(b, y_b)])) for a, b in free if b >= y_a and a <= y_b]
    ends = [(y_a, [b for a, b in free if b < y_a][-1:], 0)]
    if y_b > y_a:
        ends.append((y_b, [a for a, b in free if a > y_b][:1], len(out) + 1))
    for y_end, beyond, _ in ends:
        if any(a <= y_end <= b for a, b in free):
            continue
        if beyond:
            p = np.array([x, beyond[0]])
        else:
            p = _nearest_free_on_row(plane, x, y_end, reach)
            if p is None:
                continue
        if y_end == y_a:
            out.insert(0, (p, p))
        else:
            out.append((p, p))
    return out


def _nearest_free_on_row(plane: _Plane, x: float, y: float, reach: float, step: float = 0.1):
    """The free point (x + dx, y) with the smallest |dx| <= reach, or None."""
    dx = np.arange(step, reach + 1e-9, step)
    cand = np.stack([x + np.concatenate([dx, -dx]), np.full(2 * len(dx), y)], axis=1)
    order = np.argsort(np.concatenate([dx, dx]), kind="stable")
    cand = cand[order]
    ok = plane.free(cand)
    return cand[np.argmax(ok)] if ok.any() else None


def _samples(route: np.ndarray, step: float = 0.25) -> np.ndarray:
    """Points every ``step`` metres (at most) along the polyline ``route``."""
    if len(route) < 2:
        return np.asarray(route, dtype=float).reshape(-1, 3)
    out = [route[:1]]
    for a, b in zip(route[:-1], route[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.concatenate(out)


def _footprint_union(cells: np.ndarray, poses: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """(C,): cells (C, 2) inside the footprint rectangle of some pose: |c − p| <= (hx, hy) + 1e-9
    on both axes.

    The cells' x and y take few distinct values (they are grid centres), and for one pose the
    columns it covers form one run of the sorted distinct x values (|x − p| computed in floats
    is monotone on each side of p), likewise the rows: so the union is rasterised on that
    lattice, each pose adding its rectangle of runs to a 2-D difference array, in
    O(poses × (columns + rows) + columns × rows) instead of O(poses × cells) — the same
    comparisons, so the same answer (tested against the pairwise form)."""
    cells = np.asarray(cells, dtype=float).reshape(-1, 2)
    poses = np.asarray(poses, dtype=float)
    if not len(cells) or not len(poses):
        return np.zeros(len(cells), dtype=bool)
    xs, ix = np.unique(cells[:, 0], return_inverse=True)
    ys, iy = np.unique(cells[:, 1], return_inverse=True)
    if len(xs) + len(ys) > len(cells):  # not a lattice (a pose would cost more than the cells): pairwise
        return _footprint_union_pairwise(cells, poses, hx, hy)
    runs = []
    for axis, vals, half in ((0, xs, hx), (1, ys, hy)):
        first, last, any_ok = (np.empty(len(poses), dtype=np.intp), np.empty(len(poses), dtype=np.intp),
                               np.empty(len(poses), dtype=bool))
        for k in range(0, len(poses), 4096):  # (4096, distinct values) at a time: bounded memory
            ok = np.abs(vals[None, :] - poses[k:k + 4096, axis, None]) <= half + 1e-9
            any_ok[k:k + 4096] = ok.any(axis=1)
            first[k:k + 4096] = ok.argmax(axis=1)
            last[k:k + 4096] = ok.shape[1] - 1 - ok[:, ::-1].argmax(axis=1)
        runs.append((first, last, any_ok))
    (x0, x1, okx), (y0, y1, oky) = runs
    use = okx & oky
    diff = np.zeros((len(ys) + 1, len(xs) + 1), dtype=np.int64)
    for r, c, v in ((y0, x0, 1), (y0, x1 + 1, -1), (y1 + 1, x0, -1), (y1 + 1, x1 + 1, 1)):
        np.add.at(diff, (r[use], c[use]), v)
    covered = np.cumsum(np.cumsum(diff, axis=0), axis=1)[: len(ys), : len(xs)] > 0
    return covered[iy, ix]


def _footprint_union_pairwise(cells: np.ndarray, poses: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """:func:`_footprint_union` by comparing every cell with every pose (in chunks of poses)."""
    seen = np.zeros(len(cells), dtype=bool)
    for chunk in np.array_split(poses, max(1, len(poses) // 256)):
        seen |= ((np.abs(cells[:, None, 0] - chunk[None, :, 0]) <= hx + 1e-9)
                 & (np.abs(cells[:, None, 1] - chunk[None, :, 1]) <= hy + 1e-9)).any(axis=1)
    return seen


def _dedupe(route: np.ndarray) -> np.ndarray:
    """Drop points within ``_MERGE_M`` of their predecessor."""
    if len(route) == 0:
        return route
    keep = [0]
    for i in range(1, len(route)):
        if np.linalg.norm(route[i] - route[keep[-1]]) >= _MERGE_M:
            keep.append(i)
    return route[keep]
