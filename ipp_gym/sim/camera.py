"""A camera that sees: rendered nadir images, OpenCV detection, pixel consensus (4.1).

:class:`CameraSensor` fits wherever :class:`ipp_gym.sensors.Sensor` does (it is one: same
``shot``, ``measure``, ``camera``, ``noise``, ``classifier``, ``frequency_hz``).

* ``shot(pose, grid, world, exclude)`` — the *predicted* look, what planners call many
  times: no rendering. The pinhole model gives the ground point of every pixel of an
  unobstructed flat field; a cell qualifies when at least ``pixel_consensus`` pixels fall
  in it (counted exactly, rows × columns, since a nadir pinhole's pixels lie on a lattice),
  when it is not under a building, and when its centre is in line of sight (the World's
  distance field, or pybullet rays with ``visibility="ray_test"``).
* ``measure(shot, truth, rng)`` — the *real* look: render the scene (pybullet TinyRenderer)
  from ``shot.pose``, detect targets with OpenCV, project every pixel to the ground through
  the same pinhole model, drop pixels whose depth says they hit an obstacle instead of the
  ground, bin the rest into cells (the thesis's "hashing" of pixels into cells) and read
  every cell with at least ``pixel_consensus`` ground pixels:

  - ``green`` (Fig. 6.16–6.17): HSV thresholding; the reading is the fraction of green
    pixels in the cell, a continuous value the GP fuses with the noise model σ²(h).
  - ``people``: HSV thresholding of the markers' colour and a morphological opening; the
    reading is 1 when at least ``min_fraction`` of the cell's pixels are marker pixels,
    else 0 (a binary detection, what the thesis's YOLO gave).

  The readings are the detector's, not draws from the noise or classifier models: false
  positives and negatives are whatever the image gives.

The renderer's pixel convention (measured, pybullet 3.2.7): TinyRenderer samples pixel
(column i, row j from the top) at NDC x = 2i/W − 1, y = 1 − 2(j + 1)/H, its lower-left corner
rather than its centre. :class:`PinholeCamera` uses that, so the predicted and the rendered
pixel counts agree exactly on an open field.

The sensor does not know its world when it is built (``scenario.make_sensor`` sees only the
config): each :class:`~ipp_gym.sensors.Shot` that ``shot`` makes carries the world, grid and
exclusion mask it was predicted in, and ``measure`` renders in a scene built (once, then
cached) from them and the truth it is passed. :meth:`CameraSensor.frame` takes them all
explicitly. The module registers the sensor type ``camera`` (:data:`~ipp_gym.sensors.SENSOR_TYPES`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from ipp_gym.configio import check
from ipp_gym.geometry import Bounds
from ipp_gym.grid import Grid
from ipp_gym.sensors import SENSOR_TYPES, Camera, GaussianNoise, InverseSensorModel, Measurement, Sensor, Shot
from ipp_gym.sim import _deps
from ipp_gym.sim.scene import Scene
from ipp_gym.world import World

__all__ = ["PinholeCamera", "Detector", "Frame", "CameraSensor", "detect", "DEFAULT_RESOLUTION_PX", "camera_sensor",
           "detector_measurement_problem"]

#: (columns along world x, rows along world y): QVGA turned so that its long side spans the
#: wider (60°) angle; ground pixels are nearly square (0.72 vs 0.75 aspect).
DEFAULT_RESOLUTION_PX = (240, 320)
#: [m] a pixel whose depth ends farther than this above the ground hit an obstacle.
GROUND_DEPTH_TOL_M = 0.05

#: Detector defaults per type: HSV bounds (OpenCV: H 0–179, S and V 0–255), opening kernel.
DETECTOR_DEFAULTS = {
    "green": {"hsv_lower": (35, 80, 40), "hsv_upper": (85, 255, 255), "opening_px": 0},
    "people": {"hsv_lower": (0, 120, 100), "hsv_upper": (22, 255, 255), "opening_px": 3},
}


@dataclass(frozen=True)
class PinholeCamera:
    """A nadir pinhole camera: image columns along world +x, rows from +y (top) to −y.

    Attributes:
        fov_deg: (θx, θy) full angles [deg] along world x and y.
        resolution_px: (W, H) pixels along x (columns) and y (rows).
        near_m: near clipping plane [m].
    """

    fov_deg: tuple[float, float] = (45.0, 60.0)
    resolution_px: tuple[int, int] = DEFAULT_RESOLUTION_PX
    near_m: float = 0.05

    def __post_init__(self) -> None:
        Camera(tuple(self.fov_deg))  # validates the angles
        w, h = self.resolution_px
        if int(w) != w or int(h) != h or w < 1 or h < 1:
            raise ValueError(f"PinholeCamera.resolution_px must be positive integers, got {self.resolution_px}")
        object.__setattr__(self, "resolution_px", (int(w), int(h)))

    @property
    def tan_half(self) -> tuple[float, float]:
        tx, ty = np.tan(np.deg2rad(np.asarray(self.fov_deg, dtype=float)) / 2)
        return float(tx), float(ty)

    def sample_ndc(self) -> tuple[np.ndarray, np.ndarray]:
        """NDC of the pixels' sample points: u (W,) left → right, v (H,) top → bottom."""
        w, h = self.resolution_px
        u = 2.0 * np.arange(w) / w - 1.0
        v = 1.0 - 2.0 * (np.arange(h) + 1.0) / h
        return u, v

    def ground_xy(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ground coordinates of the pixels of an unobstructed view: xs (W,), ys (H,)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        u, v = self.sample_ndc()
        tx, ty = self.tan_half
        hgt = max(p[2], 0.0)
        return p[0] + hgt * tx * u, p[1] + hgt * ty * v

    def ground_cells(self, pose: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
        """Cell index along x of each column and along y of each row (-1 off the field)."""
        xs, ys = self.ground_xy(pose)
        ix = np.floor((xs - grid.x_min) / grid.resolution).astype(np.int64)
        iy = np.floor((ys - grid.y_min) / grid.resolution).astype(np.int64)
        ix[(ix < 0) | (ix >= grid.nx)] = -1
        iy[(iy < 0) | (iy >= grid.ny)] = -1
        return ix, iy

    def pixel_counts(self, pose: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
        """Pixels per cell on an open field: (cells, counts), cells sorted, counts > 0.

        Pixels lie on a lattice, so a cell's count is its columns' count times its rows'.
        """
        ix, iy = self.ground_cells(pose, grid)
        cx = np.bincount(ix[ix >= 0], minlength=grid.nx)
        cy = np.bincount(iy[iy >= 0], minlength=grid.ny)
        jx, jy = np.flatnonzero(cx), np.flatnonzero(cy)
        counts = np.outer(cy[jy], cx[jx]).ravel()
        cells = (jy[:, None] * grid.nx + jx[None, :]).ravel()
        return cells.astype(np.intp), counts

    def matrices(self, pose: np.ndarray) -> tuple[list, list, float]:
        """pybullet view and projection matrices for a nadir view from ``pose``, and far [m]."""
        p_ = _deps.pybullet()
        p = np.asarray(pose, dtype=float).reshape(3)
        tx, ty = self.tan_half
        far = max(p[2], self.near_m) * 1.05 + 1.0
        view = p_.computeViewMatrix(p.tolist(), [p[0], p[1], 0.0], [0.0, 1.0, 0.0])
        # fov is the vertical (y) angle, aspect scales it to the x angle whatever W/H is
        proj = p_.computeProjectionMatrixFOV(float(self.fov_deg[1]), tx / ty, self.near_m, far)
        return view, proj, far

    def eye_depth(self, depth_buffer: np.ndarray, far: float) -> np.ndarray:
        """Linear depth along the optical axis [m] from pybullet's [0, 1] depth buffer."""
        n = self.near_m
        d = np.asarray(depth_buffer, dtype=float)
        return far * n / (far - (far - n) * d)


#: The camera's constrained settings, each rule written once: used by :class:`Detector` and
#: :class:`CameraSensor` (through :func:`~ipp_gym.configio.check`) and by the scenario's
#: ``sensor.camera`` section.
DetectorType = Literal["green", "people"]
MinFraction = Annotated[float, Field(gt=0, le=1)]
OpeningPx = Annotated[int, Field(ge=0, le=31)]
ResolutionPx = tuple[Annotated[int, Field(ge=8, le=4096)], Annotated[int, Field(ge=8, le=4096)]]
PixelConsensus = Annotated[int, Field(ge=1)]
TexelsPerCell = Annotated[int, Field(ge=1, le=64)]
ImageNoiseStd = Annotated[float, Field(ge=0)]
Visibility = Literal["distance_field", "ray_test"]


def detector_measurement_problem(detector_type: str, measurement: str) -> str | None:
    """Why a detector type cannot give a sensor's kind of readings, or None (the one place
    the rule is written: the green detector's fractions are continuous, ``gaussian``; the
    people detector's readings binary, ``detections``)."""
    want = "gaussian" if detector_type == "green" else "detections"
    if measurement == want:
        return None
    return (f"the {detector_type} detector gives {'continuous' if want == 'gaussian' else 'binary'} readings: "
            f"needs sensor.measurement {want!r} (got {measurement!r})")


@dataclass(frozen=True)
class Detector:
    """OpenCV target detection on an RGB image.

    Attributes:
        type: ``green`` (the colour sensor) or ``people`` (the markers); the same name as the
            scenario's ``sensor.camera.detector.type``.
        hsv_lower, hsv_upper: inclusive HSV bounds (OpenCV ranges); None: the type's default.
        opening_px: side of the elliptical kernel of a morphological opening of the mask
            (0: none); None: the type's default (0 for green, 3 for people).
        min_fraction: people: a cell reads 1 when at least this share of its pixels detect.
    """

    type: Literal["green", "people"] = "green"
    hsv_lower: tuple[int, int, int] | None = None
    hsv_upper: tuple[int, int, int] | None = None
    opening_px: int | None = None
    min_fraction: float = 0.3

    def __post_init__(self) -> None:
        check(self.type, DetectorType, "Detector.type")
        check(self.min_fraction, MinFraction, "Detector.min_fraction")
        d = DETECTOR_DEFAULTS[self.type]
        for name in ("hsv_lower", "hsv_upper", "opening_px"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, d[name])
        check(self.opening_px, OpeningPx, "Detector.opening_px")

    @property
    def continuous(self) -> bool:
        return self.type == "green"

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """bool (H, W): the pixels showing the target colour (after the opening)."""
        return detect(rgb, self.hsv_lower, self.hsv_upper, self.opening_px)


def detect(rgb: np.ndarray, hsv_lower, hsv_upper, opening_px: int = 0) -> np.ndarray:
    """HSV thresholding (+ optional morphological opening) of an RGB uint8 image → bool mask."""
    cv2 = _deps.cv2()
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2HSV)
    m = cv2.inRange(hsv, np.asarray(hsv_lower, dtype=np.uint8), np.asarray(hsv_upper, dtype=np.uint8))
    if opening_px and opening_px > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(opening_px), int(opening_px)))
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, k)
    return m > 0


@dataclass(frozen=True)
class Frame:
    """One rendered, detected and projected picture.

    Attributes:
        pose: (3,) camera position.
        rgb: (H, W, 3) uint8, row 0 at the top (+y), column 0 at −x.
        depth_m: (H, W) eye depth [m].
        ground: (H, W) bool — the pixel sees the field's ground (not an obstacle, not off the field).
        detected: (H, W) bool — the detector's mask.
        pixel_cells: (H, W) flat cell index of each ground pixel, -1 elsewhere.
        counts: (n,) ground pixels per cell; hits: (n,) detected ground pixels per cell.
        cells, values: the qualified cells (at least ``pixel_consensus`` pixels, not excluded)
            and their readings.
    """

    pose: np.ndarray
    rgb: np.ndarray
    depth_m: np.ndarray
    ground: np.ndarray
    detected: np.ndarray
    pixel_cells: np.ndarray
    counts: np.ndarray
    hits: np.ndarray
    cells: np.ndarray
    values: np.ndarray

    def measurement(self) -> Measurement:
        return Measurement(self.cells, self.values, float(self.pose[2]))

    def save_png(self, path) -> None:
        """Write the RGB image as a PNG."""
        cv2 = _deps.cv2()
        if not cv2.imwrite(str(path), np.ascontiguousarray(self.rgb[:, :, ::-1])):
            raise OSError(f"could not write {path}")


@dataclass(frozen=True)
class CameraSensor(Sensor):
    """A rendering camera with OpenCV detection (see the module docstring).

    Attributes (beyond :class:`~ipp_gym.sensors.Sensor`'s):
        resolution_px: (W, H) image size, columns along world x.
        pixel_consensus: ground pixels a cell needs to be read (4.1).
        detector: the OpenCV detector; its kind sets the ground style (green blobs on
            white, or people markers on grass) and must match ``measurement``
            (green ↔ gaussian, people ↔ detections).
        texels_per_cell: ground-texture texels along a cell edge.
        image_noise_std: std of Gaussian noise added to the RGB values (0–255) before
            detection, drawn from ``measure``'s generator; 0: none.
        visibility: how ``shot`` decides line of sight: ``distance_field`` (the World's
            sphere tracing) or ``ray_test`` (pybullet rays).
    """

    resolution_px: tuple[int, int] = DEFAULT_RESOLUTION_PX
    pixel_consensus: int = 16
    detector: Detector = Detector()
    texels_per_cell: int = 16
    image_noise_std: float = 0.0
    visibility: Literal["distance_field", "ray_test"] = "distance_field"
    _state: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        check(tuple(self.resolution_px), ResolutionPx, "CameraSensor.resolution_px")
        check(self.pixel_consensus, PixelConsensus, "CameraSensor.pixel_consensus")
        check(self.texels_per_cell, TexelsPerCell, "CameraSensor.texels_per_cell")
        check(self.image_noise_std, ImageNoiseStd, "CameraSensor.image_noise_std")
        check(self.visibility, Visibility, "CameraSensor.visibility")
        problem = detector_measurement_problem(self.detector.type, self.measurement)
        if problem:
            raise ValueError(f"CameraSensor: {problem}")
        object.__setattr__(self, "pinhole", PinholeCamera(tuple(self.camera.fov_deg), tuple(self.resolution_px)))

    @classmethod
    def create(cls, fov_deg=(45.0, 60.0), noise: GaussianNoise | None = None,
               classifier: InverseSensorModel | None = None, detector: str | Detector = "green",
               frequency_hz: float = 0.15, **kw) -> "CameraSensor":
        """A camera sensor with the measurement type its detector implies."""
        det = detector if isinstance(detector, Detector) else Detector(detector)
        return cls(camera=Camera(tuple(fov_deg)), noise=noise or GaussianNoise(),
                   classifier=classifier or InverseSensorModel(),
                   measurement="gaussian" if det.continuous else "detections",
                   frequency_hz=frequency_hz, detector=det, **kw)

    @property
    def style(self) -> str:
        """The ground style of the scenes this camera renders."""
        return "green_blobs" if self.detector.continuous else "people"

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        state = dict(self.__dict__)
        state["_state"] = {}  # pybullet clients do not travel
        return state

    def __setstate__(self, state):
        for k, v in state.items():
            object.__setattr__(self, k, v)

    # ------------------------------------------------------------------ predicted look
    def shot(self, pose: np.ndarray, grid: Grid, world: World | None = None,
             exclude: np.ndarray | None = None) -> Shot:
        """The predicted look from ``pose`` (no rendering). The shot carries the world, grid
        and exclusion mask it was predicted in, so :meth:`measure` renders that scene."""
        p = np.array(pose, dtype=float).reshape(3)
        cells, counts = self.pinhole.pixel_counts(p, grid)
        cells = cells[counts >= self.pixel_consensus]
        if exclude is not None and cells.size:
            cells = cells[~exclude[cells]]
        if world is not None and cells.size:
            if self.visibility == "ray_test":
                vis = self.sight_scene(world).line_of_sight(p, grid.centers3d[cells])
            else:
                vis = world.line_of_sight(p, grid.centers3d[cells])
            cells = cells[vis]
        return Shot(np.sort(cells), float(p[2]), pose=p, noise=self.noise, classifier=self.classifier,
                    world=world, grid=grid, exclude=exclude)

    # ------------------------------------------------------------------ real look
    def measure(self, shot: Shot, truth: np.ndarray, rng: np.random.Generator, targets=None) -> Measurement:
        """Render, detect and project at ``shot.pose`` in the world ``shot`` was predicted in
        (a shot from :meth:`shot` carries it; ``targets`` is unused: the picture shows them)."""
        if shot.pose is None or shot.grid is None:
            raise ValueError("CameraSensor.measure needs a shot from CameraSensor.shot(pose, grid, world, exclude) "
                             "(it carries the pose and the scene to render), or use frame()")
        fr = self.frame(shot.pose, shot.grid, shot.world, truth, exclude=shot.exclude, rng=rng)
        self._state["last_frame"] = fr
        return Measurement(fr.cells, fr.values, float(fr.pose[2]), noise=self.noise, classifier=self.classifier)

    @property
    def last_frame(self) -> Frame | None:
        """The frame behind the latest ``measure`` (None before the first)."""
        return self._state.get("last_frame")

    def frame(self, pose: np.ndarray, grid: Grid, world: World | None, truth: np.ndarray,
              exclude: np.ndarray | None = None, rng: np.random.Generator | None = None) -> Frame:
        """Render the nadir view from ``pose``, detect, project and bin (see the module doc)."""
        p = np.asarray(pose, dtype=float).reshape(3)
        if world is None:
            if ("empty", grid) not in self._state:
                self._state[("empty", grid)] = _empty_world(grid)
            world = self._state[("empty", grid)]
        scene = self.scene(world, grid, truth)
        cam = self.pinhole
        w, h = cam.resolution_px
        view, proj, far = cam.matrices(p)
        rgb, depth = scene.render(view, proj, w, h)
        if self.image_noise_std > 0 and rng is not None:
            noisy = rgb.astype(np.float32) + rng.normal(0.0, self.image_noise_std, rgb.shape).astype(np.float32)
            rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        detected = self.detector.mask(rgb)
        z_eye = cam.eye_depth(depth, far)
        ground = np.abs(z_eye - p[2]) <= GROUND_DEPTH_TOL_M
        ix, iy = cam.ground_cells(p, grid)
        pixel_cells = iy[:, None] * grid.nx + ix[None, :]
        pixel_cells[(iy[:, None] < 0) | (ix[None, :] < 0)] = -1
        ground &= pixel_cells >= 0
        pixel_cells = np.where(ground, pixel_cells, -1)
        flat = pixel_cells[ground]
        counts = np.bincount(flat, minlength=grid.n)
        hits = np.bincount(flat, weights=detected[ground].astype(float), minlength=grid.n)
        ok = counts >= self.pixel_consensus
        if exclude is not None:
            ok &= ~np.asarray(exclude, dtype=bool)
        cells = np.flatnonzero(ok).astype(np.intp)
        frac = hits[cells] / counts[cells]
        values = frac if self.detector.continuous else (frac >= self.detector.min_fraction).astype(float)
        return Frame(p, rgb, z_eye.astype(np.float32), ground, detected, pixel_cells, counts,
                     hits.astype(np.int64), cells, values)

    # ------------------------------------------------------------------ scenes
    def scene(self, world: World, grid: Grid, truth: np.ndarray):
        """The textured scene of (world, grid, truth), built once and cached (the last two)."""
        t = np.ascontiguousarray(np.asarray(truth, dtype=float))
        key = (grid, t.tobytes())
        scenes = self._state.setdefault("scenes", [])
        for i, (w, k, sc) in enumerate(scenes):
            if w is world and k == key:
                if i:
                    scenes.insert(0, scenes.pop(i))
                return sc
        sc = Scene(world, grid, t, style=self.style, texels_per_cell=self.texels_per_cell)
        scenes.insert(0, (world, key, sc))
        for _, _, old in scenes[2:]:
            old.close()
        del scenes[2:]
        return sc

    def sight_scene(self, world: World):
        """An untextured scene of ``world`` for ray-test visibility, cached per world."""
        cached = self._state.get("sight")
        if cached is None or cached[0] is not world:
            if cached is not None:
                cached[1].close()
            cached = (world, Scene(world))
            self._state["sight"] = cached
        return cached[1]


def _empty_world(grid: Grid) -> World:
    return World(Bounds(grid.x_min, grid.x_max, grid.y_min, grid.y_max, 1.0), (), 0.0, 1.0)


def camera_sensor(cfg) -> CameraSensor:
    """``sensor.type: camera``: the rendering camera with the settings of ``sensor.camera``
    (the detector's type follows ``sensor.measurement`` unless given)."""
    c, d = cfg.camera, cfg.camera.detector
    detector = Detector(type=d.type or ("green" if cfg.measurement == "gaussian" else "people"),
                        hsv_lower=d.hsv_lower, hsv_upper=d.hsv_upper, opening_px=d.opening_px,
                        min_fraction=d.min_fraction)
    return CameraSensor(camera=Camera(tuple(float(a) for a in cfg.fov_deg)), noise=cfg.noise,
                        classifier=cfg.classifier, measurement=cfg.measurement, frequency_hz=cfg.frequency_hz,
                        resolution_px=tuple(c.resolution_px), pixel_consensus=cfg.pixel_consensus,
                        detector=detector, texels_per_cell=c.texels_per_cell,
                        image_noise_std=c.image_noise_std, visibility=c.visibility)


SENSOR_TYPES.register("camera", camera_sensor)
