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
from typing import Annotated, Any, Callable, Literal, Sequence

import numpy as np
from pydantic import Field, model_validator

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
    "ObjectDetector",
    "ObjectSensor",
    "box_coverage",
    "SENSOR_TYPES",
    "simulated_sensor",
    "per_cell_sensor",
    "object_sensor",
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

    def measure(self, shot: Shot, truth: np.ndarray, rng: np.random.Generator,
                targets: "Sequence[np.ndarray] | None" = None) -> Measurement:
        """Simulate the readings of ``shot`` against the ground truth (n,) in [0, 1], cell by
        cell (the per-cell model; ``targets``, each target's flat cells, is for sensors that
        see objects, :class:`ObjectSensor`: this one reads the truth raster alone)."""
        t = np.asarray(truth, dtype=float)[shot.cells]
        if self.measurement == "detections":
            a, b = self.drawing_model.forward_rates(shot.height)
            p = t * a + (1.0 - t) * b
            values = np.where(rng.random(t.shape) < p, 1.0, float(self.miss_reading))
        else:
            sd = np.sqrt(self.noise.variance(shot.height))
            values = t + sd * rng.standard_normal(t.shape)
        return Measurement(shot.cells, values, shot.height, noise=self.noise, classifier=self.classifier)


# --------------------------------------------------------------------------- object-level detector

#: how the chapter-3 F1 curve becomes a recall (:attr:`ObjectDetector.recall_from_f1`)
RecallFromF1 = Literal["precision_one", "equal"]
#: the released code's size filter: a box wider or longer than this on the ground is a
#: "giant" and is dropped (tmplanner_continuous/src/grid_map.cpp, ``GridMap::removeGiants``:
#: ``rect_width > 3 || rect_height > 3``)
GIANT_SIDE_M = 3.0
#: the released code's person, a 0.75 m × 2 m strip (grid_map.cpp ``addHumanToGroundTruth``):
#: the size of a false box where a scenario has no targets to take it from
RELEASED_PERSON_M = (0.75, 2.0)


class ObjectDetector(StrictModel):
    """The object-level model of the thesis's YOLO (the ``sensor.objects`` section of a
    scenario; :class:`ObjectSensor` draws from it).

    The thesis's detector works per object, not per cell: YOLO draws a box around a person
    (true detections "near perfect", l. 745), a size filter drops the giant false boxes
    (Fig. 3.12, "the majority of false positive human detections"), the box's pixels read 1
    and the others 12/255, and a cell reads the mean of its pixels (the released code's
    ``updateMapFromImage``). Its performance falls with height as *misses* ("fails to
    classify the humans correctly in an image taken from beyond a particular height",
    l. 779). The model:

    * **F1 curve** (Fig. 3.13 as 3.13's fit): F(h) = ``f1_peak`` · g(h) · s(h), with
      g(h) = exp(−½((h − h_opt)/σ)²) (``h_opt_m`` 10, ``sigma_m`` 10: l. 868) and the
      saturation factor s(h) = clip((h_sat − h)/``saturation_ramp_m``, 0, 1) (``h_sat_m`` 20:
      l. 868), so nothing is detected from h_sat up and the cut is continuous (a ramp of 0
      is the hard cut: s = 1 below h_sat, 0 from it).
    * **Recall** R(h) from F(h): ``precision_one`` (default) R = F/(2 − F), the F1 of a
      detector whose every box is a person (precision 1: the size filter removed the false
      boxes, the decline is misses); ``equal`` R = F (precision = recall).
    * **A person in view** (its cells in the occlusion-aware footprint of Alg. 1, at least
      ``min_visible_fraction`` of them: a person half hidden behind a wall or half outside
      the frame is seen with that share or more) is detected with probability R(h): a box of
      the person's ground size (the bounding box of its cells) shifted by
      N(0, ``localisation_std_m``²) in x and in y.
    * **False boxes**: Poisson(``false_boxes_per_image`` · s(h)) person-sized boxes a picture
      (``false_box_size_m``; null: the scenario's median target size), centred uniformly on
      the visible footprint, long side along x or y with equal chance. The rate does not grow
      with the footprint (the size filter works per box). With ``size_filter: false`` also
      Poisson(``giant_boxes_per_image`` · s(h)) giant boxes, sides uniform in
      ``giant_size_m`` (larger than the filter's 3 m): the thesis's poor-sensor run
      (Fig. 5.12, l. 1534).
    * **Readings** the released code's way: a cell in the footprint reads
      ``miss + (1 − miss) · c``, where c is the share of its pixels inside any box
      (``pixels_per_cell``² sample points per cell) and ``miss`` the sensor's
      ``miss_reading`` (12/255 for the GP scenarios).
    """

    f1_peak: float = Field(0.95, gt=0, le=1, description="F1 at h_opt (Fig. 3.13's peak; 3.13's P_max)")
    h_opt_m: float = Field(10.0, description="height of best F1 (Fig. 3.13; thesis.txt l. 868)")
    sigma_m: float = Field(10.0, gt=0, description="width of the F1 curve (sigma_1 of 3.13; l. 868)")
    h_sat_m: float = Field(20.0, gt=0, description="saturation height: nothing is detected from here up (l. 868)")
    saturation_ramp_m: float = Field(
        1.0, ge=0, description="the F1 curve falls linearly to 0 over this band below h_sat_m (0: a hard cut)")
    recall_from_f1: RecallFromF1 = Field(
        "precision_one", description="precision_one: R = F/(2 - F) (every box a person); equal: R = F")
    min_visible_fraction: float = Field(
        0.5, gt=0, le=1, description="share of a person's cells that must be in the visible footprint to be seen")
    localisation_std_m: float = Field(0.15, ge=0, description="std of a true box's offset in x and in y [m]")
    false_boxes_per_image: float = Field(0.05, ge=0, description="mean person-sized false boxes per picture")
    false_box_size_m: tuple[PositiveFloat, PositiveFloat] | None = Field(
        None, description="a false box's ground size [m]; null: the scenario's median target size "
                          "(0.75 x 2 m, the released code's person, without targets)")
    size_filter: bool = Field(True, description="the released code's removeGiants (boxes over 3 m dropped)")
    giant_boxes_per_image: float = Field(
        0.5, ge=0, description="mean giant false boxes per picture when size_filter is false")
    giant_size_m: tuple[PositiveFloat, PositiveFloat] = Field(
        (4.0, 10.0), description="range of a giant box's sides [m] (above the filter's 3 m)")
    pixels_per_cell: int = Field(8, ge=1, le=64, description="sample points along a cell's side for its reading")

    @model_validator(mode="after")
    def _ranges(self) -> "ObjectDetector":
        lo, hi = self.giant_size_m
        if lo > hi:
            raise ValueError(f"giant_size_m: the first side bound {lo} must be <= the second {hi}")
        return self

    def saturation(self, h):
        """s(h): 1 well below h_sat, 0 from h_sat up, linear over the ramp between."""
        h = np.asarray(h, dtype=float)
        if self.saturation_ramp_m == 0:
            return np.where(h < self.h_sat_m, 1.0, 0.0)
        return np.clip((self.h_sat_m - h) / self.saturation_ramp_m, 0.0, 1.0)

    def f1(self, h):
        """F(h): the modelled F1 curve (Fig. 3.13 as its fit), 0 from h_sat up."""
        h = np.asarray(h, dtype=float)
        z = (h - self.h_opt_m) / self.sigma_m
        return self.f1_peak * np.exp(-0.5 * z * z) * self.saturation(h)

    def recall(self, h):
        """R(h): the chance a person in view is detected."""
        f = self.f1(h)
        return f / (2.0 - f) if self.recall_from_f1 == "precision_one" else f

    def false_rate(self, h) -> float:
        """Mean person-sized false boxes in a picture taken at ``h``."""
        return float(self.false_boxes_per_image * self.saturation(h))

    def giant_rate(self, h) -> float:
        """Mean giant false boxes in a picture at ``h`` (0 with the size filter on)."""
        return 0.0 if self.size_filter else float(self.giant_boxes_per_image * self.saturation(h))


def _target_box(grid: Grid, cells: np.ndarray) -> np.ndarray:
    """The ground box (x0, y0, x1, y1) of a target: the bounding box of its cells."""
    c = grid.centers[cells]
    half = grid.resolution / 2
    return np.array([c[:, 0].min() - half, c[:, 1].min() - half, c[:, 0].max() + half, c[:, 1].max() + half])


def box_coverage(grid: Grid, boxes: np.ndarray, pixels: int) -> tuple[np.ndarray, np.ndarray]:
    """The share of each cell's pixels inside any of ``boxes`` ((k, 4) rows x0, y0, x1, y1
    [m]): every cell is sampled at ``pixels`` × ``pixels`` points (the pixel centres of a
    cell-sized patch), a point inside a box (closed on its low sides, open on its high ones)
    is a box pixel, and overlapping boxes count once (the released code marks a pixel once,
    whatever box it lies in). Returns (cells, share) for the cells any box touches, cells
    sorted."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    if not len(boxes):
        return np.zeros(0, dtype=np.intp), np.zeros(0)
    r, p = grid.resolution, int(pixels)
    offs = (np.arange(p) + 0.5) / p * r
    idx, masks = [], []
    for x0, y0, x1, y1 in boxes:
        ix0 = max(int(math.floor((x0 - grid.x_min) / r)), 0)
        ix1 = min(int(math.ceil((x1 - grid.x_min) / r)) - 1, grid.nx - 1)
        iy0 = max(int(math.floor((y0 - grid.y_min) / r)), 0)
        iy1 = min(int(math.ceil((y1 - grid.y_min) / r)) - 1, grid.ny - 1)
        if ix1 < ix0 or iy1 < iy0:
            continue
        ix, iy = np.arange(ix0, ix1 + 1), np.arange(iy0, iy1 + 1)
        px = grid.x_min + ix[:, None] * r + offs          # (nbx, p) sample x of each column's pixels
        py = grid.y_min + iy[:, None] * r + offs          # (nby, p)
        inx = (px >= x0) & (px < x1)
        iny = (py >= y0) & (py < y1)
        m = iny[:, None, :, None] & inx[None, :, None, :]   # (nby, nbx, p, p)
        idx.append((iy[:, None] * grid.nx + ix[None, :]).ravel())
        masks.append(m.reshape(-1, p, p))
    if not idx:
        return np.zeros(0, dtype=np.intp), np.zeros(0)
    idx_all, masks_all = np.concatenate(idx), np.concatenate(masks)
    order = np.argsort(idx_all, kind="stable")
    idx_all, masks_all = idx_all[order], masks_all[order]
    cells, starts = np.unique(idx_all, return_index=True)
    union = np.logical_or.reduceat(masks_all, starts, axis=0)
    share = union.reshape(len(cells), -1).mean(axis=1)
    keep = share > 0
    return cells[keep], share[keep]


@dataclass(frozen=True)
class ObjectSensor(Sensor):
    """A camera whose detector sees objects (:class:`ObjectDetector`): ``sensor.type:
    objects``, the default truth side of every scenario with binary detections.

    It needs each target's cells (``measure(..., targets=instance.target_cells)``; without
    them the connected regions of truth ≥ 0.5 are the targets) and a shot from
    :meth:`Sensor.shot` (which carries the grid). The maps still fuse with their own models
    (``noise``, ``classifier``): what the detector does and what the map assumes differ on
    purpose, as they did in the thesis (YOLO against the chapter-6 models).
    """

    objects: ObjectDetector = ObjectDetector()

    def boxes(self, shot: Shot, rng: np.random.Generator, targets: Sequence[np.ndarray]) -> np.ndarray:
        """The boxes the detector reports for ``shot`` ((k, 4) rows x0, y0, x1, y1 [m]),
        after the size filter: true boxes of the persons seen, then false ones. The draws,
        in order: one uniform per person in view, two normals per detected person, the
        false-box count and each false box's cell, offset and orientation, then (filter off)
        the giant boxes'."""
        det, grid, h = self.objects, shot.grid, shot.height
        cells = shot.cells
        out = []
        rec = float(det.recall(h))
        seen, sizes = _cells_seen(cells, targets, grid.n) if cells.size else ((), ())
        for k, tc in enumerate(targets if cells.size else ()):
            if not sizes[k] or seen[k] < det.min_visible_fraction * sizes[k]:
                continue
            tc = np.asarray(tc)
            if rng.random() < rec:
                box = _target_box(grid, tc)
                if det.localisation_std_m > 0:
                    box = box + np.tile(rng.normal(0.0, det.localisation_std_m, 2), 2)
                out.append(box)
        if cells.size:
            # the size only when a false box is drawn (rarely: the median is no draw, the bits are the same)
            out += _random_boxes(grid, cells, rng, det.false_rate(h),
                                 lambda: np.asarray(det.false_box_size_m if det.false_box_size_m is not None
                                                    else _median_size(grid, targets), dtype=float))
            if not det.size_filter:
                lo, hi = det.giant_size_m
                out += _random_boxes(grid, cells, rng, det.giant_rate(h), lambda: rng.uniform(lo, hi, 2))
        return np.asarray(out, dtype=float).reshape(-1, 4)

    def measure(self, shot: Shot, truth: np.ndarray, rng: np.random.Generator,
                targets: Sequence[np.ndarray] | None = None) -> Measurement:
        """The readings of ``shot``: the cells of the detector's boxes (:meth:`boxes`) read
        the released code's way, every other cell in view ``miss_reading``."""
        if shot.grid is None:
            raise ValueError("ObjectSensor.measure needs a shot from Sensor.shot(pose, grid, world, exclude) "
                             "(it carries the grid the boxes are projected onto)")
        if self.measurement != "detections":
            raise ValueError(f"ObjectSensor draws detections; measurement {self.measurement!r} needs sensor.type per_cell")
        grid = shot.grid
        if targets is None:
            targets = _truth_components(grid, np.asarray(truth, dtype=float))
        boxes = self.boxes(shot, rng, targets)
        miss = float(self.miss_reading)
        values = np.full(shot.cells.shape, miss)
        if len(boxes) and shot.cells.size:
            bc, share = box_coverage(grid, boxes, self.objects.pixels_per_cell)
            pos = np.searchsorted(shot.cells, bc)
            ok = (pos < shot.cells.size) & (shot.cells[np.minimum(pos, shot.cells.size - 1)] == bc)
            values[pos[ok]] = miss + (1.0 - miss) * share[ok]
        return Measurement(shot.cells, values, shot.height, noise=self.noise, classifier=self.classifier)


def _cells_seen(cells: np.ndarray, targets: Sequence[np.ndarray], n: int) -> tuple[list[int], list[int]]:
    """For each target, how many of its cells are among ``cells`` (a shot's cells, indices
    into a field of ``n``), and its cell count: one pass over all targets' cells at once."""
    arrs = [np.asarray(tc).reshape(-1) for tc in targets]
    sizes = [a.size for a in arrs]
    if not sum(sizes):
        return [0] * len(arrs), sizes
    in_view = np.zeros(n, dtype=bool)
    in_view[cells] = True
    ends = np.cumsum(sizes)
    hits = np.concatenate(([0], np.cumsum(in_view[np.concatenate(arrs)])))
    return (hits[ends] - hits[ends - sizes]).tolist(), sizes


def _random_boxes(grid: Grid, cells: np.ndarray, rng: np.random.Generator, rate: float, size) -> list:
    """Poisson(``rate``) boxes of ``size()`` [m] centred uniformly on the cells ``cells``,
    the first side along x or y with equal chance."""
    out = []
    for _ in range(int(rng.poisson(rate)) if rate > 0 else 0):
        c = grid.centers[cells[int(rng.integers(cells.size))]] + rng.uniform(-0.5, 0.5, 2) * grid.resolution
        w, l = (float(v) for v in size())
        if rng.random() < 0.5:
            w, l = l, w
        out.append(np.array([c[0] - w / 2, c[1] - l / 2, c[0] + w / 2, c[1] + l / 2]))
    return out


def _median_size(grid: Grid, targets: Sequence[np.ndarray]) -> tuple[float, float]:
    """The median ground size (short side, long side) of ``targets``; the released code's
    person without targets."""
    sizes = [np.sort(np.diff(_target_box(grid, np.asarray(t)).reshape(2, 2), axis=0).ravel())
             for t in targets if len(t)]
    return tuple(np.median(sizes, axis=0)) if sizes else RELEASED_PERSON_M


def _truth_components(grid: Grid, truth: np.ndarray) -> list[np.ndarray]:
    """The connected regions (4-neighbour) of truth ≥ 0.5: the targets of a truth raster."""
    from scipy import ndimage

    labels, count = ndimage.label(grid.to_image(truth >= 0.5))
    flat = labels.ravel()
    return [np.flatnonzero(flat == k) for k in range(1, count + 1)]


#: sensor builders by the name a scenario's ``sensor.type`` gives: ``builder(sensor_config)
#: -> Sensor``, where ``sensor_config`` is the scenario's ``sensor`` section
SENSOR_TYPES: Registry[Callable[[Any], Sensor]] = Registry("sensor type")


def per_cell_sensor(cfg) -> Sensor:
    """``sensor.type: per_cell``: every cell in view drawn on its own from the models
    (detections from ``detection_model``'s forward rates, or the truth plus Gaussian noise):
    the model of the chapter-6 runs before the object-level detector, kept for sensitivity
    runs and for continuous sensors. ``simulated`` is its former name."""
    return Sensor(camera=Camera(tuple(float(a) for a in cfg.fov_deg)), noise=cfg.noise, classifier=cfg.classifier,
                  measurement=cfg.measurement, frequency_hz=cfg.frequency_hz,
                  detection_model=cfg.detection_model, miss_reading=cfg.miss_reading)


def object_sensor(cfg) -> ObjectSensor:
    """``sensor.type: objects``: the object-level detector (:class:`ObjectDetector`), the
    default of every scenario with binary detections."""
    return ObjectSensor(camera=Camera(tuple(float(a) for a in cfg.fov_deg)), noise=cfg.noise,
                        classifier=cfg.classifier, measurement=cfg.measurement, frequency_hz=cfg.frequency_hz,
                        detection_model=cfg.detection_model, miss_reading=cfg.miss_reading, objects=cfg.objects)


#: the former name of ``per_cell`` (configs written before the object-level detector)
simulated_sensor = per_cell_sensor

SENSOR_TYPES.register("objects", object_sensor)
SENSOR_TYPES.register("per_cell", per_cell_sensor)
SENSOR_TYPES.register("simulated", per_cell_sensor)
