"""Geometric primitives of the world, as frozen types with exact signed distances.

Obstacles are approximated by the closest simple volume (thesis 3.3.1): buildings are
axis-aligned boxes, trees are spheres, danger zones are vertical cylinders standing on the
ground. Every primitive gives the exact Euclidean signed distance of a batch of points:
positive outside, zero on the surface, negative inside (the ESDF of 3.3.2, computed in
closed form instead of on a voxel grid).

``opaque`` says whether the primitive blocks the camera's view. A danger zone is solid for
flight but transparent for sight, so cylinders default to ``opaque=False``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ipp_gym.configio import PositiveFloat, PositiveVec3, check

__all__ = ["Bounds", "Box", "Sphere", "Cylinder", "Obstacle", "as_points"]


def as_points(points: np.ndarray) -> np.ndarray:
    """Return ``points`` as a float array of shape (N, 3)."""
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {np.shape(points)}")
    return p


def _vec(values, n: int, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} components, got {np.shape(values)}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return _readonly(arr)


def _readonly(arr: np.ndarray) -> np.ndarray:
    """``arr`` as a read-only copy: an obstacle is a value, and what a planner receives of
    the world (``PlanningContext.world``) must not change the env's when written to."""
    out = np.array(arr, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def range_problem(value: tuple[float, float]) -> str | None:
    """Why ``[min, max]`` is not an interval with min < max, or None (the one place the
    rule is written: field extents, bounds, target regions)."""
    if value[0] < value[1]:
        return None
    return f"must be [min, max] with min < max (got ({value[0]:.6g}, {value[1]:.6g}))"


@dataclass(frozen=True)
class Bounds:
    """The flyable field: x and y limits of the ground plane and the world's height.

    Attributes:
        x_min, x_max, y_min, y_max: field limits [m].
        z_max: top of the world [m]; the ground is at z = 0.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    z_max: float

    def __post_init__(self) -> None:
        for what, lo, hi in (("x", self.x_min, self.x_max), ("y", self.y_min, self.y_max)):
            problem = range_problem((lo, hi))
            if problem:
                raise ValueError(f"Bounds {what}: {problem}")
        check(self.z_max, PositiveFloat, "Bounds.z_max")

    @property
    def center_xy(self) -> np.ndarray:
        return np.array([(self.x_min + self.x_max) / 2, (self.y_min + self.y_max) / 2])

    @property
    def half_xy(self) -> np.ndarray:
        return np.array([(self.x_max - self.x_min) / 2, (self.y_max - self.y_min) / 2])

    def wall_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the four boundary walls: positive inside the field."""
        p = as_points(points)
        (cx, cy), (hx, hy) = self._wall_frame_floats
        # per coordinate column (long inner loops): |p − c| − h, numpy.linalg.norm of its
        # positive part (two squares summed), plus the non-positive part of the larger
        q0 = np.abs(p[:, 0] - cx) - hx
        q1 = np.abs(p[:, 1] - cy) - hy
        o0 = np.maximum(q0, 0.0)
        o1 = np.maximum(q1, 0.0)
        outside = np.sqrt(o0 * o0 + o1 * o1)
        inside = np.minimum(np.maximum(q0, q1), 0.0)
        return -(outside + inside)

    def wall_distance_at(self, x: float, y: float) -> float:
        """:meth:`wall_distance` of one point, in Python floats (the same operations)."""
        (cx, cy), (hx, hy) = self._wall_frame_floats
        q0, q1 = abs(x - cx) - hx, abs(y - cy) - hy
        o0 = q0 if q0 > 0.0 else 0.0
        o1 = q1 if q1 > 0.0 else 0.0
        top = q0 if q0 > q1 else q1
        return -(math.sqrt(o0 * o0 + o1 * o1) + (top if top < 0.0 else 0.0))

    @cached_property
    def _wall_frame_floats(self) -> tuple[list, list]:
        """``(center_xy, half_xy)`` as Python floats, once (the collision field reads them
        every check)."""
        return self.center_xy.tolist(), self.half_xy.tolist()

    def contains_xy(self, xy: np.ndarray, tol: float = 0.0) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        return (
            (xy[:, 0] >= self.x_min - tol)
            & (xy[:, 0] <= self.x_max + tol)
            & (xy[:, 1] >= self.y_min - tol)
            & (xy[:, 1] <= self.y_max + tol)
        )


@dataclass(frozen=True)
class Box:
    """An axis-aligned box (a building).

    Attributes:
        center_m: (x, y, z) of the box centre [m].
        size_m: full edge lengths (sx, sy, sz) [m], all > 0.
        opaque: whether it blocks the view.
    """

    center_m: np.ndarray
    size_m: np.ndarray
    opaque: bool = True
    kind: str = field(default="box", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _vec(self.center_m, 3, "Box.center_m"))
        object.__setattr__(self, "size_m", _vec(self.size_m, 3, "Box.size_m"))
        check(tuple(float(v) for v in self.size_m), PositiveVec3, "Box.size_m")

    @property
    def lower(self) -> np.ndarray:
        return self.center_m - self.size_m / 2

    @property
    def upper(self) -> np.ndarray:
        return self.center_m + self.size_m / 2

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        q = np.abs(p - self.center_m) - self.size_m / 2
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)

    def xy_extent(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lower[:2], self.upper[:2]

    def z_extent(self) -> tuple[float, float]:
        return float(self.lower[2]), float(self.upper[2])

    def __eq__(self, other: object) -> bool:
        return _eq(self, other)

    def __hash__(self) -> int:
        return _hash(self)


@dataclass(frozen=True)
class Sphere:
    """A sphere (a tree's crown).

    Attributes:
        center_m: (x, y, z) [m].
        radius_m: [m], > 0.
        opaque: whether it blocks the view.
    """

    center_m: np.ndarray
    radius_m: float
    opaque: bool = True
    kind: str = field(default="sphere", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _vec(self.center_m, 3, "Sphere.center_m"))
        check(float(self.radius_m), PositiveFloat, "Sphere.radius_m")
        object.__setattr__(self, "radius_m", float(self.radius_m))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        return np.linalg.norm(p - self.center_m, axis=1) - self.radius_m

    def xy_extent(self) -> tuple[np.ndarray, np.ndarray]:
        return self.center_m[:2] - self.radius_m, self.center_m[:2] + self.radius_m

    def z_extent(self) -> tuple[float, float]:
        return float(self.center_m[2] - self.radius_m), float(self.center_m[2] + self.radius_m)

    def __eq__(self, other: object) -> bool:
        return _eq(self, other)

    def __hash__(self) -> int:
        return _hash(self)


@dataclass(frozen=True)
class Cylinder:
    """A vertical capped cylinder (a danger zone, or a round tower if opaque).

    Attributes:
        center_m: (x, y) of the axis [m].
        radius_m: [m], > 0.
        z_min, z_max: bottom and top [m], z_min < z_max.
        opaque: whether it blocks the view; a danger zone does not (default False).
    """

    center_m: np.ndarray
    radius_m: float
    z_min: float
    z_max: float
    opaque: bool = False
    kind: str = field(default="cylinder", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _vec(self.center_m, 2, "Cylinder.center_m"))
        check(float(self.radius_m), PositiveFloat, "Cylinder.radius_m")
        if not float(self.z_min) < float(self.z_max):
            raise ValueError(f"Cylinder needs z_min < z_max, got {self.z_min}, {self.z_max}")
        object.__setattr__(self, "radius_m", float(self.radius_m))
        object.__setattr__(self, "z_min", float(self.z_min))
        object.__setattr__(self, "z_max", float(self.z_max))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        p = as_points(points)
        radial = np.linalg.norm(p[:, :2] - self.center_m, axis=1) - self.radius_m
        zc = (self.z_min + self.z_max) / 2
        vertical = np.abs(p[:, 2] - zc) - (self.z_max - self.z_min) / 2
        d = np.stack([radial, vertical], axis=1)
        return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)

    def xy_extent(self) -> tuple[np.ndarray, np.ndarray]:
        return self.center_m - self.radius_m, self.center_m + self.radius_m

    def z_extent(self) -> tuple[float, float]:
        return self.z_min, self.z_max

    def __eq__(self, other: object) -> bool:
        return _eq(self, other)

    def __hash__(self) -> int:
        return _hash(self)


Obstacle = Box | Sphere | Cylinder


def _key(obj) -> tuple:
    out = []
    for name in obj.__dataclass_fields__:
        v = getattr(obj, name)
        out.append(tuple(np.asarray(v).ravel().tolist()) if isinstance(v, np.ndarray) else v)
    return tuple(out)


def _eq(a, b) -> bool:
    return type(a) is type(b) and _key(a) == _key(b)


def _hash(obj) -> int:
    return hash((type(obj).__name__, _key(obj)))
