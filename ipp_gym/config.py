"""Validated, frozen configuration models and their YAML loading.

A *scenario* is one search problem from the thesis: the field (grid), the flight limits,
the obstacles, the people (targets) or a ground-truth file, the sensor, the belief map, the
planning objective and the metric thresholds. Every section has defaults equal to the
thesis's chapter-6 values, so a scenario file only states what differs.

Errors never escape as tracebacks from :func:`validate_file`; they come back as strings
of the form ``flight.budget_s: must be > 0 (got -5)`` (a dotted path from the field's
location, list indices included, then a short message). :func:`load_scenario`,
:func:`load_config` and :func:`with_overrides` raise :class:`ConfigError` carrying the same
strings in ``.errors``.

Conventions: lengths in metres (``_m``), times in seconds (``_s``), speeds ``_mps``,
accelerations ``_mps2``, angles ``_deg``, frequencies ``_hz``. The ground is z = 0. The
field is the axis-aligned rectangle ``field.x_m`` × ``field.y_m``; a ground-truth grid has
shape ``(ny, nx)`` with row j at y and column i at x, both counted from the field minimum.
"""

from __future__ import annotations

import difflib
import os
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from ipp_gym import geometry, sensors

__all__ = [
    "CONFIG_KINDS",
    "BoxObstacle",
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
    "RandomObstacles",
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


class ConfigError(ValueError):
    """A config could not be loaded or is invalid.

    Attributes:
        errors: one string per problem, ``dotted.path: message``.
        path: the file concerned, if any.
    """

    def __init__(self, errors: list[str], path: str | os.PathLike[str] | None = None):
        self.errors = list(errors)
        self.path = None if path is None else str(path)
        where = f" {self.path}" if self.path else ""
        lines = "\n".join(f"  {e}" for e in self.errors)
        super().__init__(f"invalid config{where} ({len(self.errors)} error"
                         f"{'s' if len(self.errors) != 1 else ''}):\n{lines}")


# --------------------------------------------------------------------------- helpers


class _Model(BaseModel):
    """Base of every config model: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _raise(errors: list[tuple[tuple[str | int, ...], str, Any]]) -> None:
    """Raise a ValidationError carrying several (loc, message, input) problems.

    Raised from inside a model validator, pydantic prefixes each loc with the model's own
    location, so nested models report full dotted paths.
    """
    if errors:
        raise ValidationError.from_exception_data(
            "config",
            [
                InitErrorDetails(
                    type=PydanticCustomError("config", "{message}", {"message": msg}),
                    loc=loc,
                    input=inp,
                )
                for loc, msg, inp in errors
            ],
        )


def _fmt(x: Any) -> str:
    """A short human rendering of a number or vector."""
    if isinstance(x, (tuple, list, np.ndarray)):
        return "(" + ", ".join(_fmt(v) for v in x) + ")"
    if isinstance(x, (float, np.floating)):
        return f"{float(x):.6g}"
    return str(x)


Range2 = tuple[float, float]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
PositiveFloat = Annotated[float, Field(gt=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
PositiveVec2 = tuple[PositiveFloat, PositiveFloat]
PositiveVec3 = tuple[PositiveFloat, PositiveFloat, PositiveFloat]
FovAngle = Annotated[float, Field(gt=0, lt=180)]


def _check_range(value: Range2, what: str) -> Range2:
    if not value[0] < value[1]:
        raise ValueError(f"{what} must be [min, max] with min < max (got {_fmt(value)})")
    return value


# --------------------------------------------------------------------------- field


class FieldConfig(_Model):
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
                    f"extent {_fmt(hi - lo)} m is not a whole multiple of resolution_m "
                    f"{_fmt(self.resolution_m)} ({cells:.6g} cells)",
                    [lo, hi],
                ))
        _raise(errors)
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


class FlightConfig(_Model):
    """Flight limits, start and budget (thesis ch. 6 "flight parameters")."""

    min_height_m: float = Field(2.0, ge=0, description="lowest flight height")
    max_height_m: float = Field(26.0, gt=0, description="highest flight height")
    ceiling_m: float | None = Field(
        None, gt=0,
        description="world height for obstacles (default: max_height_m); obstacles may "
                    "not exceed it",
    )
    uav_radius_m: float = Field(0.5, gt=0, description="radius of the sphere enclosing the UAV")
    start_m: Vec3 = Field((-10.0, 0.0, 13.0), description="start position (x, y, z)")
    speed_mps: float = Field(5.0, gt=0, description="reference speed of the trajectory")
    accel_mps2: float = Field(3.0, gt=0, description="reference acceleration")
    control_points: int = Field(
        3, ge=2, description="control poses per plan: the current pose plus N-1 new ones"
    )
    budget_s: float = Field(150.0, gt=0, description="flight-time budget")

    @model_validator(mode="after")
    def _heights(self) -> FlightConfig:
        errors = []
        if not self.min_height_m < self.max_height_m:
            errors.append((
                ("min_height_m",),
                f"must be < max_height_m ({_fmt(self.max_height_m)}) "
                f"(got {_fmt(self.min_height_m)}): inverted flight heights",
                self.min_height_m,
            ))
        elif not self.min_height_m - _EPS_M <= self.start_m[2] <= self.max_height_m + _EPS_M:
            errors.append((
                ("start_m",),
                f"start height {_fmt(self.start_m[2])} m is outside the flight band "
                f"[{_fmt(self.min_height_m)}, {_fmt(self.max_height_m)}] m",
                list(self.start_m),
            ))
        if self.ceiling_m is not None and self.ceiling_m < self.max_height_m:
            errors.append((
                ("ceiling_m",),
                f"must be >= max_height_m ({_fmt(self.max_height_m)}) "
                f"(got {_fmt(self.ceiling_m)})",
                self.ceiling_m,
            ))
        _raise(errors)
        return self

    @property
    def world_height_m(self) -> float:
        """The top of the world: ``ceiling_m`` or, if unset, ``max_height_m``."""
        return self.max_height_m if self.ceiling_m is None else self.ceiling_m


# --------------------------------------------------------------------------- obstacles


class BoxObstacle(_Model):
    """An axis-aligned box: a building (thesis 3.3.1)."""

    type: Literal["box"]
    center_m: Vec3 = Field(description="centre (x, y, z); a building on the ground has z = size/2")
    size_m: PositiveVec3 = Field(description="full edge lengths (sx, sy, sz)")
    opaque: bool = Field(True, description="blocks the camera's view")

    def to_geometry(self) -> geometry.Box:
        return geometry.Box(center=np.array(self.center_m), size=np.array(self.size_m),
                            opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        (cx, cy, _), (sx, sy, _) = self.center_m, self.size_m
        return (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)

    def z_extent_m(self) -> tuple[float, float]:
        return self.center_m[2] - self.size_m[2] / 2, self.center_m[2] + self.size_m[2] / 2


class SphereObstacle(_Model):
    """A sphere: a tree's crown (thesis 3.3.1)."""

    type: Literal["sphere"]
    center_m: Vec3 = Field(description="centre (x, y, z)")
    radius_m: PositiveFloat
    opaque: bool = Field(True, description="blocks the camera's view")

    def to_geometry(self) -> geometry.Sphere:
        return geometry.Sphere(center=np.array(self.center_m), radius=self.radius_m,
                               opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        cx, cy, _ = self.center_m
        r = self.radius_m
        return (cx - r, cy - r), (cx + r, cy + r)

    def z_extent_m(self) -> tuple[float, float]:
        return self.center_m[2] - self.radius_m, self.center_m[2] + self.radius_m


class CylinderObstacle(_Model):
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
        return geometry.Cylinder(center_xy=np.array(self.center_m), radius=self.radius_m,
                                 z_min=0.0, z_max=self.height_m, opaque=self.opaque)

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        cx, cy = self.center_m
        r = self.radius_m
        return (cx - r, cy - r), (cx + r, cy + r)

    def z_extent_m(self) -> tuple[float, float]:
        return 0.0, self.height_m


Obstacle = Annotated[
    Union[BoxObstacle, SphereObstacle, CylinderObstacle], Field(discriminator="type")
]
_OBSTACLE_TAGS = frozenset({"box", "sphere", "cylinder"})


class RandomObstacles(_Model):
    """Boxes on the ground at random positions drawn from the episode seed (thesis 6.3)."""

    count: int = Field(ge=0, description="number of boxes")
    footprint_m: PositiveVec2 = Field((4.0, 4.0), description="(sx, sy) of each box")
    height_m: PositiveFloat = Field(13.0, description="height of each box; <= the ceiling")
    opaque: bool = True


# --------------------------------------------------------------------------- targets


class Target(_Model):
    """A person: an axis-aligned rectangle on the ground, value 1 in the ground truth."""

    center_m: Vec2 = Field(description="centre (x, y)")
    size_m: PositiveVec2 = Field((1.5, 1.5), description="(sx, sy)")

    def xy_extent_m(self) -> tuple[Vec2, Vec2]:
        (cx, cy), (sx, sy) = self.center_m, self.size_m
        return (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)


class RandomTargets(_Model):
    """Targets at random positions drawn from the episode seed.

    Each target is a rectangle of ``size_m``; if ``max_size_m`` is given, each side is
    drawn uniformly in [size_m, max_size_m] instead (targets "of various sizes").
    The whole rectangle lies in the region (default: the whole field).
    """

    count: int = Field(ge=0)
    size_m: PositiveVec2 = Field((1.5, 1.5), description="(sx, sy), or the minimum sides")
    max_size_m: PositiveVec2 | None = Field(None, description="maximum sides, or null")
    region_x_m: Range2 | None = Field(None, description="[min, max] in x (default: the field)")
    region_y_m: Range2 | None = Field(None, description="[min, max] in y (default: the field)")

    @field_validator("region_x_m", "region_y_m")
    @classmethod
    def _ordered(cls, v: Range2 | None) -> Range2 | None:
        return None if v is None else _check_range(v, "region")

    @model_validator(mode="after")
    def _sizes(self) -> RandomTargets:
        if self.max_size_m is not None and any(
            hi < lo for lo, hi in zip(self.size_m, self.max_size_m)
        ):
            _raise([(("max_size_m",),
                     f"must be >= size_m {_fmt(self.size_m)} in each side "
                     f"(got {_fmt(self.max_size_m)})", list(self.max_size_m))])
        return self


# --------------------------------------------------------------------------- sensor


class NoiseModel(_Model):
    """GP measurement variance sigma^2(h) = a (1 - exp(-b h)) (thesis 3.9)."""

    a: PositiveFloat = 1.0
    b: PositiveFloat = 0.05

    def to_model(self) -> sensors.GaussianNoise:
        return sensors.GaussianNoise(self.a, self.b)


class ClassifierModel(_Model):
    """Height-dependent inverse model of a binary person detector (thesis 3.13, 3.14).

    With g(h) = exp(-0.5 ((h - h_opt_m) / sigma_m)^2):
    P(target | z=1, h) = p_max g(h) and P(target | z=0, h) = 1 - (1 - p_min) g(h) for
    h < h_sat_m; both are 0.5 (no information) for h >= h_sat_m.

    Note: chapter 6 prints "P_min = 0.8". That number is the factor (1 - P_min) of 3.14, as
    the thesis's released code shows, so the chapter-6 model has ``p_min = 0.2`` here
    (see design.md, "Where the text and its released code differ"). Likewise the factor
    0.7 of eq. 7.2 means ``p_min = 0.3``.
    """

    p_max: Probability = Field(0.95, description="peak of P(target | detection)")
    p_min: Probability = Field(
        0.2, description="lowest P(target | no detection); 3.14's factor is (1 - p_min). "
                         "Chapter 6's printed 'P_min = 0.8' is that factor: p_min = 0.2",
    )
    h_opt_m: float = Field(15.0, description="height of best detector performance")
    sigma_m: PositiveFloat = Field(20.0, description="width of the performance curve")
    h_sat_m: PositiveFloat = Field(25.5, description="saturation height: no information above")

    def to_model(self) -> sensors.InverseSensorModel:
        """The inverse model (and its forward rates) as the sensors module computes it."""
        return sensors.InverseSensorModel(self.p_max, self.p_min, self.h_opt_m, self.sigma_m, self.h_sat_m)


Hue = Annotated[int, Field(ge=0, le=179)]
Byte = Annotated[int, Field(ge=0, le=255)]
#: An OpenCV HSV colour: hue 0-179, saturation and value 0-255.
HSV = tuple[Hue, Byte, Byte]


class DetectorConfig(_Model):
    """The camera's OpenCV detector (``sensor.type: camera``; ``ipp_gym.sim.camera.Detector``)."""

    type: Literal["green", "people"] | None = Field(
        None,
        description="green: HSV threshold, reading = fraction of green pixels per cell "
                    "(continuous, needs sensor.measurement gaussian); people: marker colour "
                    "threshold + morphological opening, reading 1 when min_fraction of the "
                    "cell's pixels detect (binary, needs detections); null: from sensor.measurement",
    )
    hsv_lower: HSV | None = Field(None, description="inclusive lower HSV bound; null: the type's default")
    hsv_upper: HSV | None = Field(None, description="inclusive upper HSV bound; null: the type's default")
    opening_px: int | None = Field(
        None, ge=0, le=31, description="opening kernel size in pixels (0: none); null: the type's default")
    min_fraction: float = Field(0.3, gt=0, le=1, description="people: share of a cell's pixels that must detect")


class CameraConfig(_Model):
    """The rendering camera of ``sensor.type: camera`` (pybullet + OpenCV, the ``sim`` extra)."""

    resolution_px: tuple[Annotated[int, Field(ge=8, le=4096)], Annotated[int, Field(ge=8, le=4096)]] = Field(
        (240, 320), description="image (columns along x, rows along y)")
    texels_per_cell: int = Field(16, ge=1, le=64, description="ground-texture texels along a cell edge")
    image_noise_std: float = Field(0.0, ge=0, description="Gaussian noise on the RGB values (0-255) before detection")
    visibility: Literal["distance_field", "ray_test"] = Field(
        "distance_field", description="line of sight of the predicted shots: the World's distance field "
                                      "or pybullet ray tests")
    detector: DetectorConfig = DetectorConfig()


class SensorConfig(_Model):
    """Camera footprint and measurement model (thesis 3.4, 4.1).

    ``type: simulated`` draws readings from the models (``ipp_gym.sensors.Sensor``);
    ``type: camera`` renders the scene and detects targets in the image
    (``ipp_gym.sim.camera.CameraSensor``, settings in ``camera``), updating a cell only when
    ``pixel_consensus`` of its pixels are on the visible ground.
    """

    type: Literal["simulated", "camera"] = Field(
        "simulated", description="simulated: readings drawn from the models; camera: rendered images")
    fov_deg: tuple[FovAngle, FovAngle] = Field((45.0, 60.0), description="full FoV angles")
    frequency_hz: PositiveFloat = Field(0.15, description="measurement frequency")
    measurement: Literal["detections", "gaussian"] = Field(
        "detections",
        description="detections: binary readings (classifier draws, or the camera's people "
                    "detector); gaussian: continuous readings (truth + N(0, sigma^2(h)), or the "
                    "camera's green fraction)",
    )
    noise: NoiseModel = NoiseModel()
    classifier: ClassifierModel = ClassifierModel()
    pixel_consensus: int = Field(1, ge=1, description="ground pixels a cell needs to be updated (camera, 4.1)")
    camera: CameraConfig = CameraConfig()

    @model_validator(mode="after")
    def _camera_consistent(self) -> SensorConfig:
        if self.type != "camera":
            return self
        errors = []
        det = self.camera.detector
        want = {"green": "gaussian", "people": "detections"}
        if det.type is not None and want[det.type] != self.measurement:
            errors.append((("camera", "detector", "type"),
                           f"the {det.type} detector gives {'continuous' if det.type == 'green' else 'binary'} "
                           f"readings: needs sensor.measurement {want[det.type]!r} (got {self.measurement!r})",
                           det.type))
        kind = det.type or ("green" if self.measurement == "gaussian" else "people")
        from ipp_gym.sim.camera import DETECTOR_DEFAULTS  # numbers only: no pybullet or OpenCV

        lo = det.hsv_lower or DETECTOR_DEFAULTS[kind]["hsv_lower"]
        hi = det.hsv_upper or DETECTOR_DEFAULTS[kind]["hsv_upper"]
        if any(a > b for a, b in zip(lo, hi)):
            errors.append((("camera", "detector", "hsv_upper"),
                           f"must be >= hsv_lower {_fmt(tuple(lo))} in every channel (got {_fmt(tuple(hi))})",
                           list(hi)))
        _raise(errors)
        return self


# --------------------------------------------------------------------------- map


class GPParams(_Model):
    """Gaussian-process prior: Matérn 3/2, length e^log_length_cells cells, signal
    variance (e^log_sigma)^2 (thesis 3.1-3.2; released code's defaults)."""

    log_length_cells: float = 1.3
    log_sigma: float = 0.3
    obstacle_noise_var: PositiveFloat = Field(
        1.0e-4, description="noise of the pseudo-measurements that pin the belief in buildings"
    )


class OGParams(_Model):
    """Occupancy-grid parameters (thesis 3.4-3.5, 4.4)."""

    clamp_logodds: PositiveFloat = Field(6.0, description="log-odds clamped to +-this")


class MapConfig(_Model):
    """The belief map over the field."""

    type: Literal["gp", "og"] = "gp"
    prior_mean: Probability = Field(0.1, description="prior belief outside obstacles")
    obstacle_prior: Probability = Field(0.02, description="belief inside buildings")
    gp: GPParams = GPParams()
    og: OGParams = OGParams()

    @model_validator(mode="after")
    def _og_priors(self) -> MapConfig:
        if self.type == "og":
            _raise([
                ((name,), f"must be strictly between 0 and 1 for an og map (finite log-odds) "
                          f"(got {_fmt(v)})", v)
                for name, v in (("prior_mean", self.prior_mean),
                                ("obstacle_prior", self.obstacle_prior))
                if not 0.0 < v < 1.0
            ])
        return self


# --------------------------------------------------------------------------- objective


class HeightWeight(_Model):
    """Gaussian weighting of the acquisition view in height (thesis 5.8)."""

    center_m: float = 18.0
    width_m: PositiveFloat = 7.0


class ObjectiveConfig(_Model):
    """The planning objective (thesis 5.1-5.8)."""

    type: Literal["variance", "entropy", "acquisition"] = "variance"
    acquisition: Literal["ucb", "ei", "pi"] = "ucb"
    kappa: float = Field(1.0, ge=0, description="UCB exploration weight")
    xi: float | None = Field(
        None, description="EI/PI margin; null = the method's default (-0.1 for pi, 0 for ei)"
    )
    sigma2_cutoff: float = Field(0.02, ge=0, description="acquisition is 0 where variance < this")
    height_weight: HeightWeight | None = HeightWeight()
    penalty: Literal["hard", "logistic"] = Field("hard", description="collision penalty 3.7 / 3.8")
    info_weight: float = Field(1.0, ge=0, description="k1 of 5.1: weight of the information term")
    penalty_weight: float = Field(
        1.0e4, ge=0,
        description="k2 of 5.1: weight of the collision penalty (<= 0); larger than any "
                    "plan's information on the thesis grid (the GP prior trace is ~2900), so "
                    "that no amount of information pays for a collision")
    per_second: bool = Field(True, description="divide by the plan's flight time, as 5.1 does")

    @property
    def xi_value(self) -> float:
        """``xi``, or the method's default when unset."""
        if self.xi is not None:
            return self.xi
        return -0.1 if self.acquisition == "pi" else 0.0


class MetricsConfig(_Model):
    found_threshold: Probability = Field(0.5, description="belief above which a target is found")


# --------------------------------------------------------------------------- scenario


class ScenarioConfig(_Model):
    """One search problem. Every section defaults to the thesis's chapter-6 values."""

    name: str = Field(min_length=1)
    description: str = ""
    thesis: str | None = Field(None, description="where in the thesis it comes from")
    field: FieldConfig = FieldConfig()
    flight: FlightConfig = FlightConfig()
    obstacles: tuple[Obstacle, ...] = ()
    random_obstacles: RandomObstacles | None = None
    targets: tuple[Target, ...] = ()
    random_targets: RandomTargets | None = None
    truth_file: Path | None = Field(
        None,
        description="a .npy or .csv grid of shape (ny, nx), values in [0, 1], relative to the "
                    "YAML's folder; stored resolved to an absolute path",
    )
    sensor: SensorConfig = SensorConfig()
    map: MapConfig = MapConfig()
    objective: ObjectiveConfig = ObjectiveConfig()
    metrics: MetricsConfig = MetricsConfig()

    kind: ClassVar[str] = "scenario"

    @model_validator(mode="before")
    @classmethod
    def _strip_kind(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and "kind" in data:
            if data["kind"] != "scenario":
                _raise([(("kind",), f"must be 'scenario' here (got {data['kind']!r})",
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
        if not path.is_file():
            raise ValueError(f"file not found: {path}")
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
        where = f"field x {_fmt(fx)}, y {_fmt(fy)}"

        def inside(lo: Vec2, hi: Vec2) -> bool:
            return (lo[0] >= fx[0] - _EPS_M and hi[0] <= fx[1] + _EPS_M
                    and lo[1] >= fy[0] - _EPS_M and hi[1] <= fy[1] + _EPS_M)

        start = fl.start_m
        if not fld.contains_xy(start[0], start[1]):
            errors.append((("flight", "start_m"),
                           f"start {_fmt(start)} is outside the {where}", list(start)))

        point = np.array([start], dtype=float)
        for i, obs in enumerate(self.obstacles):
            lo, hi = obs.xy_extent_m()
            if not inside(lo, hi):
                errors.append((("obstacles", i),
                               f"{obs.type} extends outside the {where} "
                               f"(xy extent {_fmt(lo)} to {_fmt(hi)})", obs.model_dump()))
            z0, z1 = obs.z_extent_m()
            if z1 > top + _EPS_M:
                errors.append((("obstacles", i),
                               f"{obs.type} top at z = {_fmt(z1)} m is above the ceiling "
                               f"{_fmt(top)} m (flight.ceiling_m, default max_height_m)",
                               obs.model_dump()))
            if z0 < -_EPS_M:
                errors.append((("obstacles", i),
                               f"{obs.type} extends below the ground (bottom at z = "
                               f"{_fmt(z0)} m); a building's centre z is half its height",
                               obs.model_dump()))
            d = float(obs.to_geometry().signed_distance(point)[0])
            if d < fl.uav_radius_m:
                what = "inside" if d < 0 else "within uav_radius_m of"
                errors.append((("flight", "start_m"),
                               f"start {_fmt(start)} is {what} obstacles.{i} ({obs.type}; "
                               f"signed distance {_fmt(d)} m, uav_radius_m "
                               f"{_fmt(fl.uav_radius_m)})", list(start)))

        for i, t in enumerate(self.targets):
            lo, hi = t.xy_extent_m()
            if not inside(lo, hi):
                errors.append((("targets", i),
                               f"target extends outside the {where} "
                               f"(extent {_fmt(lo)} to {_fmt(hi)})", t.model_dump()))

        ro = self.random_obstacles
        if ro is not None:
            if ro.height_m > top + _EPS_M:
                errors.append((("random_obstacles", "height_m"),
                               f"must be <= the ceiling {_fmt(top)} m "
                               f"(got {_fmt(ro.height_m)})", ro.height_m))
            if ro.footprint_m[0] > fx[1] - fx[0] or ro.footprint_m[1] > fy[1] - fy[0]:
                errors.append((("random_obstacles", "footprint_m"),
                               f"does not fit in the field (got {_fmt(ro.footprint_m)})",
                               list(ro.footprint_m)))

        rt = self.random_targets
        if rt is not None:
            rx = rt.region_x_m or fx
            ry = rt.region_y_m or fy
            for name, r, f in (("region_x_m", rx, fx), ("region_y_m", ry, fy)):
                if r[0] < f[0] - _EPS_M or r[1] > f[1] + _EPS_M:
                    errors.append((("random_targets", name),
                                   f"region {_fmt(r)} leaves the field {_fmt(f)}", list(r)))
            biggest = rt.max_size_m or rt.size_m
            if biggest[0] > rx[1] - rx[0] or biggest[1] > ry[1] - ry[0]:
                errors.append((("random_targets", "max_size_m" if rt.max_size_m else "size_m"),
                               f"targets of {_fmt(biggest)} do not fit in the region "
                               f"x {_fmt(rx)}, y {_fmt(ry)}", list(biggest)))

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

        problem = _forward_model_problem(self.sensor.classifier, fl.min_height_m,
                                         fl.max_height_m)
        if problem:
            errors.append((("sensor", "classifier"), problem,
                           self.sensor.classifier.model_dump()))

        needs = {"variance": "gp", "entropy": "og"}.get(self.objective.type)
        if needs is not None and self.map.type != needs:
            errors.append((("objective", "type"),
                           f"the {self.objective.type} objective needs map.type {needs!r} "
                           f"(got {self.map.type!r}): variance reduction is a GP's, entropy "
                           "reduction an occupancy grid's", self.objective.type))

        _raise(errors)
        return self


def _forward_model_problem(c: ClassifierModel, h_lo: float, h_hi: float) -> str | None:
    """Why the classifier admits no forward model over [h_lo, h_hi], or None.

    A forward model (detection rates per height) exists iff P(t|z=1,h) > 0.5 > P(t|z=0,h)
    at every height below h_sat_m. Checked on a fine grid that includes both ends of the
    band and the height just below h_sat_m.
    """
    if c.h_sat_m <= h_lo:
        return (f"h_sat_m {_fmt(c.h_sat_m)} m is at or below flight.min_height_m "
                f"{_fmt(h_lo)} m: the classifier carries no information at any flight height")
    top = min(h_hi, c.h_sat_m)
    heights = np.linspace(h_lo, top, _N_CHECK_HEIGHTS)
    if top == c.h_sat_m:
        heights[-1] = np.nextafter(c.h_sat_m, -np.inf)
    model = c.to_model()
    p1 = model.p_target_given_detection(heights)
    p0 = model.p_target_given_miss(heights)
    bad = ~((p1 > 0.5) & (p0 < 0.5))
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    h = float(heights[k])
    why = []
    if not p1[k] > 0.5:
        why.append(f"P(t|z=1,h) = p_max g(h) = {p1[k]:.4g} is not > 0.5")
    if not p0[k] < 0.5:
        why.append(f"P(t|z=0,h) = 1 - (1 - p_min) g(h) = {p0[k]:.4g} is not < 0.5")
    return (f"admits no forward model at h = {h:.4g} m (band [{_fmt(h_lo)}, {_fmt(h_hi)}] m "
            f"below h_sat_m {_fmt(c.h_sat_m)} m): " + "; ".join(why))


def _read_grid(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".npy":
        arr = np.load(path, allow_pickle=False)
    else:
        arr = np.loadtxt(path, delimiter=",", ndmin=2)
    return np.asarray(arr, dtype=float)


#: Config kinds by name. Later work registers agent and experiment models here.
CONFIG_KINDS: dict[str, type[BaseModel]] = {"scenario": ScenarioConfig}
#: The kind a file has when it names none, from its parent folder's name.
FOLDER_KINDS: dict[str, str] = {"scenarios": "scenario", "agents": "agent",
                                "experiments": "experiment"}


# --------------------------------------------------------------------------- errors


def _annotation_models(tp: Any) -> list[type[BaseModel]]:
    """The model classes inside a type annotation (through Optional, Union, tuples, ...)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(tp):
        out.extend(_annotation_models(arg))
    return out


def _known_keys(model: type[BaseModel], loc: tuple[str | int, ...]) -> list[str]:
    """Field names of the model(s) found by walking ``loc`` from ``model``."""
    models = [model]
    for part in loc:
        if isinstance(part, int):
            continue
        nxt: list[type[BaseModel]] = []
        for m in models:
            if part in m.model_fields:
                nxt.extend(_annotation_models(m.model_fields[part].annotation))
            elif part in _OBSTACLE_TAGS:  # a discriminated-union branch in the loc
                nxt.append(m)
        models = nxt
    return sorted({name for m in models for name in m.model_fields})


def _clean_loc(loc: tuple[str | int, ...]) -> tuple[str | int, ...]:
    """Drop pydantic's union-branch tags (``obstacles.1.box.size_m`` -> ``obstacles.1.size_m``)."""
    out: list[str | int] = []
    for i, part in enumerate(loc):
        if (part in _OBSTACLE_TAGS or str(part).startswith("function-")) and i > 0 and \
                isinstance(loc[i - 1], int):
            continue
        out.append(part)
    return tuple(out)


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value) if isinstance(value, str) else _fmt(value) if isinstance(
        value, (int, float, tuple)) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_validation_error(exc: ValidationError, model: type[BaseModel]) -> list[str]:
    """One ``dotted.path: message`` string per pydantic error."""
    lines = []
    for err in exc.errors(include_url=False):
        raw_loc = tuple(err["loc"])
        loc = _clean_loc(raw_loc)
        path = ".".join(str(p) for p in loc) or "<top level>"
        typ, ctx, inp = err["type"], err.get("ctx") or {}, err.get("input")
        got = f" (got {_short(inp)})"
        if typ == "config":
            msg = ctx.get("message", err["msg"])
        elif typ in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
                  "less_than_equal": "<="}[typ]
            bound = next(iter(ctx.values()))
            msg = f"must be {op} {_fmt(bound)}{got}"
        elif typ == "extra_forbidden":
            known = _known_keys(model, raw_loc[:-1])
            close = difflib.get_close_matches(str(raw_loc[-1]), known, n=1, cutoff=0.5)
            msg = "unknown key" + (f" (did you mean {close[0]!r}?)" if close else
                                   f" (known: {', '.join(known)})" if known else "")
        elif typ == "missing":
            msg = "required field is missing"
        elif typ == "literal_error":
            msg = f"must be one of {ctx.get('expected')}{got}"
        elif typ == "union_tag_invalid":
            msg = (f"unknown {ctx.get('discriminator', 'type')} {ctx.get('tag')!r}; "
                   f"expected one of {ctx.get('expected_tags')}")
        elif typ == "union_tag_not_found":
            msg = f"missing {ctx.get('discriminator', 'type')!s} key (box, sphere or cylinder)"
        elif typ in ("model_type", "model_attributes_type", "dict_type"):
            msg = f"must be a mapping (got {type(inp).__name__})"
        elif typ in ("value_error", "assertion_error"):
            msg = err["msg"].split(", ", 1)[-1]
        elif typ in ("too_long", "too_short"):
            n = ctx.get("max_length") if typ == "too_long" else ctx.get("min_length")
            msg = f"must have {'at most' if typ == 'too_long' else 'at least'} {n} items{got}"
        elif typ in ("finite_number",):
            msg = f"must be a finite number{got}"
        else:
            m = err["msg"]
            msg = (m[:1].lower() + m[1:]) + got
        lines.append(f"{path}: {msg}")
    return lines


# --------------------------------------------------------------------------- loading


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that rejects duplicate keys instead of keeping the last one."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode,
                       deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"found duplicate key {key!r}", key_node.start_mark)
        seen[key] = True
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def _read_yaml(path: Path) -> tuple[Any, list[str]]:
    if not path.exists():
        return None, [f"file not found: {path}"]
    if not path.is_file():
        return None, [f"not a file: {path}"]
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        return None, [f"cannot read {path}: {exc}"]
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        return None, [f"YAML parse error{where}: {problem}"]
    if data is None:
        return None, ["the file is empty: expected a mapping at the top level"]
    if not isinstance(data, dict):
        return None, [f"the top level must be a mapping (got {type(data).__name__})"]
    return data, []


def _validate_mapping(data: dict, path: Path,
                      expected_kind: str | None) -> tuple[BaseModel | None, list[str]]:
    data = dict(data)
    kind = data.pop("kind", None)
    if kind is None:
        kind = FOLDER_KINDS.get(path.parent.name) or expected_kind
        if kind is None:
            return None, [
                "cannot tell the config kind: add a top-level 'kind' key "
                f"({', '.join(sorted(CONFIG_KINDS))}) or put the file in a folder named "
                f"{', '.join(sorted(FOLDER_KINDS))}"
            ]
    if not isinstance(kind, str):
        return None, [f"kind: must be a string (got {_short(kind)})"]
    if expected_kind is not None and kind != expected_kind:
        return None, [f"kind: expected a {expected_kind} config (got {kind!r})"]
    model = CONFIG_KINDS.get(kind)
    if model is None:
        return None, [f"kind: unknown config kind {kind!r} (known: "
                      f"{', '.join(sorted(CONFIG_KINDS))})"]
    try:
        cfg = model.model_validate(data, context={"base_dir": path.parent.resolve()})
    except ValidationError as exc:
        return None, format_validation_error(exc, model)
    return cfg, []


def configs_root() -> Path:
    """The configs folder: ``$IPP_GYM_CONFIGS``, else ``<repo>/configs``."""
    env = os.environ.get("IPP_GYM_CONFIGS")
    return Path(env) if env else Path(__file__).resolve().parents[1] / "configs"


def validate_file(path: str | os.PathLike[str]) -> list[str]:
    """Check one config file; return its problems (empty list = valid). Never raises."""
    p = Path(path)
    try:
        data, errors = _read_yaml(p)
        if errors:
            return errors
        _, errors = _validate_mapping(data, p, None)
        return errors
    except Exception as exc:  # pragma: no cover - a bug here must still not traceback
        return [f"unexpected error while validating: {type(exc).__name__}: {exc}"]


def load_config(path: str | os.PathLike[str], kind: str | None = None) -> BaseModel:
    """Load and validate a config file of any registered kind; raise ConfigError."""
    p = Path(path)
    data, errors = _read_yaml(p)
    cfg = None
    if not errors:
        cfg, errors = _validate_mapping(data, p, kind)
    if errors:
        raise ConfigError(errors, p)
    assert cfg is not None
    return cfg


def list_scenarios() -> list[str]:
    """Names of the scenarios under ``configs_root()/scenarios``."""
    folder = configs_root() / "scenarios"
    if not folder.is_dir():
        return []
    return sorted(p.stem for p in folder.iterdir() if p.suffix in (".yaml", ".yml"))


def load_scenario(name_or_path: str | os.PathLike[str]) -> ScenarioConfig:
    """Load a scenario by name (``configs/scenarios/<name>.yaml``) or by file path."""
    text = str(name_or_path)
    is_path = (isinstance(name_or_path, os.PathLike) or text.endswith((".yaml", ".yml"))
               or os.sep in text or "/" in text)
    if is_path:
        path = Path(name_or_path)
    else:
        folder = configs_root() / "scenarios"
        path = next((folder / f"{text}{ext}" for ext in (".yaml", ".yml")
                     if (folder / f"{text}{ext}").is_file()), folder / f"{text}.yaml")
        if not path.is_file():
            names = list_scenarios()
            raise ConfigError([f"unknown scenario {text!r}; available: "
                               f"{', '.join(names) if names else '(none in ' + str(folder) + ')'}"])
    cfg = load_config(path, kind="scenario")
    assert isinstance(cfg, ScenarioConfig)
    return cfg


def _expand_dotted(d: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in d.items():
        if isinstance(value, Mapping):
            value = _expand_dotted(value)
        if isinstance(key, str) and "." in key:
            head, rest = key.split(".", 1)
            value, key = {rest: value}, head
            value = _expand_dotted(value)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _deep_merge(base: Any, over: Any) -> Any:
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        merged = dict(base)
        for k, v in over.items():
            merged[k] = _deep_merge(base[k], v) if k in base else v
        return merged
    return over


def with_overrides(cfg: ScenarioConfig, overrides: Mapping[str, Any]) -> ScenarioConfig:
    """A copy of ``cfg`` with ``overrides`` deep-merged in, re-validated.

    Nested mappings merge; lists and scalars replace. Keys may also be dotted
    (``{"flight.budget_s": 250}``). A relative ``truth_file`` resolves against the
    current directory. Raises ConfigError naming each bad field.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError([f"overrides must be a mapping (got {type(overrides).__name__})"])
    model = type(cfg)
    merged = _deep_merge(cfg.model_dump(), _expand_dotted(overrides))
    try:
        return model.model_validate(merged, context={"base_dir": Path.cwd()})
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, model)) from None


def dump_yaml(cfg: BaseModel) -> str:
    """The config as YAML (with its ``kind``) that loads back to an equal config."""
    kind = next((k for k, m in CONFIG_KINDS.items() if isinstance(cfg, m)), None)
    data = cfg.model_dump(mode="json")
    if kind is not None:
        data = {"kind": kind, **data}
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)

