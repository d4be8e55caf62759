"""The scenario schema: validated, frozen configuration models of one search problem.

A *scenario* is one search problem from the thesis: the field (grid), the flight limits,
the obstacles, the people (targets) or a ground-truth file, the sensor, the belief map, the
planning objective and the metric thresholds. Every section has defaults equal to the
thesis's chapter-6 values, so a scenario file only states what differs.

The machinery every config kind shares (strict models, YAML loading, error strings with
dotted field paths such as ``flight.budget_s: must be > 0 (got -5)``, names or paths,
overrides) is :mod:`ipp_gym.configio`; its public names are re-exported here for
convenience. :func:`load_scenario` and :func:`with_overrides` raise :class:`ConfigError`.

Conventions: lengths in metres (``_m``), times in seconds (``_s``), speeds ``_mps``,
accelerations ``_mps2``, angles ``_deg``, frequencies ``_hz``. The ground is z = 0. The
field is the axis-aligned rectangle ``field.x_m`` × ``field.y_m``; a ground-truth grid has
shape ``(ny, nx)`` with row j at y and column i at x, both counted from the field minimum.
"""

from __future__ import annotations

import os
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import AfterValidator, Field, PlainValidator, SerializeAsAny, ValidationInfo, field_validator, model_serializer, model_validator

from ipp_gym import geometry, objectives, sensors
from ipp_gym.maps import MAP_TYPES
from ipp_gym import maps_local as _maps_local  # noqa: F401  (registers the map type local_gp)
from ipp_gym.registry import Registry
from ipp_gym.world import band_problem
from ipp_gym.sim import camera as sim_camera
from ipp_gym.sim.camera import DETECTOR_DEFAULTS, detector_measurement_problem  # no pybullet at import
from ipp_gym.configio import (  # noqa: F401  (re-exported: the public config API in one place)
    CONFIG_KIND_GROUP,
    CONFIG_KINDS,
    FOLDER_KINDS,
    KIND_FOLDERS,
    ConfigError,
    StrictModel,
    config_kinds,
    configs_root,
    deep_merge,
    dump_yaml,
    expand_dotted,
    find_config,
    fmt,
    format_validation_error,
    list_configs,
    load_config,
    load_named,
    raise_errors,
    register_config_kind,
    resolve_config_name,
    validate_file,
    with_overrides,
)

__all__ = [
    "TargetMotion",
    "CONFIG_KINDS",
    "CONFIG_KIND_GROUP",
    "StrictModel",
    "config_kinds",
    "deep_merge",
    "expand_dotted",
    "find_config",
    "list_configs",
    "load_named",
    "raise_errors",
    "register_config_kind",
    "resolve_config_name",
    "BoxObstacle",
    "OBSTACLE_TYPES",
    "ObstacleConfig",
    "register_obstacle",
    "CameraConfig",
    "ClassifierModel",
    "ConfigError",
    "CylinderObstacle",
    "DetectorConfig",
    "FieldConfig",
    "FlightConfig",
    "GPParams",
    "HeightWeight",
    "MapConfig",
    "MetricsConfig",
    "NoiseModel",
    "OGParams",
    "ObjectiveConfig",
    "Obstacle",
    "RandomDangerZones",
    "RandomObstacles",
    "RandomStart",
    "RandomTargets",
    "ScenarioConfig",
    "SensorConfig",
    "SphereObstacle",
    "Target",
    "configs_root",
    "dump_yaml",
    "list_scenarios",
    "load_config",
    "load_scenario",
    "validate_file",
    "with_overrides",
]

#: Tolerance on "the extent is a whole multiple of the resolution", in cells.
GRID_TOLERANCE = 1e-6
#: Geometric slack for "inside the field" and "below the ceiling" checks, in metres.
_EPS_M = 1e-9
#: Number of heights on which the classifier's forward-model rule is checked.
_N_CHECK_HEIGHTS = 2001


Range2 = tuple[float, float]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
from ipp_gym.configio import FovAngle, NonNegativeFloat, PositiveFloat, PositiveVec2, PositiveVec3, Probability  # noqa: E402
from ipp_gym.configio import path_exists as _path_exists  # noqa: E402


def _check_range(value: Range2, what: str) -> Range2:
    problem = geometry.range_problem(value)
    if problem:
        raise ValueError(f"{what} {problem}")
    return value


def _drop_unset(out, *keys: str):
    """A dump (``model_serializer`` wrap mode) without ``keys`` whose value is None: fields
    added after results were fingerprinted from these dumps stay out while unset, so older
    configs keep their trials' resume fingerprints."""
    if isinstance(out, dict):
        for key in keys:
            if key in out and out[key] is None:
                del out[key]
    return out


# --------------------------------------------------------------------------- field


class FieldConfig(StrictModel):
    """The ground field: an axis-aligned rectangle cut into square cells (thesis 3.2)."""

    x_m: Range2 = Field((-15.0, 15.0), description="[min, max] of the field in x")
    y_m: Range2 = Field((-15.0, 15.0), description="[min, max] of the field in y")
    resolution_m: float = Field(
        0.75, gt=0, description="cell edge; each extent must be a whole multiple of it"
    )

    @field_validator("x_m", "y_m")
    @classmethod
    def _ordered(cls, v: Range2) -> Range2:
        return _check_range(v, "range")

    @model_validator(mode="after")
    def _whole_cells(self) -> FieldConfig:
        errors = []
        for name, (lo, hi) in (("x_m", self.x_m), ("y_m", self.y_m)):
            cells = (hi - lo) / self.resolution_m
            if abs(cells - round(cells)) > GRID_TOLERANCE or round(cells) < 1:
                errors.append((
                    (name,),
                    f"extent {fmt(hi - lo)} m is not a whole multiple of resolution_m "
                    f"{fmt(self.resolution_m)} ({cells:.6g} cells)",
                    [lo, hi],
                ))
        raise_errors(errors)
        return self

    @property
    def nx(self) -> int:
        """Number of cells along x."""
        return int(round((self.x_m[1] - self.x_m[0]) / self.resolution_m))

    @property
    def ny(self) -> int:
        """Number of cells along y."""
        return int(round((self.y_m[1] - self.y_m[0]) / self.resolution_m))

    def contains_xy(self, x: float, y: float, tol: float = _EPS_M) -> bool:
        return (self.x_m[0] - tol <= x <= self.x_m[1] + tol
                and self.y_m[0] - tol <= y <= self.y_m[1] + tol)


# --------------------------------------------------------------------------- flight


class FlightConfig(StrictModel):
    """Flight limits, start and budget (thesis ch. 6 "flight parameters")."""

    min_height_m: NonNegativeFloat = Field(2.0, description="lowest flight height")
    max_height_m: float = Field(26.0, gt=0, description="highest flight height")
    ceiling_m: float | None = Field(
        None, gt=0,
        description="world height for obstacles (default: max_height_m); obstacles may "
                    "not exceed it",
    )
    uav_radius_m: PositiveFloat = Field(0.5, description="radius of the sphere enclosing the UAV")
    start_m: Vec3 = Field((-10.0, 0.0, 13.0), description="start position (x, y, z)")
    speed_mps: float = Field(5.0, gt=0, le=50, description="reference speed of the trajectory (at most 50 m/s: "
                                                        "a multirotor's top speed is about 20)")
    accel_mps2: float = Field(3.0, gt=0, le=50, description="reference acceleration (at most 50 m/s², ~5 g)")
    control_points: int = Field(
        3, ge=2, description="control poses per plan: the current pose plus N-1 new ones"
    )
    budget_s: float = Field(150.0, gt=0, le=86_400, description="flight-time budget (at most a day: a battery "
                                                                "lasts under an hour, and an episode runs for as "
                                                                "long as its budget)")

    @model_validator(mode="after")
    def _heights(self) -> FlightConfig:
        errors = []
        band = band_problem(self.min_height_m, self.max_height_m)
        if band:
            errors.append((("min_height_m",), band, self.min_height_m))
        elif not self.min_height_m - _EPS_M <= self.start_m[2] <= self.max_height_m + _EPS_M:
            errors.append((
                ("start_m",),
                f"start height {fmt(self.start_m[2])} m is outside the flight band "
                f"[{fmt(self.min_height_m)}, {fmt(self.max_height_m)}] m",
                list(self.start_m),
            ))
        if self.ceiling_m is not None and self.ceiling_m < self.max_height_m:
            errors.append((
                ("ceiling_m",),
                f"must be >= max_height_m ({fmt(self.max_height_m)}) "
                f"(got {fmt(self.ceiling_m)})",
                self.ceiling_m,
            ))
        raise_errors(errors)
        return self

    @property
    def world_height_m(self) -> float:
        """The top of the world: ``ceiling_m`` or, if unset, ``max_height_m``."""
        return self.max_height_m if self.ceiling_m is None else self.ceiling_m


# --------------------------------------------------------------------------- obstacles


class ObstacleConfig(StrictModel):
    """Base of an obstacle primitive's config: ``type`` (its name in :data:`OBSTACLE_TYPES`)
    and its own fields (``opaque`` among them). A primitive implements :meth:`to_geometry` (an object with
    ``signed_distance(points)`` and ``opaque``, see :mod:`ipp_gym.geometry`) and its extents
    for the scenario's cross-checks, and registers with :func:`register_obstacle`."""

    type: str

    def to_geometry(self):  # pragma: no cover - every primitive implements it
        raise NotImplementedError

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:  # pragma: no cover
        raise NotImplementedError

    def z_extent_m(self) -> tuple[float, float]:  # pragma: no cover
        raise NotImplementedError


#: obstacle primitives by the ``type`` a scenario's ``obstacles`` entry gives
OBSTACLE_TYPES: Registry[type[ObstacleConfig]] = Registry("obstacle type")


def register_obstacle(cls: type[ObstacleConfig]) -> type[ObstacleConfig]:
    """Register an obstacle primitive under its ``type`` literal (usable as a decorator)."""
    tags = typing.get_args(cls.model_fields["type"].annotation)
    if len(tags) != 1 or not isinstance(tags[0], str):
        raise TypeError(f"{cls.__name__}.type must be a Literal of one name, e.g. type: Literal['cone']")
    return OBSTACLE_TYPES.register(tags[0], cls)


@register_obstacle
class BoxObstacle(ObstacleConfig):
    """An axis-aligned box: a building (thesis 3.3.1)."""

    type: Literal["box"]
    center_m: Vec3 = Field(description="centre (x, y, z); a building on the ground has z = size/2")
    size_m: PositiveVec3 = Field(description="full edge lengths (sx, sy, sz)")
    opaque: bool = Field(True, description="blocks the camera's view")

    def to_geometry(self) -> geometry.Box:
        return geometry.Box(center_m=np.array(self.center_m), size_m=np.array(self.size_m),
                            opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        (cx, cy, _), (sx, sy, _) = self.center_m, self.size_m
        return (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)

    def z_extent_m(self) -> tuple[float, float]:
        return self.center_m[2] - self.size_m[2] / 2, self.center_m[2] + self.size_m[2] / 2


@register_obstacle
class SphereObstacle(ObstacleConfig):
    """A sphere: a tree's crown (thesis 3.3.1)."""

    type: Literal["sphere"]
    center_m: Vec3 = Field(description="centre (x, y, z)")
    radius_m: PositiveFloat
    opaque: bool = Field(True, description="blocks the camera's view")

    def to_geometry(self) -> geometry.Sphere:
        return geometry.Sphere(center_m=np.array(self.center_m), radius_m=self.radius_m,
                               opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        cx, cy, _ = self.center_m
        r = self.radius_m
        return (cx - r, cy - r), (cx + r, cy + r)

    def z_extent_m(self) -> tuple[float, float]:
        return self.center_m[2] - self.radius_m, self.center_m[2] + self.radius_m


@register_obstacle
class CylinderObstacle(ObstacleConfig):
    """A vertical cylinder standing on the ground.

    By default a danger zone of critical radius (thesis 3.3.1): solid for flight,
    transparent for sight (``opaque: false``). Set ``opaque: true`` for a solid round
    structure such as a reactor.
    """

    type: Literal["cylinder"]
    center_m: Vec2 = Field(description="axis position (x, y)")
    radius_m: PositiveFloat
    height_m: PositiveFloat = Field(description="top of the cylinder; the bottom is the ground")
    opaque: bool = Field(False, description="blocks the camera's view (a danger zone does not)")

    def to_geometry(self) -> geometry.Cylinder:
        return geometry.Cylinder(center_m=np.array(self.center_m), radius_m=self.radius_m,
                                 z_min=0.0, z_max=self.height_m, opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        cx, cy = self.center_m
        r = self.radius_m
        return (cx - r, cy - r), (cx + r, cy + r)

    def z_extent_m(self) -> tuple[float, float]:
        return 0.0, self.height_m


def _validate_obstacle(value: Any) -> ObstacleConfig:
    """An ``obstacles`` entry as the registered primitive its ``type`` names."""
    if isinstance(value, ObstacleConfig):
        return value
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a mapping with a 'type' key ({', '.join(OBSTACLE_TYPES.names())})")
    tag = value.get("type")
    if tag is None:
        raise ValueError(f"missing type key ({', '.join(OBSTACLE_TYPES.names())})")
    if tag not in OBSTACLE_TYPES:
        raise ValueError(f"unknown obstacle type {tag!r}; registered: {', '.join(OBSTACLE_TYPES.names())}")
    return OBSTACLE_TYPES.get(tag).model_validate(value)


#: an ``obstacles`` entry: any registered primitive, dumped with all its fields
Obstacle = Annotated[SerializeAsAny[ObstacleConfig], PlainValidator(_validate_obstacle)]


class RandomObstacles(StrictModel):
    """Boxes on the ground at random positions drawn from the episode seed (thesis 6.3)."""

    count: int = Field(ge=0, description="number of boxes")
    footprint_m: PositiveVec2 = Field((4.0, 4.0), description="(sx, sy) of each box")
    height_m: PositiveFloat = Field(13.0, description="height of each box; <= the ceiling")
    opaque: bool = True


class RandomDangerZones(StrictModel):
    """Danger zones at random positions drawn from the episode seed (issue 27's safety worlds).

    Thesis 3.3.1: "the danger zone is defined by a central location and a critical radius.
    The region is assumed to be a high cylindrical obstacle during the path planning, while
    the region is treated as transparent while mapping" — so each zone is a transparent
    cylinder standing on the ground, solid for flight, as ``obstacles: [{type: cylinder}]``.
    Drawing them at random is a reconstruction: the thesis's only danger zone is Fig. 3.4's
    fixed reactor. The radius is drawn uniformly in [radius_m, max_radius_m], then the axis
    where the whole disc lies in the field.
    """

    count: int = Field(ge=0, le=1000, description="number of zones (at most 1,000: each is a term of every "
                                                  "distance query)")
    radius_m: PositiveFloat = Field(3.0, description="critical radius, or the smallest drawn")
    max_radius_m: PositiveFloat | None = Field(None, description="largest radius drawn, or null (all radius_m)")
    height_m: PositiveFloat | None = Field(None, description="top of each zone; null: the ceiling (a 'high "
                                                             "cylindrical obstacle' no flight passes over)")

    @model_validator(mode="after")
    def _radii(self) -> "RandomDangerZones":
        if self.max_radius_m is not None and self.max_radius_m < self.radius_m:
            raise_errors([(("max_radius_m",), f"must be >= radius_m ({fmt(self.radius_m)}) "
                                              f"(got {fmt(self.max_radius_m)})", self.max_radius_m)])
        return self

    @property
    def radius_range_m(self) -> tuple[float, float]:
        return (self.radius_m, self.max_radius_m if self.max_radius_m is not None else self.radius_m)


class RandomStart(StrictModel):
    """The UAV's start drawn per seed instead of ``flight.start_m`` (issue 27's safety worlds;
    a reconstruction: the thesis starts every flight at one point). x and y are uniform over
    the field, z uniform over ``height_m`` (default: the flight band); a draw is kept when the
    UAV there is ``clearance_m`` beyond its radius from every obstacle, danger zones, the
    ground and the walls (so it may start above a building it can overfly). Drawn after the
    obstacles and before the targets."""

    clearance_m: NonNegativeFloat = Field(0.5, le=100, description="margin beyond uav_radius_m [m]")
    height_m: Range2 | None = Field(None, description="[min, max] start height [m]; null: the flight band")


# --------------------------------------------------------------------------- targets


class Target(StrictModel):
    """A person: an axis-aligned rectangle on the ground, value 1 in the ground truth."""

    center_m: Vec2 = Field(description="centre (x, y)")
    size_m: PositiveVec2 = Field((1.5, 1.5), description="(sx, sy)")

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        (cx, cy), (sx, sy) = self.center_m, self.size_m
        return (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)


class RandomTargets(StrictModel):
    """Targets at random positions drawn from the episode seed.

    Each target is a rectangle of ``size_m``; if ``max_size_m`` is given, each side is
    drawn uniformly in [size_m, max_size_m] instead (targets "of various sizes").
    The whole rectangle lies in the region (default: the whole field); with ``half:
    random`` in one half of it drawn per seed (people clustered on one side, as in Fig.
    5.10, but which side and where drawn afresh).
    """

    count: int = Field(ge=0)
    size_m: PositiveVec2 = Field((1.5, 1.5), description="(sx, sy), or the minimum sides")
    max_size_m: PositiveVec2 | None = Field(None, description="maximum sides, or null")
    region_x_m: Range2 | None = Field(None, description="[min, max] in x (default: the field)")
    region_y_m: Range2 | None = Field(None, description="[min, max] in y (default: the field)")
    half: Literal["random"] | None = Field(
        None, description="'random': each seed first draws one half of the region (x < mid, x > mid, "
                          "y < mid or y > mid, equally likely) and places every target there")

    @field_validator("region_x_m", "region_y_m")
    @classmethod
    def _ordered(cls, v: Range2 | None) -> Range2 | None:
        return None if v is None else _check_range(v, "region")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # ``half`` came after results were fingerprinted from these dumps: left out while
        # unset, so a scenario without it keeps its trials' resume fingerprints
        return _drop_unset(handler(self), "half")

    @model_validator(mode="after")
    def _sizes(self) -> RandomTargets:
        if self.max_size_m is not None and any(
            hi < lo for lo, hi in zip(self.size_m, self.max_size_m)
        ):
            raise_errors([(("max_size_m",),
                     f"must be >= size_m {fmt(self.size_m)} in each side "
                     f"(got {fmt(self.max_size_m)})", list(self.max_size_m))])
        return self


class TargetMotion(StrictModel):
    """People who move (issue 30; the thesis's future work, "search for spatio-temporal
    phenomena", thesis.txt l. 2109-2111). Neither the thesis nor the released code moves a
    target, so the model is a reconstruction: a correlated random walk, each person walking
    at ``speed_mps`` with a heading that diffuses by ``turn_std_deg`` per square-root second,
    stepped every ``step_s`` on the env's clock. A step that would take a person out of the
    field or onto more cells under buildings than they stand on now is refused: the person
    stays and draws a new heading uniformly (they turn away). The walks are drawn from the
    episode seed after every other draw, so a scenario without ``target_motion`` draws as
    before. ipp_gym.motion has the rule; docs/architecture.md, "People who move", the maths."""

    model: Literal["random_walk"] = Field("random_walk", description="random_walk: constant speed, diffusing heading")
    speed_mps: NonNegativeFloat = Field(0.5, le=10.0, description="walking speed [m/s] (at most 10: a sprint)")
    turn_std_deg: NonNegativeFloat = Field(
        30.0, le=360.0, description="standard deviation of the heading's change over one second [deg] "
                                    "(a Brownian heading: sqrt(step_s) times this per step)")
    step_s: float = Field(0.5, ge=0.1, le=10.0, description="the walk's time step [s], 0.1 to 10 (the truth is "
                                                             "constant within a step; a day's budget is at most "
                                                             "864,000 steps)")


class RangeSensorConfig(StrictModel):
    """The range sensor that maps obstacles in flight (issue 30; ``ipp_gym.perception.RangeSensor``).
    The thesis has none (its future work: "fuse the sensor data from a distance sensor",
    thesis.txt l. 2109-2110), so every value is a reconstruction: a full-sphere depth sensor
    with a commodity lidar's range, 2° rays (0.52 m apart at 15 m) and ±3 cm accuracy."""

    range_m: float = Field(15.0, gt=0, le=100.0, description="longest return [m] (at most 100)")
    resolution_deg: float = Field(2.0, ge=0.5, le=30.0, description="angle between rays [deg], 0.5 to 30; must "
                                                                  "divide 180")
    rate_hz: float = Field(1.0, ge=0.05, le=20.0, description="scans per second on the env's clock, 0.05 to 20")
    noise_std_m: NonNegativeFloat = Field(0.03, le=1.0, description="range noise [m], Gaussian truncated at 3 sigma")

    @field_validator("resolution_deg", mode="after")
    @classmethod
    def _divides(cls, v: float) -> float:
        n = 180.0 / v
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"must divide 180 (got {v:g}: 180/{v:g} = {n:.4g} rays a half turn)")
        return v


class PerceptionConfig(StrictModel):
    """Obstacles found in flight (issue 30): the UAV knows only the field's bounds and the
    declared danger zones (transparent cylinders, thesis 3.3.1) at take-off; a range sensor
    fills a log-odds voxel map online, and planners plan on the signed distance to space not
    known free (unknown space counts as occupied). The env's physics keeps the true world.
    ipp_gym.perception has the model; docs/architecture.md, "Obstacles found in flight"."""

    known: Literal["bounds"] = Field("bounds", description="what the UAV knows at take-off: bounds (the field, the "
                                                           "flight band and the danger zones)")
    voxel_m: float = Field(0.5, ge=0.1, le=2.0, description="voxel edge [m], 0.1 to 2 (the planner's margin from "
                                                            "space not known free grows with it: voxel_m * sqrt(3))")
    range_sensor: RangeSensorConfig = RangeSensorConfig()


# --------------------------------------------------------------------------- sensor


#: The sensor models are the runtime models themselves (one name per parameter, each
#: rule written once): ``sensor.noise`` is a :class:`ipp_gym.sensors.GaussianNoise`,
#: ``sensor.classifier`` an :class:`ipp_gym.sensors.InverseSensorModel`.
NoiseModel = sensors.GaussianNoise
ClassifierModel = sensors.InverseSensorModel


Hue = Annotated[int, Field(ge=0, le=179)]
Byte = Annotated[int, Field(ge=0, le=255)]
#: An OpenCV HSV colour: hue 0-179, saturation and value 0-255.
HSV = tuple[Hue, Byte, Byte]


class DetectorConfig(StrictModel):
    """The camera's OpenCV detector (``sensor.type: camera``; ``ipp_gym.sim.camera.Detector``)."""

    type: sim_camera.DetectorType | None = Field(
        None,
        description="green: HSV threshold, reading = fraction of green pixels per cell "
                    "(continuous, needs sensor.measurement gaussian); people: marker colour "
                    "threshold + morphological opening, reading 1 when min_fraction of the "
                    "cell's pixels detect (binary, needs detections); null: from sensor.measurement",
    )
    hsv_lower: HSV | None = Field(None, description="inclusive lower HSV bound; null: the type's default")
    hsv_upper: HSV | None = Field(None, description="inclusive upper HSV bound; null: the type's default")
    opening_px: sim_camera.OpeningPx | None = Field(
        None, description="opening kernel size in pixels (0: none); null: the type's default")
    min_fraction: sim_camera.MinFraction = Field(0.3, description="people: share of a cell's pixels that must detect")


class CameraConfig(StrictModel):
    """The rendering camera of ``sensor.type: camera`` (pybullet + OpenCV, the ``sim`` extra)."""

    resolution_px: sim_camera.ResolutionPx = Field((240, 320), description="image (columns along x, rows along y)")
    texels_per_cell: sim_camera.TexelsPerCell = Field(16, description="ground-texture texels along a cell edge")
    image_noise_std: sim_camera.ImageNoiseStd = Field(
        0.0, description="Gaussian noise on the RGB values (0-255) before detection")
    visibility: sim_camera.Visibility = Field(
        "distance_field", description="line of sight of the predicted shots: the World's distance field "
                                      "or pybullet ray tests")
    detector: DetectorConfig = DetectorConfig()


class SensorConfig(StrictModel):
    """Camera footprint and measurement model (thesis 3.4, 4.1).

    ``type: simulated`` draws readings from the models (``ipp_gym.sensors.Sensor``);
    ``type: camera`` renders the scene and detects targets in the image
    (``ipp_gym.sim.camera.CameraSensor``, settings in ``camera``), updating a cell only when
    ``pixel_consensus`` of its pixels are on the visible ground.
    """

    type: Annotated[str, AfterValidator(sensors.SENSOR_TYPES.check)] = Field(
        "objects", description="a registered sensor type (ipp_gym.sensors.SENSOR_TYPES): objects: the object-level "
                               "detector (sensor.objects; the default with measurement detections); per_cell: every "
                               "cell drawn on its own from the models (the default with measurement gaussian; "
                               "'simulated' is its former name); camera: rendered images")
    fov_deg: tuple[FovAngle, FovAngle] = Field((45.0, 60.0), description="full FoV angles")
    frequency_hz: PositiveFloat = Field(0.15, description="measurement frequency")
    measurement: sensors.MeasurementKind = Field(
        "detections",
        description="detections: binary readings (classifier draws, or the camera's people "
                    "detector); gaussian: continuous readings (truth + N(0, sigma^2(h)), or the "
                    "camera's green fraction)",
    )
    noise: sensors.GaussianNoise = Field(sensors.GaussianNoise(), description="sigma^2(h) (3.9) the GP map fuses "
                                         "readings with (the map's side)")
    classifier: sensors.InverseSensorModel = Field(
        sensors.InverseSensorModel(), description="the inverse model (3.13-3.14) the OG map fuses detections with "
                                                  "(the map's side); chapter 6's values by default")
    detection_model: sensors.InverseSensorModel | None = Field(
        sensors.InverseSensorModel(**sensors.YOLO_FIT),
        description="the model the simulated detections are drawn from (the truth side; type simulated, "
                    "measurement detections): by default the chapter-3 fit of YOLO (Fig. 3.14: p_max 0.95, "
                    "p_min 0.1, h_opt_m 10, sigma_m 10, h_sat_m 20); null = the same as classifier")
    objects: sensors.ObjectDetector = Field(
        sensors.ObjectDetector(), description="the object-level detector of type objects (the truth side): recall "
                                              "from the chapter-3 F1 fit, person-sized false boxes, blind from h_sat")
    miss_reading: sensors.MissReading = Field(
        sensors.RELEASED_MISS_READING,
        description="the reading of a cell without a detection: 12/255 as the released code's GP runs read it "
                    "(tmplanner_continuous grid_map.cpp, updateMapFromImage); 0 = binary readings")
    pixel_consensus: sim_camera.PixelConsensus = Field(1, description="ground pixels a cell needs to be updated (camera, 4.1)")
    camera: CameraConfig = CameraConfig()

    @property
    def saturation_height(self) -> float | None:
        """The height from which the simulated detector sees nothing [m]: ``objects.h_sat_m``
        for the object-level detector, the drawing model's ``h_sat_m`` for the per-cell one
        with detections; None for continuous readings and the rendering camera."""
        if self.measurement != "detections" or self.type == "camera":
            return None
        if self.type == "objects":
            return float(self.objects.h_sat_m)
        model = self.detection_model if self.detection_model is not None else self.classifier
        return float(model.h_sat_m)

    @model_validator(mode="before")
    @classmethod
    def _default_type(cls, data: Any) -> Any:
        """No ``type``: the object-level detector for binary detections, the per-cell model
        for continuous readings (a colour sensor has no objects to box)."""
        if isinstance(data, dict) and data.get("type") is None:
            data = {**data, "type": "per_cell" if data.get("measurement") == "gaussian" else "objects"}
        return data

    @model_validator(mode="after")
    def _camera_consistent(self) -> SensorConfig:
        if self.type == "objects" and self.measurement != "detections":
            raise_errors([(("type",), "objects draws binary detections: measurement gaussian needs type per_cell "
                                      "(or camera)", self.type)])
        if self.type != "camera":
            return self
        errors = []
        det = self.camera.detector
        problem = None if det.type is None else detector_measurement_problem(det.type, self.measurement)
        if problem:
            errors.append((("camera", "detector", "type"), problem, det.type))
        kind = det.type or ("green" if self.measurement == "gaussian" else "people")

        lo = det.hsv_lower or DETECTOR_DEFAULTS[kind]["hsv_lower"]
        hi = det.hsv_upper or DETECTOR_DEFAULTS[kind]["hsv_upper"]
        if any(a > b for a, b in zip(lo, hi)):
            errors.append((("camera", "detector", "hsv_upper"),
                           f"must be >= hsv_lower {fmt(tuple(lo))} in every channel (got {fmt(tuple(hi))})",
                           list(hi)))
        raise_errors(errors)
        return self


# --------------------------------------------------------------------------- map


class GPParams(StrictModel):
    """Gaussian-process prior: Matérn 3/2, length e^log_length_cells cells, signal
    variance (e^log_sigma)^2 (thesis 3.1-3.2; released code's defaults)."""

    log_length_cells: float = 1.3
    log_sigma: float = 0.3
    obstacle_noise_var: PositiveFloat = Field(
        1.0e-4, description="noise of the pseudo-measurements that pin the belief in buildings"
    )
    dtype: Literal["float64", "float32"] = Field(
        "float64", description="the covariance's storage and update precision (float32: about twice as fast "
                               "an update; the learnable -v1 GP ids)")


class OGParams(StrictModel):
    """Occupancy-grid parameters (thesis 3.4-3.5, 4.4)."""

    clamp_logodds: PositiveFloat = Field(6.0, description="log-odds clamped to +-this")


class LocalGPParams(StrictModel):
    """The windows of the scalable GP map (``type: local_gp``, ipp_gym.maps_local): tiles of
    ``tile_cells`` cells, each with a dense GP over the tile grown by ``halo_cells``. The
    prior is ``map.gp``'s, as the dense map's."""

    tile_cells: int = Field(12, ge=1, description="edge of a tile [cells]; a cell's belief is its tile's window's")
    halo_cells: int = Field(6, ge=0, description="how far a window reaches past its tile [cells], <= tile_cells")
    dtype: Literal["float32", "float64"] = Field(
        "float32", description="storage of the windows' covariances (updates and gains compute in float64)")
    compute: Literal["float32", "float64"] = Field(
        "float64", description="precision of a look's window update (the prior's pinning under buildings and "
                               "the gains stay float64); the learning map's float32 is about twice as fast")

    @model_validator(mode="after")
    def _halo(self) -> LocalGPParams:
        if self.halo_cells > self.tile_cells:
            raise_errors([(("halo_cells",), f"must be <= tile_cells = {self.tile_cells} (got {self.halo_cells})",
                           self.halo_cells)])
        return self


#: the most memory a scenario's dense GP map may need (its covariance, the update's copy and
#: P² of a planning call): 8 GiB, a third of these machines' 24 GiB (a ±150 m field at
#: 0.75 m validated and then failed allocating 381 GiB, issue 27)
DENSE_GP_MAX_BYTES = 8 * 2**30


class MapConfig(StrictModel):
    """The belief map over the field."""

    type: Annotated[str, AfterValidator(MAP_TYPES.check)] = Field(
        "gp", description="a registered map type (ipp_gym.maps.MAP_TYPES): gp (dense GP), local_gp (GP on "
                          "overlapping windows, for large fields), og")
    prior_mean: Probability = Field(0.1, description="prior belief outside obstacles")
    obstacle_prior: Probability = Field(0.02, description="belief inside buildings")
    gp: GPParams = GPParams()
    og: OGParams = OGParams()
    local_gp: LocalGPParams = LocalGPParams()
    time_constant_s: PositiveFloat | None = Field(
        None, description="the belief's time model (issue 30): between looks every cell relaxes toward its "
                          "prior with this correlation time [s] (GP: a Kalman predict of an Ornstein-Uhlenbeck "
                          "field around the prior; og: a two-state Markov chain); null: a static field")

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # ``local_gp`` came after results were fingerprinted from these dumps: left out while
        # it is the default of a map of another type, so those trials keep their fingerprints
        out = handler(self)
        if isinstance(out, dict) and self.type != "local_gp" and self.local_gp == LocalGPParams():
            out.pop("local_gp", None)
        lg = out.get("local_gp") if isinstance(out, dict) else None
        if isinstance(lg, dict) and lg.get("compute") == "float64":  # (issue 29) likewise, at its default
            lg.pop("compute")
        return _drop_unset(out, "time_constant_s")  # (issue 30) likewise, unset

    @model_validator(mode="after")
    def _map_type_rules(self) -> MapConfig:
        """The map type's own rules on this section (``config_problems``, if it has any)."""
        rules = getattr(MAP_TYPES.get(self.type), "config_problems", None)
        if rules is not None:
            raise_errors(list(rules(self)))
        return self


# --------------------------------------------------------------------------- objective


#: The objective is the runtime model itself (one name per parameter, each rule once):
#: ``objective`` is an :class:`ipp_gym.objectives.Objective`.
HeightWeight = objectives.HeightWeight
ObjectiveConfig = objectives.Objective


class MetricsConfig(StrictModel):
    found_threshold: Probability = Field(0.5, description="belief above which a target is found")


class RewardConfig(StrictModel):
    """The weights of the search reward (``reward="search"``, the learnable ids' since issue 26;
    :mod:`ipp_gym.envs.rewards`). Each weight multiplies one named term of
    :data:`~ipp_gym.envs.rewards.REWARD_TERMS`; an env's ``reward_weights`` option overrides them.
    The thesis fixes none of them (its reward is 5.1): each default is a stated choice, argued
    in the table of docs/rewards.md."""

    found: NonNegativeFloat = Field(1.0, description="per person newly found (metrics.targets_found)")
    false_alarm: NonNegativeFloat = Field(0.5, description="cost per new false-alarm region (metrics.false_alarms)")
    rse: NonNegativeFloat = Field(0.0, description="per unit drop of the map's RSE (6.1)")
    information: NonNegativeFloat = Field(0.5, description="per fraction of the prior's uncertainty removed")
    contact: NonNegativeFloat = Field(0.5, description="cost per leg that touched something")
    time: NonNegativeFloat = Field(0.0, description="cost per budget's worth of flight time")


# --------------------------------------------------------------------------- scenario


class ScenarioConfig(StrictModel):
    """One search problem. Every section defaults to the thesis's chapter-6 values."""

    name: str = Field(min_length=1)
    description: str = ""
    thesis: str | None = Field(None, description="where in the thesis it comes from")
    field: FieldConfig = FieldConfig()
    flight: FlightConfig = FlightConfig()
    obstacles: tuple[Obstacle, ...] = ()
    random_obstacles: RandomObstacles | tuple[RandomObstacles, ...] | None = Field(
        None, description="boxes drawn per seed: one group, or a list of groups drawn in order "
                          "(e.g. low buildings the UAV can overfly among tall ones it cannot)")
    random_danger_zones: RandomDangerZones | None = Field(
        None, description="transparent solid cylinders drawn per seed, after random_obstacles (thesis 3.3.1)")
    random_start: RandomStart | None = Field(
        None, description="draw the start per seed (clear of every obstacle) instead of flight.start_m")
    targets: tuple[Target, ...] = ()
    random_targets: RandomTargets | None = None
    target_motion: TargetMotion | None = Field(
        None, description="people who move (a random walk on the env's clock); null: people stand still")
    perception: PerceptionConfig | None = Field(
        None, description="obstacles found in flight (a range sensor and a voxel map); null: the world is known")
    truth_file: Path | None = Field(
        None,
        description="a .npy or .csv grid of shape (ny, nx), values in [0, 1], relative to the "
                    "YAML's folder; stored resolved to an absolute path",
    )
    sensor: SensorConfig = SensorConfig()
    map: MapConfig = MapConfig()
    objective: objectives.Objective = objectives.Objective()
    metrics: MetricsConfig = MetricsConfig()
    reward: RewardConfig = RewardConfig()

    kind: ClassVar[str] = "scenario"

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # ``target_motion`` came after results were fingerprinted from these dumps (issue 30):
        # left out while unset, so a static scenario keeps its trials' resume fingerprints
        return _drop_unset(handler(self), "target_motion", "perception")  # (perception: issue 30, part 2, the same)

    def random_obstacle_groups(self) -> tuple[RandomObstacles, ...]:
        """The groups of :attr:`random_obstacles`, in drawing order (none, one, or several)."""
        ro = self.random_obstacles
        if ro is None:
            return ()
        return ro if isinstance(ro, tuple) else (ro,)

    @model_validator(mode="before")
    @classmethod
    def _strip_kind(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and "kind" in data:
            if data["kind"] != "scenario":
                raise_errors([(("kind",), f"must be 'scenario' here (got {data['kind']!r})",
                         data["kind"])])
            data = {k: v for k, v in data.items() if k != "kind"}
        return data

    @field_validator("truth_file", mode="after")
    @classmethod
    def _resolve_truth(cls, v: Path | None, info: ValidationInfo) -> Path | None:
        if v is None:
            return None
        base = Path((info.context or {}).get("base_dir") or Path.cwd())
        path = (base / v.expanduser()).resolve()
        if path.suffix.lower() not in (".npy", ".csv"):
            raise ValueError(f"must be a .npy or .csv file (got {str(v)!r})")
        if not _path_exists(path, file=True):
            raise ValueError(f"file not found: {str(path)[:300]}")
        return path

    @property
    def nx(self) -> int:
        return self.field.nx

    @property
    def ny(self) -> int:
        return self.field.ny

    def bounds(self) -> geometry.Bounds:
        """The world's bounds: the field and the world height."""
        return geometry.Bounds(self.field.x_m[0], self.field.x_m[1], self.field.y_m[0],
                               self.field.y_m[1], self.flight.world_height_m)

    def obstacle_geometries(self) -> list[geometry.Box | geometry.Sphere | geometry.Cylinder]:
        """The fixed obstacles as geometry primitives (random ones come from the seed)."""
        return [o.to_geometry() for o in self.obstacles]

    def load_truth(self) -> np.ndarray | None:
        """The ground-truth grid from ``truth_file`` (shape (ny, nx)), or None."""
        if self.truth_file is None:
            return None
        return _read_grid(self.truth_file)

    @model_validator(mode="after")
    def _cross_checks(self) -> ScenarioConfig:
        errors: list[tuple[tuple[str | int, ...], str, Any]] = []
        fld, fl = self.field, self.flight
        fx, fy, top = fld.x_m, fld.y_m, fl.world_height_m
        where = f"field x {fmt(fx)}, y {fmt(fy)}"

        def inside(lo: Vec2, hi: Vec2) -> bool:
            return (lo[0] >= fx[0] - _EPS_M and hi[0] <= fx[1] + _EPS_M
                    and lo[1] >= fy[0] - _EPS_M and hi[1] <= fy[1] + _EPS_M)

        if self.map.type == "gp":  # the dense GP holds an n x n covariance (and P² when a planner scores a plan)
            n = fld.nx * fld.ny
            itemsize = 4 if getattr(self.map.gp, "dtype", "float64") == "float32" else 8
            need = 2 * n * n * itemsize + n * n * 8
            if need > DENSE_GP_MAX_BYTES:
                errors.append((("map", "type"),
                               f"a dense GP over {n:,} cells ({fld.nx} x {fld.ny}) needs about {need / 2**30:,.0f} GiB "
                               f"(the covariance, its update and P²), more than {DENSE_GP_MAX_BYTES / 2**30:g} GiB: use "
                               "map: {type: local_gp} (the same GP on local windows, any field size) or coarser cells",
                               self.map.type))
        # the flyable box (the env's action volume) is the field less the UAV's radius and a
        # 0.1 m wall margin on every side (ipp_gym.flight.WALL_MARGIN_M): it must not be empty
        side = min(fx[1] - fx[0], fy[1] - fy[0])
        if 2 * (fl.uav_radius_m + 0.1) >= side:
            errors.append((("flight", "uav_radius_m"),
                           f"a UAV of radius {fmt(fl.uav_radius_m)} m does not fit in the {where} "
                           f"(its diameter plus the 0.1 m wall margins must be below the field's "
                           f"shorter side, {fmt(side)} m)", fl.uav_radius_m))
        start = fl.start_m
        if not fld.contains_xy(start[0], start[1]):
            errors.append((("flight", "start_m"),
                           f"start {fmt(start)} is outside the {where}", list(start)))

        point = np.array([start], dtype=float)
        for i, obs in enumerate(self.obstacles):
            lo, hi = obs.xy_extent_m()
            if not inside(lo, hi):
                errors.append((("obstacles", i),
                               f"{obs.type} extends outside the {where} "
                               f"(xy extent {fmt(lo)} to {fmt(hi)})", obs.model_dump()))
            z0, z1 = obs.z_extent_m()
            if z1 > top + _EPS_M:
                errors.append((("obstacles", i),
                               f"{obs.type} top at z = {fmt(z1)} m is above the ceiling "
                               f"{fmt(top)} m (flight.ceiling_m, default max_height_m)",
                               obs.model_dump()))
            if z0 < -_EPS_M:
                errors.append((("obstacles", i),
                               f"{obs.type} extends below the ground (bottom at z = "
                               f"{fmt(z0)} m); a building's centre z is half its height",
                               obs.model_dump()))
            d = float(obs.to_geometry().signed_distance(point)[0])
            if d < fl.uav_radius_m:
                what = "inside" if d < 0 else "within uav_radius_m of"
                errors.append((("flight", "start_m"),
                               f"start {fmt(start)} is {what} obstacles.{i} ({obs.type}; "
                               f"signed distance {fmt(d)} m, uav_radius_m "
                               f"{fmt(fl.uav_radius_m)})", list(start)))

        for i, t in enumerate(self.targets):
            lo, hi = t.xy_extent_m()
            if not inside(lo, hi):
                errors.append((("targets", i),
                               f"target extends outside the {where} "
                               f"(extent {fmt(lo)} to {fmt(hi)})", t.model_dump()))
            for j, obs in enumerate(self.obstacles):  # a person under a roof is never seen: the env dropped it
                olo, ohi = obs.xy_extent_m()
                if obs.opaque and all(olo[k] <= lo[k] + _EPS_M and hi[k] <= ohi[k] + _EPS_M for k in (0, 1)):
                    errors.append((("targets", i),
                                   f"target (extent {fmt(lo)} to {fmt(hi)}) lies wholly under obstacles.{j} "
                                   f"({obs.type}, xy extent {fmt(olo)} to {fmt(ohi)}): no camera can see it, "
                                   "and the env would leave it out of the truth", t.model_dump()))

        groups = self.random_obstacle_groups()
        for i, ro in enumerate(groups):
            at = ("random_obstacles", i) if isinstance(self.random_obstacles, tuple) else ("random_obstacles",)
            if ro.height_m > top + _EPS_M:
                errors.append(((*at, "height_m"),
                               f"must be <= the ceiling {fmt(top)} m "
                               f"(got {fmt(ro.height_m)})", ro.height_m))
            if ro.footprint_m[0] > fx[1] - fx[0] or ro.footprint_m[1] > fy[1] - fy[0]:
                errors.append(((*at, "footprint_m"),
                               f"does not fit in the field (got {fmt(ro.footprint_m)})",
                               list(ro.footprint_m)))

        rz = self.random_danger_zones
        if rz is not None:
            r_hi = rz.radius_range_m[1]
            if 2 * r_hi > side:
                errors.append((("random_danger_zones", "max_radius_m" if rz.max_radius_m else "radius_m"),
                               f"a zone of radius {fmt(r_hi)} m does not fit in the {where}", r_hi))
            if rz.height_m is not None and rz.height_m > top + _EPS_M:
                errors.append((("random_danger_zones", "height_m"),
                               f"must be <= the ceiling {fmt(top)} m (got {fmt(rz.height_m)})", rz.height_m))
        rs = self.random_start
        if rs is not None and rs.height_m is not None:
            lo_z, hi_z = rs.height_m
            if lo_z > hi_z or lo_z < fl.min_height_m - _EPS_M or hi_z > fl.max_height_m + _EPS_M:
                errors.append((("random_start", "height_m"),
                               f"must be an increasing range inside the flight band [{fmt(fl.min_height_m)}, "
                               f"{fmt(fl.max_height_m)}] m (got {fmt(rs.height_m)})", list(rs.height_m)))

        rt = self.random_targets
        if rt is not None:
            rx = rt.region_x_m or fx
            ry = rt.region_y_m or fy
            for name, r, f in (("region_x_m", rx, fx), ("region_y_m", ry, fy)):
                if r[0] < f[0] - _EPS_M or r[1] > f[1] + _EPS_M:
                    errors.append((("random_targets", name),
                                   f"region {fmt(r)} leaves the field {fmt(f)}", list(r)))
            biggest = rt.max_size_m or rt.size_m
            if biggest[0] > rx[1] - rx[0] or biggest[1] > ry[1] - ry[0]:
                errors.append((("random_targets", "max_size_m" if rt.max_size_m else "size_m"),
                               f"targets of {fmt(biggest)} do not fit in the region "
                               f"x {fmt(rx)}, y {fmt(ry)}", list(biggest)))

        if self.perception is not None and self.perception.voxel_m > self.flight.min_height_m + _EPS_M:
            errors.append((("perception", "voxel_m"), f"must be <= flight.min_height_m ({self.flight.min_height_m:g} "
                           "m): the voxel map leaves its ground layer to the ground plane, which the UAV never flies "
                           "below", self.perception.voxel_m))
        if self.target_motion is not None and self.truth_file is not None:
            errors.append((("target_motion",), "people move only as targets or random_targets (rectangles); a "
                           "truth_file grid has no people to walk: remove one of the two", self.target_motion.model_dump()))
        if self.map.time_constant_s is not None and not callable(getattr(MAP_TYPES.get(self.map.type), "elapse", None)):
            timed = [n for n, c in MAP_TYPES.items() if callable(getattr(c, "elapse", None))]
            errors.append((("map", "time_constant_s"), f"map.type {self.map.type!r} has no time model (no elapse "
                           f"method; the types with one: {', '.join(timed)}): set it to null",
                           self.map.time_constant_s))
        if self.truth_file is not None:
            if self.targets or self.random_targets is not None:
                errors.append((("truth_file",),
                               "give either truth_file or targets/random_targets, not both",
                               str(self.truth_file)))
            try:
                grid = _read_grid(self.truth_file)
            except Exception as exc:  # any reader failure is a config problem
                errors.append((("truth_file",), f"cannot read {self.truth_file}: {exc}",
                               str(self.truth_file)))
            else:
                if grid.shape != (fld.ny, fld.nx):
                    errors.append((("truth_file",),
                                   f"grid shape {grid.shape} does not match the field's "
                                   f"(ny, nx) = ({fld.ny}, {fld.nx})", str(self.truth_file)))
                elif not np.all(np.isfinite(grid)) or grid.min() < 0 or grid.max() > 1:
                    errors.append((("truth_file",), "values must be finite and in [0, 1]",
                                   str(self.truth_file)))

        for name in ("classifier", "detection_model"):
            model = getattr(self.sensor, name)
            problem = None if model is None else _forward_model_problem(model, fl.min_height_m, fl.max_height_m)
            if problem:
                errors.append((("sensor", name), problem, model.model_dump()))

        needs = self.objective.term.needs
        have = getattr(MAP_TYPES.get(self.map.type), "uncertainty_kind", None)
        if needs is not None and have != needs:
            takes = [n for n, c in MAP_TYPES.items() if getattr(c, "uncertainty_kind", None) == needs]
            errors.append((("objective", "type"),
                           f"the {self.objective.type} objective needs a map whose uncertainty is {needs} "
                           f"(map.type {' or '.join(map(repr, takes))}; got {self.map.type!r}, whose uncertainty "
                           f"is {have})", self.objective.type))

        raise_errors(errors)
        return self


def _forward_model_problem(c: sensors.InverseSensorModel, h_lo: float, h_hi: float) -> str | None:
    """Why the classifier admits no forward model inside the flight band [h_lo, h_hi], or
    None: :meth:`~ipp_gym.sensors.InverseSensorModel.forward_model_problem` on a fine grid
    of heights that includes both ends of the band and the height just below h_sat_m."""
    if c.h_sat_m <= h_lo:
        return (f"h_sat_m {fmt(c.h_sat_m)} m is at or below flight.min_height_m "
                f"{fmt(h_lo)} m: the classifier carries no information at any flight height")
    top = min(h_hi, c.h_sat_m)
    heights = np.linspace(h_lo, top, _N_CHECK_HEIGHTS)
    if top == c.h_sat_m:
        heights[-1] = np.nextafter(c.h_sat_m, -np.inf)
    problem = c.forward_model_problem(heights)
    if problem is None:
        return None
    return f"{problem} (flight band [{fmt(h_lo)}, {fmt(h_hi)}] m, h_sat_m {fmt(c.h_sat_m)} m)"


def _read_grid(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".npy":
        arr = np.load(path, allow_pickle=False)
    else:
        arr = np.loadtxt(path, delimiter=",", ndmin=2)
    return np.asarray(arr, dtype=float)


def list_scenarios() -> list[str]:
    """Names of the scenarios under ``configs_root()/scenarios``."""
    return list_configs("scenario")


def load_scenario(name_or_path: str | os.PathLike[str]) -> ScenarioConfig:
    """Load a scenario by name (``configs/scenarios/<name>.yaml``) or by file path."""
    cfg = load_named("scenario", name_or_path)
    assert isinstance(cfg, ScenarioConfig)
    return cfg
