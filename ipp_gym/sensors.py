"""The downward camera, its height-dependent models and simulated measurements.

Thesis 3.4 and 4.1.

* :class:`Camera` — the footprint of a nadir camera with FoV angles (θx, θy): at height h
  it covers a rectangle of 2h·tan(θx/2) × 2h·tan(θy/2) centred under the UAV (the first
  angle spans the world x axis, the second y; the UAV holds its yaw constant, ch. 7).
* :class:`GaussianNoise` — σ²(h) = A(1 − e^(−Bh)) (3.9): the measurement variance the GP
  map fuses readings with.
* :class:`InverseSensorModel` — the classifier's P(target | z, h) (3.13, 3.14; 7.1–7.2 is
  the same form): what the occupancy map fuses.
* Two models per sensor: the **detection model** the simulated readings are drawn from
  (the truth side: what camera and detector really do) and the **classifier** / noise
  model the map fuses with and the planner predicts with. By default the chapter-6
  scenarios simulate the chapter-3 fit of YOLO (:data:`YOLO_FIT`, Fig. 3.14) and the
  occupancy grid fuses with the chapter-6 inverse model, as the thesis ran them: its
  detector was YOLO in Gazebo, its maps the models chapter 6 states. A scenario may set
  them equal (``detection_model: null``) or apart on purpose (a mis-specified map).
* Forward model for simulation. The map uses the inverse model, derived (in the thesis's
  code) against an uninformed prior of 0.5. A simulator needs the forward rates
  a(h) = P(z=1 | target, h) and b(h) = P(z=1 | no target, h). Bayes' rule under the 0.5
  prior gives p1 = a / (a + b) and p0 = (1 − a) / (2 − a − b) with p1 = P(t | z=1, h),
  p0 = P(t | z=0, h). Solving the pair:

      a = p1 (1 − 2 p0) / (p1 − p0),     b = (1 − p1)(1 − 2 p0) / (p1 − p0).

  Both lie in [0, 1] exactly when p1 ≥ 1/2 ≥ p0 (and p1 > p0); the scenario validator
  rejects a classifier that leaves this range inside the flight band (the rule is written
  once, :meth:`InverseSensorModel.forward_model_problem`). At the thesis's
  ch. 6 optimum (p1 = 0.95, p0 = 0.2) this gives a = 0.76, b = 0.04. Above h_sat the inverse
  model is 0.5 either way: the classifier is blind there and we take a = b = 0 (it never
  fires), which the inverse model cannot tell from any other a = b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Annotated, Any, Callable, Literal

import numpy as np
from pydantic import Field

from ipp_gym._numpy import clip
from ipp_gym.configio import FovAngle, PositiveFloat, StrictModel, check
from ipp_gym.grid import Grid
from ipp_gym.registry import Registry
from ipp_gym.world import World

__all__ = [
    "Camera",
    "GaussianNoise",
    "InverseSensorModel",
    "Shot",
    "Measurement",
    "Sensor",
    "SENSOR_TYPES",
    "simulated_sensor",
    "YOLO_FIT",
    "RELEASED_MISS_READING",
]


#: how readings are simulated (a scenario's ``sensor.measurement``)
MeasurementKind = Literal["detections", "gaussian"]
#: the reading of a cell without a detection: in [0, 0.5) (an occupancy grid reads > 0.5 as a detection)
MissReading = Annotated[float, Field(ge=0.0, lt=0.5)]


@dataclass(frozen=True)
class Shot:
    """A predicted look: which cells a picture would cover, from what height [m], and what
    fusing it needs.

    ``pose`` is the (3,) camera position it was taken from, when known. ``noise`` and
    ``classifier`` are the models of the sensor that takes it (σ²(h) for a GP, the inverse
    model for an occupancy grid): :meth:`Sensor.shot` sets them, so a map fuses a look with
    its own sensor's models and is never handed them on the side. ``world``, ``grid`` and
    ``exclude`` say where it was predicted (a rendering camera takes the real picture there).
    A hand-made ``Shot(cells, height)`` carries none of them; a map then uses its default
    models (see :class:`~ipp_gym.maps.GaussianProcessMap`).
    """

    cells: np.ndarray
    height: float
    pose: np.ndarray | None = None
    noise: "GaussianNoise | None" = field(default=None, compare=False, repr=False)
    classifier: "InverseSensorModel | None" = field(default=None, compare=False, repr=False)
    world: World | None = field(default=None, compare=False, repr=False)
    grid: Grid | None = field(default=None, compare=False, repr=False)
    exclude: np.ndarray | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Measurement:
    """A look with its readings: ``values[i]`` is the reading of cell ``cells[i]``, taken
    from ``height`` by a sensor with the models ``noise`` and ``classifier`` (see
    :class:`Shot`)."""

    cells: np.ndarray
    values: np.ndarray
    height: float
    noise: "GaussianNoise | None" = field(default=None, compare=False, repr=False)
    classifier: "InverseSensorModel | None" = field(default=None, compare=False, repr=False)

    @property
    def shot(self) -> Shot:
        """This measurement's look without its values (its cells, height and models): what
        a map's predicted update (:meth:`~ipp_gym.maps.GaussianProcessMap.predicted`) takes."""
        return Shot(self.cells, self.height, noise=self.noise, classifier=self.classifier)


@dataclass(frozen=True)
class Camera:
    """A nadir camera.

    Attributes:
        fov_deg: (θx, θy) full field-of-view angles [deg], each in (0, 180).
    """

    fov_deg: tuple[float, float] = (45.0, 60.0)

    def __post_init__(self) -> None:
        check(tuple(self.fov_deg), tuple[FovAngle, FovAngle], "Camera.fov_deg")

    @cached_property
    def _tan_half(self) -> tuple:
        """tan(θ/2) of each field-of-view angle, once per camera."""
        tx, ty = np.tan(np.deg2rad(np.asarray(self.fov_deg, dtype=float)) / 2)
        return tx, ty

    def half_extent(self, height: float) -> tuple[float, float]:
        """Half widths (along x, along y) of the footprint at ``height`` [m]."""
        tx, ty = self._tan_half
        h = max(float(height), 0.0)
        return h * tx, h * ty

    def footprint(self, pose: np.ndarray, grid: Grid, world: World | None = None,
                  exclude: np.ndarray | None = None) -> np.ndarray:
        """Cells seen from ``pose``: centres inside the footprint, visible, not under an obstacle.

        Args:
            pose: (x, y, z) camera position [m]; z is the height above the ground.
            grid: the field.
            world: obstacles that hide cells (line of sight, Alg. 1); None sees everything.
            exclude: optional bool mask (n,) of cells never measured (under buildings).

        Returns:
            Sorted flat cell indices.
        """
        p = np.asarray(pose, dtype=float).reshape(3)
        hx, hy = self.half_extent(p[2])
        cells = grid.cells_in_rect((p[0] - hx, p[1] - hy), (p[0] + hx, p[1] + hy))
        if exclude is not None and cells.size:
            cells = cells[~exclude[cells]]
        if world is not None and cells.size:
            vis = world.line_of_sight(p, grid.centers3d[cells])
            cells = cells[vis]
        return cells


class GaussianNoise(StrictModel):
    """Height-dependent measurement variance σ²(h) = a(1 − e^(−b·h)) (thesis 3.9).

    The same model is the ``sensor.noise`` section of a scenario (one name per parameter
    from YAML to runtime).
    """

    a: float = Field(1.0, gt=0, description="A of 3.9: the variance approached high up")
    b: float = Field(0.05, gt=0, description="B of 3.9 [1/m]: how fast it rises with height")

    def variance(self, height) -> np.ndarray | float:
        h = np.maximum(np.asarray(height, dtype=float), 0.0)
        v = self.a * (1.0 - np.exp(-self.b * h))
        # A reading taken at h = 0 would be noise-free; keep S positive definite.
        return np.maximum(v, 1e-9) if np.ndim(v) else float(max(v, 1e-9))


class InverseSensorModel(StrictModel):
    """The classifier's height-dependent inverse model (3.13, 3.14).

    P(t | z=1, h) = p_max · g(h) and P(t | z=0, h) = 1 − (1 − p_min) · g(h) for h < h_sat_m,
    both 0.5 (no information) above, with g(h) = exp(−½((h − h_opt_m)/sigma_m)²). The same
    model is the ``sensor.classifier`` section of a scenario.

    Chapter 6 prints "P_min = 0.8" for its runs: that is the factor (1 − P_min) of 3.14
    (the released code uses 1 − 0.8·g), so the ch. 6 model is ``p_min = 0.2`` here (see
    design.md, "Where the text and its released code differ"). Likewise the factor 0.7 of
    eq. 7.2 means ``p_min = 0.3``.
    """

    p_max: float = Field(0.95, ge=0, le=1, description="peak of P(target | detection)")
    p_min: float = Field(
        0.2, ge=0, le=1, description="lowest P(target | no detection); 3.14's factor is (1 - p_min). "
                                     "Chapter 6's printed 'P_min = 0.8' is that factor: p_min = 0.2")
    h_opt_m: float = Field(15.0, description="height of best detector performance")
    sigma_m: float = Field(20.0, gt=0, description="width of the performance curve")
    h_sat_m: float = Field(25.5, gt=0, description="saturation height: no information above")

    def _g(self, h):
        """g(h) for a float array or a float64 scalar (the callers convert ``h``)."""
        z = (h - self.h_opt_m) / self.sigma_m
        return np.exp(-0.5 * (z * z))  # z * z: what ``z ** 2`` computes for an array

    def _p1p0_at(self, h: float) -> tuple:
        """``(p1, p0)`` at one height: :meth:`p_target_given_detection` and
        :meth:`p_target_given_miss` in numpy float64 scalars (C doubles, the same exp
        ufunc): the same bits as the array methods (tested), at a tenth of their cost."""
        h = np.float64(h)
        if not h < self.h_sat_m:
            return 0.5, 0.5
        g = self._g(h)
        return self.p_max * g, 1.0 - (1.0 - self.p_min) * g

    def p_target_given_detection(self, h):
        h = np.asarray(h, dtype=float)
        return np.where(h < self.h_sat_m, self.p_max * self._g(h), 0.5)

    def p_target_given_miss(self, h):
        h = np.asarray(h, dtype=float)
        return np.where(h < self.h_sat_m, 1.0 - (1.0 - self.p_min) * self._g(h), 0.5)

    def _forward_rule(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """p1, p0, blind and bad at heights ``h``: the one place the rule is written. A forward
        model exists where the classifier is blind (h ≥ h_sat_m, or p1 = p0: a = b = 0) or
        p1 ≥ ½ ≥ p0 with p1 > p0 (see the module docstring)."""
        h = np.asarray(h, dtype=float)
        g = self._g(h)  # once for both: the same operations as the two public methods
        below = h < self.h_sat_m
        p1 = np.where(below, self.p_max * g, 0.5)
        p0 = np.where(below, 1.0 - (1.0 - self.p_min) * g, 0.5)
        blind = (h >= self.h_sat_m) | _isclose(p1, p0)
        bad = ~blind & ((p1 < 0.5) | (p0 > 0.5) | (p1 <= p0))
        return p1, p0, blind, bad

    def forward_model_problem(self, heights) -> str | None:
        """Why no forward model exists at some of ``heights`` (the first such height, with
        its p1 and p0), or None when one exists at all of them."""
        h = np.atleast_1d(np.asarray(heights, dtype=float))
        p1, p0, _, bad = self._forward_rule(h)
        if not bad.any():
            return None
        k = int(np.argmax(bad))
        why = []
        if p1[k] < 0.5 or p1[k] <= p0[k]:
            why.append(f"P(t|z=1,h) = p_max g(h) = {p1[k]:.4g} must be >= 0.5 (and above P(t|z=0,h))")
        if p0[k] > 0.5:
            why.append(f"P(t|z=0,h) = 1 - (1 - p_min) g(h) = {p0[k]:.4g} must be <= 0.5")
        return f"admits no forward model at h = {h[k]:.4g} m: " + "; ".join(why)

    def forward_rates(self, h) -> tuple[np.ndarray, np.ndarray]:
        """(a, b) = (P(z=1 | target, h), P(z=1 | no target, h)); see the module docstring.

        Raises:
            ValueError: where the inverse model admits no forward model (p1 < ½ or p0 > ½).
        """
        h = np.asarray(h, dtype=float)
        if h.ndim == 0:
            return self._forward_rates_at(h)
        p1, p0, blind, bad = self._forward_rule(h)
        if bad.any():
            raise ValueError(f"classifier model {self.forward_model_problem(h)}")
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = (1.0 - 2.0 * p0) / (p1 - p0)
            a = np.where(blind, 0.0, p1 * scale)
            b = np.where(blind, 0.0, (1.0 - p1) * scale)
        return clip(a, 0.0, 1.0), clip(b, 0.0, 1.0)

    def _forward_rates_at(self, h: np.ndarray) -> tuple:
        """:meth:`forward_rates` at one height (``h`` 0-d), in float64 scalars: the rule of
        :meth:`_forward_rule` and the rates, operation for operation (tested bit for bit)."""
        p1, p0 = self._p1p0_at(h)
        close = (abs(p1 - p0) <= 1e-08 + 1e-05 * abs(p0) and math.isfinite(p0)) or p1 == p0  # _isclose
        blind = not h < self.h_sat_m or close
        if not blind and (p1 < 0.5 or p0 > 0.5 or p1 <= p0):
            raise ValueError(f"classifier model {self.forward_model_problem(h)}")
        if blind:
            return np.float64(0.0), np.float64(0.0)
        scale = (1.0 - 2.0 * p0) / (p1 - p0)
        a, b = p1 * scale, (1.0 - p1) * scale
        # clipped to [0, 1] as the array path: here x is never NaN (p1 > p0)
        return (np.float64(min(a, 1.0) if a > 0.0 else 0.0), np.float64(min(b, 1.0) if b > 0.0 else 0.0))

    def admits_forward_model(self, heights) -> tuple[bool, float | None]:
        """Whether a forward model exists at every height; the first bad height if not."""
        h = np.atleast_1d(np.asarray(heights, dtype=float))
        bad = self._forward_rule(h)[3]
        return (not bool(bad.any()), float(h[bad][0]) if bad.any() else None)


def _isclose(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``numpy.isclose(x, y)`` with its default tolerances (rtol 1e-5, atol 1e-8), the same
    expression numpy evaluates, without its argument handling (it runs at every shot)."""
    return (np.abs(x - y) <= 1e-08 + 1e-05 * np.abs(y)) & np.isfinite(y) | (x == y)


#: The chapter-3 fit of the real detector (YOLO in Gazebo): Fig. 3.13's F1 curve fitted
#: by 3.13-3.14 with P_max 0.95, P_min 0.1, h_opt 10 m, σ 10 m, h_sat 20 m (thesis.txt
#: line 868, "Figure 3.14: Proposed height dependent inverse sensor model for YOLO").
#: What the simulated detector of the chapter-6 scenarios draws from (the truth side).
YOLO_FIT = dict(p_max=0.95, p_min=0.1, h_opt_m=10.0, sigma_m=10.0, h_sat_m=20.0)

#: The released code's reading of a cell without a detection on a GP map: the image
#: channel is filled with (unsigned int)(0.05·255) = 12 and a detection box with 255, and
#: a cell reads the mean of its pixels / 255 (tmplanner_continuous/src/grid_map.cpp,
#: ``GridMap::updateMapFromImage``, sensor_type "human"). A cell wholly outside any box
#: reads 12/255 ≈ 0.047.
RELEASED_MISS_READING = 12.0 / 255.0


@dataclass(frozen=True)
class Sensor:
    """A camera with its models and the way readings are simulated.

    Two models, stated apart (the truth side and the map's side):

    * ``detection_model`` — what the simulated detector really does: the binary readings
      are drawn from its forward rates (None: the same as ``classifier``, a matched model);
    * ``classifier`` and ``noise`` — what the map fuses with and the planner predicts with
      (the OG's inverse model, the GP's σ²(h)). Every :class:`Shot` and
      :class:`Measurement` carries these, never the detection model.

    Attributes:
        camera: the footprint.
        noise: σ²(h) the GP fuses readings with.
        classifier: the inverse model the OG fuses with.
        detection_model: the inverse model whose forward rates the detections are drawn
            from; None = ``classifier``.
        measurement: ``"detections"`` — binary detections d ~ Bernoulli(t·a(h) + (1−t)·b(h))
            for a cell of truth t (what the thesis did with YOLO), read as 1 for a detection
            and ``miss_reading`` otherwise; ``"gaussian"`` — the truth plus N(0, σ²(h)) (a
            continuous sensor such as the colour detector).
        miss_reading: the reading of a cell without a detection (0 = binary readings; the
            released code's GP runs read 12/255, :data:`RELEASED_MISS_READING`). An
            occupancy grid thresholds readings at 0.5, so it must stay below that.
        frequency_hz: shots per second.
    """

    camera: Camera = Camera()
    noise: GaussianNoise = GaussianNoise()
    classifier: InverseSensorModel = InverseSensorModel()
    measurement: str = "detections"
    frequency_hz: float = 0.15
    detection_model: InverseSensorModel | None = None
    miss_reading: float = 0.0

    def __post_init__(self) -> None:
        check(self.measurement, MeasurementKind, "Sensor.measurement")
        check(self.frequency_hz, PositiveFloat, "Sensor.frequency_hz")
        check(self.miss_reading, MissReading, "Sensor.miss_reading")

    @property
    def drawing_model(self) -> InverseSensorModel:
        """The model the simulated detections are drawn from (the truth side)."""
        return self.classifier if self.detection_model is None else self.detection_model

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def shot(self, pose: np.ndarray, grid: Grid, world: World | None = None,
             exclude: np.ndarray | None = None) -> Shot:
        """The predicted look from ``pose``: its cells, carrying this sensor's models and
        where it was predicted (no readings: :meth:`measure` draws those).

        Args:
            pose: (3,) camera position [m]; the footprint grows with its height (thesis 3.2).
            grid: the field's cells.
            world: the obstacles that block the view (line of sight, Alg. 1); None sees
                through everything.
            exclude: bool (n,) cells never seen (under buildings: the env's obstacle mask).

        Returns:
            A :class:`Shot`: ``cells`` (sorted indices seen), ``height`` [m], the noise and
            classifier models of this sensor, and the pose. ``len(shot.cells)`` is what a
            GP update costs, O(n · len²)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        return Shot(self.camera.footprint(p, grid, world, exclude), float(p[2]), pose=p.copy(),
                    noise=self.noise, classifier=self.classifier, world=world, grid=grid, exclude=exclude)

    def measure(self, shot: Shot, truth: np.ndarray, rng: np.random.Generator) -> Measurement:
        """Simulate the readings of ``shot`` against the ground truth (n,) in [0, 1]."""
        t = np.asarray(truth, dtype=float)[shot.cells]
        if self.measurement == "detections":
            a, b = self.drawing_model.forward_rates(shot.height)
            p = t * a + (1.0 - t) * b
            values = np.where(rng.random(t.shape) < p, 1.0, float(self.miss_reading))
        else:
            sd = np.sqrt(self.noise.variance(shot.height))
            values = t + sd * rng.standard_normal(t.shape)
        return Measurement(shot.cells, values, shot.height, noise=self.noise, classifier=self.classifier)


#: sensor builders by the name a scenario's ``sensor.type`` gives: ``builder(sensor_config)
#: -> Sensor``, where ``sensor_config`` is the scenario's ``sensor`` section
SENSOR_TYPES: Registry[Callable[[Any], Sensor]] = Registry("sensor type")


def simulated_sensor(cfg) -> Sensor:
    """``sensor.type: simulated``: readings drawn from the models (thesis ch. 6)."""
    return Sensor(camera=Camera(tuple(float(a) for a in cfg.fov_deg)), noise=cfg.noise, classifier=cfg.classifier,
                  measurement=cfg.measurement, frequency_hz=cfg.frequency_hz,
                  detection_model=cfg.detection_model, miss_reading=cfg.miss_reading)


SENSOR_TYPES.register("simulated", simulated_sensor)
