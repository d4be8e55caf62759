"""Obstacles found in flight (issue 30, part 2): a range sensor, a 3D log-odds voxel map
and the world a planner knows.

The thesis plans on "a known and static environment" and names as future work to "fuse the
sensor data from a distance sensor so that it can dynamically update the obstacle map"
(thesis.txt l. 2108-2110); its ESDF is built once, offline, with voxblox (l. 614-644). The
released code (``ajitham123/IPP-SaR``) loads a fixed ESDF. Everything here is therefore a
reconstruction, stated in full:

* **The range sensor** (:class:`RangeSensor`) is a full-sphere depth sensor (a ring of depth
  cameras, or a dome lidar): rays every ``resolution_deg`` in azimuth (360°) and elevation
  (−90° … 90°, ray centres half a step in from the poles), ``range_m`` long, a scan every
  1/``rate_hz`` seconds on the env's clock. Each ray returns the exact distance to the first
  *opaque* obstacle or the ground (:func:`ray_distances`, closed forms per primitive);
  danger zones are transparent and are declared (known from the start). A return gets
  Gaussian noise of ``noise_std_m`` truncated at 3σ (the sensor's stated accuracy bound);
  no return within range reads ``range_m``.
* **The voxel map** (:class:`VoxelMap`) holds log-odds over cubes of ``voxel_m`` covering
  the field from the ground to the world's top. A scan adds ``L_OCC`` to the voxel of each
  return and ``L_FREE`` to each voxel it *proves* empty (carving); values are clamped to
  ±``L_CLAMP``. A voxel is free below ``FREE_BELOW``, occupied above ``OCCUPIED_ABOVE``,
  unknown between. Carving is conservative: a voxel (bounding sphere of radius
  h = voxel_m·√3/2 around its centre c, at distance r from the sensor) is carved only when
  every ray within its angular radius asin(h/r) returns beyond r + h + 3σ; a voxel the
  sensor sits next to (r < 2h) is carved when the scan's nearest return is beyond r + h + 3σ
  (the whole ball is seen). So a carved voxel holds no obstacle wider than the ray spacing
  at its range (resolution_deg · range; 0.52 m at 15 m with 2° rays): the one assumption.
  Since noise is bounded by 3σ, no return ever falls in a carved voxel: the log-odds never
  conflict, and one carve or one return decides a voxel.
* **The known world** (:class:`KnownWorld`) is what planners fly on: a
  :class:`~ipp_gym.world.World` whose collision field is the distance to every voxel not
  known free (unknown space counts as occupied), from a Euclidean distance transform of the
  voxel grid (the ESDF), minus voxel_m·√3 (the distance between voxel centres under-states
  the distance to a voxel's cube by at most h, and a point lies within h of its voxel's
  centre), so it is never more than the true distance (tested); plus the ground, the walls
  and the declared danger zones exactly. Its opaque obstacles (what blocks the camera in a
  planner's predicted shots, and what the coverage planner routes around) are the occupied
  voxels merged into boxes. The ground layer (z < voxel_m) is left out of the ESDF: the
  ground plane is known and in the collision field exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ipp_gym.geometry import Box, Cylinder, Sphere, as_points
from ipp_gym.trajectory import measurement_times
from ipp_gym.world import World, _slab_interval

__all__ = ["RangeSensor", "VoxelMap", "KnownWorld", "ray_distances", "KnownMap",
           "L_OCC", "L_FREE", "L_CLAMP", "FREE_BELOW", "OCCUPIED_ABOVE"]

#: log-odds added per return in a voxel (the OG's occupied increment, ln(0.7/0.3))
L_OCC = 0.85
#: log-odds added per carve (a carve is a proof: one suffices, see the module doc)
L_FREE = -2.0
#: log-odds clamp
L_CLAMP = 4.0
#: a voxel is free below this log-odds
FREE_BELOW = -1.0
#: a voxel is occupied above this log-odds
OCCUPIED_ABOVE = 0.5
_NOISE_SIGMAS = 3.0


# --------------------------------------------------------------------------- rays
def ray_distances(world: World, origin: np.ndarray, directions: np.ndarray, max_range: float) -> np.ndarray:
    """(m,) distance along each unit direction from ``origin`` to the first opaque obstacle
    or the ground (z = 0), ``inf`` where nothing lies within ``max_range``. Exact for boxes,
    spheres and capped cylinders; another primitive is sphere-traced on its signed distance."""
    o = np.asarray(origin, dtype=float).reshape(3)
    d = np.asarray(directions, dtype=float)
    seg = d * max_range
    best = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        tg = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
    best = np.where(tg <= max_range, tg, best)
    for ob in world.obstacles:
        if not ob.opaque:
            continue
        best = np.minimum(best, _entry_distance(ob, o, d, seg, max_range))
    return best


def _entry_distance(ob, o: np.ndarray, d: np.ndarray, seg: np.ndarray, max_range: float) -> np.ndarray:
    if isinstance(ob, Box):
        t0, t1 = _slab_interval(o, seg, ob.lower, ob.upper)
        return np.where(t0 <= t1, t0 * max_range, np.inf)
    if isinstance(ob, Sphere):
        return _quadratic_entry(o - ob.center_m, d, ob.radius_m, max_range)
    if isinstance(ob, Cylinder):
        lo = np.array([-np.inf, -np.inf, ob.z_min])
        hi = np.array([np.inf, np.inf, ob.z_max])
        t0, t1 = _slab_interval(o, seg, lo, hi)
        f = o[:2] - ob.center_m
        dd = d[:, :2]
        qa = np.einsum("ij,ij->i", dd, dd)
        qb = 2 * dd @ f
        qc = float(f @ f) - ob.radius_m**2
        disc = qb**2 - 4 * qa * qc
        with np.errstate(divide="ignore", invalid="ignore"):
            sq = np.sqrt(np.maximum(disc, 0.0))
            r0 = np.where(qa > 0, (-qb - sq) / (2 * qa), -np.inf if qc <= 0 else np.inf)
            r1 = np.where(qa > 0, (-qb + sq) / (2 * qa), np.inf if qc <= 0 else -np.inf)
        r0, r1 = np.where(disc >= 0, r0, np.inf), np.where(disc >= 0, r1, -np.inf)
        lo_t = np.maximum(t0 * max_range, np.maximum(r0, 0.0))
        hi_t = np.minimum(t1 * max_range, r1)
        return np.where((t0 <= t1) & (lo_t <= hi_t), lo_t, np.inf)
    return _traced_entry(ob, o, d, max_range)


def _quadratic_entry(f: np.ndarray, d: np.ndarray, radius: float, max_range: float) -> np.ndarray:
    qb = 2 * d @ f
    qc = float(f @ f) - radius**2
    disc = qb**2 - 4 * qc
    sq = np.sqrt(np.maximum(disc, 0.0))
    r0, r1 = (-qb - sq) / 2, (-qb + sq) / 2
    t = np.where(r0 >= 0, r0, 0.0)
    return np.where((disc >= 0) & (r1 >= 0) & (t <= max_range), t, np.inf)


def _traced_entry(ob, o: np.ndarray, d: np.ndarray, max_range: float, steps: int = 256) -> np.ndarray:
    t = np.zeros(len(d))
    out = np.full(len(d), np.inf)
    active = np.ones(len(d), dtype=bool)
    for _ in range(steps):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        s = ob.signed_distance(o + t[idx, None] * d[idx])
        hit = s < 1e-4
        out[idx[hit]] = t[idx[hit]]
        t[idx] += np.maximum(s, 1e-4)
        active[idx[hit | (t[idx] > max_range)]] = False
    return out


@dataclass(frozen=True)
class RangeSensor:
    """The full-sphere range sensor (module doc). ``resolution_deg`` must divide 180."""

    range_m: float = 15.0
    resolution_deg: float = 2.0
    rate_hz: float = 1.0
    noise_std_m: float = 0.03
    _dirs: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # one constrained type: the scenario config's fields are the sensor's checks
        from pydantic import ValidationError

        from ipp_gym.config import RangeSensorConfig

        try:
            RangeSensorConfig(range_m=self.range_m, resolution_deg=self.resolution_deg, rate_hz=self.rate_hz,
                              noise_std_m=self.noise_std_m)
        except ValidationError as exc:
            err = exc.errors()[0]
            msg = err["msg"].removeprefix("Value error, ")
            got = "" if "got" in msg else f" (got {err.get('input')!r})"
            raise ValueError(f"RangeSensor.{err['loc'][0]}: {msg}{got}") from None
        el, az = self.angles
        ee, aa = np.meshgrid(el, az, indexing="ij")
        dirs = np.stack([np.cos(ee) * np.cos(aa), np.cos(ee) * np.sin(aa), np.sin(ee)], axis=-1)
        dirs.setflags(write=False)
        object.__setattr__(self, "_dirs", dirs)

    @property
    def shape(self) -> tuple[int, int]:
        """(elevation rows, azimuth columns) of a scan's depth image."""
        n = int(round(180.0 / self.resolution_deg))
        return n, 2 * n

    @property
    def angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Ray centres [rad]: elevations from −π/2 + Δ/2 up, azimuths from −π + Δ/2."""
        n_el, n_az = self.shape
        step = math.radians(self.resolution_deg)
        return -math.pi / 2 + step * (np.arange(n_el) + 0.5), -math.pi + step * (np.arange(n_az) + 0.5)

    @property
    def directions(self) -> np.ndarray:
        """(n_el, n_az, 3) unit ray directions."""
        return self._dirs

    def scan(self, world: World, origin: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A depth image (n_el, n_az) [m] from ``origin`` against the true ``world``:
        ``range_m`` where nothing returns, else the noisy distance (noise truncated at 3σ)."""
        true = ray_distances(world, origin, self._dirs.reshape(-1, 3), self.range_m).reshape(self.shape)
        hit = np.isfinite(true)
        out = np.full(self.shape, self.range_m)
        if self.noise_std_m > 0 and hit.any():
            noise = np.clip(rng.standard_normal(int(hit.sum())), -_NOISE_SIGMAS, _NOISE_SIGMAS) * self.noise_std_m
            out[hit] = np.maximum(true[hit] + noise, 0.0)
        else:
            out[hit] = true[hit]
        return out


# --------------------------------------------------------------------------- the voxel map
class VoxelMap:
    """Log-odds over the voxels of the field (module doc).

    Args:
        bounds: the field (its ``x``/``y`` extent) and ``top_m`` the grid's top [m].
        voxel_m: the voxel's edge [m].
    """

    def __init__(self, x_range: tuple[float, float], y_range: tuple[float, float], top_m: float, voxel_m: float):
        if not (math.isfinite(voxel_m) and voxel_m > 0):
            raise ValueError(f"VoxelMap voxel_m must be a positive finite number, got {voxel_m!r}")
        self.voxel_m = float(voxel_m)
        self.origin = np.array([x_range[0], y_range[0], 0.0])
        ext = np.array([x_range[1] - x_range[0], y_range[1] - y_range[0], top_m])
        self.shape = tuple(int(max(1, math.ceil(e / voxel_m - 1e-9))) for e in ext)
        self.logodds = np.zeros(self.shape, dtype=np.float32)
        self.version = 0
        axes = [self.origin[i] + voxel_m * (np.arange(self.shape[i]) + 0.5) for i in range(3)]
        self._axes = axes

    @property
    def half_diagonal_m(self) -> float:
        return self.voxel_m * math.sqrt(3) / 2

    @property
    def free(self) -> np.ndarray:
        return self.logodds < FREE_BELOW

    @property
    def occupied(self) -> np.ndarray:
        return self.logodds > OCCUPIED_ABOVE

    @property
    def unknown(self) -> np.ndarray:
        return ~(self.free | self.occupied)

    def index_of(self, points: np.ndarray) -> np.ndarray:
        """(m, 3) voxel indices of points, clipped into the grid."""
        p = as_points(points)
        idx = np.floor((p - self.origin) / self.voxel_m).astype(np.int64)
        return np.clip(idx, 0, np.array(self.shape) - 1)

    def centres(self, lo: np.ndarray, hi: np.ndarray) -> tuple[tuple[slice, ...], np.ndarray]:
        """The voxel sub-block (slices) whose centres lie in [lo, hi], and those centres (..., 3)."""
        sl = []
        for i in range(3):
            a = int(max(0, math.floor((lo[i] - self.origin[i]) / self.voxel_m)))
            b = int(min(self.shape[i], math.ceil((hi[i] - self.origin[i]) / self.voxel_m) + 1))
            sl.append(slice(a, max(a, b)))
        gx, gy, gz = np.meshgrid(*(self._axes[i][sl[i]] for i in range(3)), indexing="ij")
        return tuple(sl), np.stack([gx, gy, gz], axis=-1)

    def integrate(self, sensor: RangeSensor, origin: np.ndarray, depth: np.ndarray) -> None:
        """Fuse one scan's depth image taken at ``origin`` (see the module doc)."""
        o = np.asarray(origin, dtype=float).reshape(3)
        hit = depth < sensor.range_m
        if hit.any():  # returns: their voxels occupied
            pts = o + sensor.directions[hit] * depth[hit][:, None]
            inside = np.all((pts >= self.origin) & (pts < self.origin + self.voxel_m * np.array(self.shape)), axis=1)
            idx = self.index_of(pts[inside])
            mark = np.zeros(self.logodds.size, dtype=bool)  # each voxel once per scan
            mark[np.ravel_multi_index(idx.T, self.shape)] = True
            self.logodds.reshape(-1)[mark] += L_OCC
        self._carve(sensor, o, depth)
        np.clip(self.logodds, -L_CLAMP, L_CLAMP, out=self.logodds)
        self.version += 1

    def _carve(self, sensor: RangeSensor, o: np.ndarray, depth: np.ndarray) -> None:
        h = self.half_diagonal_m
        margin = _NOISE_SIGMAS * sensor.noise_std_m + 1e-6
        reach = sensor.range_m - h - margin
        if reach <= 0:
            return
        sl, c = self.centres(o - reach, o + reach)
        if c.size == 0:
            return
        block = self.logodds[sl]
        cand = block >= FREE_BELOW  # not yet free (free stays free: the world is static)
        v = c[cand] - o
        r = np.linalg.norm(v, axis=1)
        # the farthest point of the cube from the sensor: what every ray through it must pass
        r_far = np.linalg.norm(np.abs(v) + self.voxel_m / 2, axis=1)
        spacing = math.radians(sensor.resolution_deg)  # the arc between rays, per metre of range
        ok = r_far * (1.0 + spacing) + margin < sensor.range_m
        near = ok & (r < 2 * h)
        far = ok & ~near
        free = np.zeros(len(r), dtype=bool)
        free[near] = r_far[near] * (1.0 + spacing) + margin < float(depth.min())
        if far.any():
            free[far] = self._carve_far(sensor, v[far], r[far], r_far[far], depth, h, margin)
        where = np.flatnonzero(cand.reshape(-1))[free]
        block[np.unravel_index(where, block.shape)] += L_FREE  # a view: writes into the map

    def _carve_far(self, sensor, v, r, r_far, depth, h, margin) -> np.ndarray:
        step = math.radians(sensor.resolution_deg)
        n_el, n_az = depth.shape
        el = np.arcsin(np.clip(v[:, 2] / r, -1, 1))
        az = np.arctan2(v[:, 1], v[:, 0])
        alpha = np.arcsin(np.minimum(h / r, 1.0))
        row = np.clip(np.floor((el + math.pi / 2) / step), 0, n_el - 1).astype(np.int64)
        col = np.floor((az + math.pi) / step).astype(np.int64) % n_az
        k_el = np.ceil(alpha / step).astype(np.int64) + 1
        cos_edge = np.cos(np.minimum(np.abs(el) + alpha, math.pi / 2))
        with np.errstate(divide="ignore"):
            k_az_f = np.where(cos_edge > 1e-6, np.ceil(alpha / np.maximum(cos_edge, 1e-12) / step) + 1, n_az)
        k_az = np.minimum(k_az_f, n_az // 2).astype(np.int64)
        # one separable minimum filter per window in use: the elevation pass once per
        # height, then the azimuth pass (wrapping round) per width
        full = k_az >= n_az // 2
        k_az = np.where(full, n_az // 2, k_az)
        code = k_el * (n_az + 1) + k_az
        need = r_far * (1.0 + step) + margin  # beyond the cube by the noise and a ray spacing's arc
        out = np.zeros(len(r), dtype=bool)
        by_rows: dict[int, np.ndarray] = {}
        counts = np.bincount(code)
        for c in np.flatnonzero(counts):
            sel = code == c
            ke, ka = int(c // (n_az + 1)), int(c % (n_az + 1))
            rows = by_rows.get(ke)
            if rows is None:
                rows = by_rows[ke] = ndimage.minimum_filter1d(depth, 2 * ke + 1, axis=0, mode="nearest")
            if ka >= n_az // 2:
                out[sel] = need[sel] < rows.min(axis=1)[row[sel]]
            else:
                m = ndimage.minimum_filter1d(rows, 2 * ka + 1, axis=1, mode="wrap")
                out[sel] = need[sel] < m[row[sel], col[sel]]
        return out

    # ----------------------------------------------------------------- derived
    def esdf(self) -> np.ndarray:
        """Distance [m] from each free voxel's centre to the nearest voxel centre not known
        free, −voxel_m at a voxel not known free (its depth there is never needed: a flight
        is rejected on entering it). The ground layer counts as free (the ground plane is
        known)."""
        free = self.free
        free[:, :, 0] = True
        if free.all():
            return np.full(self.shape, np.inf, dtype=np.float32)
        out = ndimage.distance_transform_edt(free, sampling=self.voxel_m).astype(np.float32)
        out[~free] = -self.voxel_m
        return out

    def occupied_boxes(self) -> list[Box]:
        """The occupied voxels above the ground layer as boxes: vertical runs per column,
        then merged along x and along y where they match."""
        occ = self.occupied.copy()
        occ[:, :, 0] = False
        if not occ.any():
            return []
        runs = {}
        for ix, iy in zip(*np.nonzero(occ.any(axis=2))):
            for z0, z1 in _runs(np.flatnonzero(occ[ix, iy])):
                runs.setdefault((int(iy), z0, z1), []).append(int(ix))
        strips = {}
        for (iy, z0, z1), xs in runs.items():
            for x0, x1 in _runs(xs):
                strips.setdefault((x0, x1, z0, z1), []).append(iy)
        boxes = []
        v = self.voxel_m
        for (x0, x1, z0, z1), ys in strips.items():
            for y0, y1 in _runs(ys):
                lo = self.origin + v * np.array([x0, y0, z0])
                hi = self.origin + v * np.array([x1, y1, z1])
                boxes.append(Box(center_m=(lo + hi) / 2, size_m=hi - lo))
        return boxes


def _runs(indices) -> list[tuple[int, int]]:
    """The runs of consecutive integers in ``indices`` as half-open ``(start, end)``, in order."""
    idx = np.unique(np.asarray(indices, dtype=np.int64))
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) != 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks] + 1, [idx[-1] + 1]])
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


# --------------------------------------------------------------------------- the known world
@dataclass(frozen=True)
class KnownWorld(World):
    """The world a planner knows (module doc): a :class:`World` whose obstacles are the
    occupied voxels (boxes) and the declared danger zones, and whose collision field is also
    never above the conservative distance to space not known free."""

    esdf_m: np.ndarray | None = field(default=None, repr=False, compare=False)
    voxel_origin: np.ndarray | None = field(default=None, repr=False, compare=False)
    voxel_m: float = 1.0
    balls_m: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def boxes_only(self) -> bool:
        return False

    def unknown_distance(self, points: np.ndarray) -> np.ndarray:
        """Lower bound [m] of the distance to the obstacles the UAV has not proven absent:
        the larger of two bounds, each valid on its own (the distance is 1-Lipschitz).

        * The voxels: D(c) ≥ esdf(c) − h at a voxel centre c (h = voxel_m·√3/2: a cube's
          points lie within h of its centre), so D(p) ≥ max over the 8 centres around p of
          esdf(c) − h − |p − c|.
        * The scans' balls: a scan at q whose nearest return is R (less 3σ of noise) proves
          the ball of radius R around q empty, so D(p) ≥ R − |p − q|."""
        p = as_points(points)
        best = np.full(len(p), -np.inf)
        if self.esdf_m is not None:
            shape = np.array(self.esdf_m.shape)
            f = (p - self.voxel_origin) / self.voxel_m - 0.5
            i0 = np.clip(np.floor(f).astype(np.int64), 0, np.maximum(shape - 2, 0))
            h = self.voxel_m * math.sqrt(3) / 2
            for corner in _CORNERS:
                idx = np.minimum(i0 + corner, shape - 1)
                c = self.voxel_origin + (idx + 0.5) * self.voxel_m
                e = self.esdf_m[idx[:, 0], idx[:, 1], idx[:, 2]]
                bound = e - h - np.sqrt(np.einsum("ij,ij->i", p - c, p - c))
                np.maximum(best, bound, out=best)
        else:
            best[:] = np.inf
        if self.balls_m is not None and len(self.balls_m):
            q, radius = self.balls_m[:, :3], self.balls_m[:, 3]
            d2 = (np.einsum("ij,ij->i", p, p)[:, None] - 2 * p @ q.T + np.einsum("ij,ij->i", q, q)[None, :])
            ball = radius[None, :] - np.sqrt(np.maximum(d2, 0.0))
            np.maximum(best, ball.max(axis=1), out=best)
        return best

    def obstacle_distance(self, points: np.ndarray, opaque_only: bool = False) -> np.ndarray:
        """Opaque only: the occupied boxes (what blocks the camera). Otherwise the collision
        side: the distance to space not known free (which holds the occupied voxels) and to
        the declared danger zones."""
        if opaque_only:
            return super().obstacle_distance(points, True)
        p = as_points(points)
        d = self.unknown_distance(p)
        for ob in self.obstacles:
            if not ob.opaque:
                d = np.minimum(d, ob.signed_distance(p))
        return d

    def optimistic(self) -> World:
        """The same obstacles as a plain :class:`World`, with unknown space free: what has
        been seen, for planning where to go (a route), never for checking a flight."""
        return World(self.bounds, self.obstacles, self.min_height_m, self.max_height_m, self.uav_radius_m)

    def with_obstacles(self, extra) -> "KnownWorld":
        return KnownWorld(self.bounds, self.obstacles + tuple(extra), self.min_height_m, self.max_height_m,
                          self.uav_radius_m, esdf_m=self.esdf_m, voxel_origin=self.voxel_origin,
                          voxel_m=self.voxel_m, balls_m=self.balls_m)


_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


class KnownMap:
    """One UAV's (or a team's shared) knowledge of the obstacles: the voxel map, the sensor
    and the declared part of the world, with :meth:`world` the :class:`KnownWorld` built
    from it (cached until the next scan).

    Args:
        world: the true world (only its bounds, band, radius and declared danger zones are read).
        sensor: the range sensor.
        voxel_m: the voxel edge [m].
        rng: the generator of the sensor's noise.
    """

    def __init__(self, world: World, sensor: RangeSensor, voxel_m: float, rng: np.random.Generator) -> None:
        b = world.bounds
        top = max(world.max_height_m + world.uav_radius_m + voxel_m, getattr(b, "z_max", 0.0) or 0.0)
        self.voxels = VoxelMap((b.x_min, b.x_max), (b.y_min, b.y_max), top, voxel_m)
        self.sensor = sensor
        self.rng = rng
        self.declared = tuple(ob for ob in world.obstacles if not ob.opaque)
        self._template = world
        self._world: KnownWorld | None = None
        self._world_version = -1
        self._balls: list[tuple[float, float, float, float]] = []
        self._mask: tuple[int, np.ndarray] | None = None
        self.scans = 0

    def scan_from(self, true_world: World, origin: np.ndarray) -> None:
        """Take one scan at ``origin`` in the true world and fuse it."""
        depth = self.sensor.scan(true_world, origin, self.rng)
        self.voxels.integrate(self.sensor, origin, depth)
        # the nearest return, less its noise and the ray spacing's arc at its range (the
        # nearest obstacle point may lie between rays)
        step = math.radians(self.sensor.resolution_deg)
        radius = float(depth.min()) * (1.0 - step) - _NOISE_SIGMAS * self.sensor.noise_std_m
        if radius > 0:
            o = np.asarray(origin, dtype=float).reshape(3)
            self._balls.append((o[0], o[1], o[2], radius))
        self.scans += 1

    def scan_along(self, true_world: World, duration_s: float, phase_s: float, flown=None,
                   at: np.ndarray | None = None) -> float:
        """The scans over ``duration_s`` [s] of the trajectory ``flown`` (held at its end
        after it ends) or of a hover at ``at``, every 1/``rate_hz`` s on the sensor's own
        schedule (``phase_s``: time since its last scan, as the camera's); returns the phase after."""
        times, phase = measurement_times(duration_s, self.sensor.rate_hz, phase_s)
        if len(times):
            if flown is None:
                poses = np.repeat(np.reshape(np.asarray(at, dtype=float), (1, 3)), len(times), axis=0)
            else:
                poses = np.atleast_2d(flown.position(np.minimum(times, flown.duration)))
            for p in poses:
                self.scan_from(true_world, p)
        return phase

    def world(self) -> KnownWorld:
        """The :class:`KnownWorld` of the map now (rebuilt after a scan)."""
        if self._world is None or self._world_version != self.voxels.version:
            w = self._template
            esdf, balls = self.voxels.esdf(), np.array(self._balls, dtype=float).reshape(-1, 4)
            origin = self.voxels.origin.copy()
            for a in (esdf, balls, origin):  # planners share this world with the env: read only
                a.setflags(write=False)
            self._world = KnownWorld(w.bounds, tuple(self.voxels.occupied_boxes()) + self.declared, w.min_height_m,
                                     w.max_height_m, w.uav_radius_m, esdf_m=esdf, voxel_origin=origin,
                                     voxel_m=self.voxels.voxel_m, balls_m=balls)
            self._world_version = self.voxels.version
        return self._world

    def obstacle_mask(self, cell_centers_xy: np.ndarray) -> np.ndarray:
        """(n,) read-only: cells whose voxel of the first layer above the ground is known
        occupied (the known buildings' footprints as the sensor has seen them); cached until
        the next scan (the cells are the episode's grid's)."""
        if self._mask is None or self._mask[0] != self.voxels.version:
            mask = self.slice_image(cell_centers_xy, 1.5 * self.voxels.voxel_m) == 255
            mask.setflags(write=False)
            self._mask = (self.voxels.version, mask)
        return self._mask[1]

    def planning_models(self, grid) -> tuple[KnownWorld, np.ndarray]:
        """What a planner is handed: the known world and the known obstacle mask of ``grid``."""
        return self.world(), self.obstacle_mask(grid.centers)

    def channel_image(self, grid, z: float) -> np.ndarray:
        """The observation image's third channel, (ny, nx) uint8: :meth:`slice_image` at
        height ``z`` [m] over ``grid``."""
        return grid.to_image(self.slice_image(grid.centers, z))

    def slice_image(self, cell_centers_xy: np.ndarray, z: float) -> np.ndarray:
        """(n,) uint8 code of the voxel at height ``z`` above each cell: 0 free, 128 unknown,
        255 occupied (the learned policies' view of the known map)."""
        c = np.asarray(cell_centers_xy, dtype=float)
        idx = self.voxels.index_of(np.concatenate([c, np.full((len(c), 1), float(z))], axis=1))
        lo = self.voxels.logodds[idx[:, 0], idx[:, 1], idx[:, 2]]
        return np.where(lo < FREE_BELOW, 0, np.where(lo > OCCUPIED_ABOVE, 255, 128)).astype(np.uint8)
