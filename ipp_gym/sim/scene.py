"""A scenario's world as a pybullet scene: textured ground, obstacles, renders, ray tests.

The scene lives in its own pybullet client in DIRECT mode (no window, no GPU) and is only
ever read: nothing is simulated, the bodies are static.

* **Ground.** One two-triangle mesh over the field at z = 0, textured from the ground truth
  (:func:`ground_texture`) with ``texels_per_cell`` texels along each cell edge. It has no
  collision shape, so ray tests see only obstacles.
* **Obstacles.** Every *opaque* obstacle of the world is a static body with a visual and a
  collision shape (boxes, spheres, vertical cylinders). Transparent obstacles (danger
  zones) are left out of the scene entirely: they block neither the camera nor the rays,
  as in :meth:`ipp_gym.world.World.line_of_sight`. Flight collisions are the World's
  business, not the scene's.
* **Rays.** :meth:`Scene.ray_test` chunks its rays: pybullet's ``rayTestBatch`` takes at
  most 16383 rays per call (``MAX_RAYS_PER_BATCH``); with exactly 16384 this build
  (3.2.7) silently returns 16383 results, and more raises.
"""

from __future__ import annotations

import tempfile
import weakref
from pathlib import Path

import numpy as np

from ipp_gym.geometry import Box, Cylinder, Sphere, as_points
from ipp_gym.grid import Grid
from ipp_gym.sim import _deps
from ipp_gym.world import World

__all__ = ["MAX_RAYS_PER_BATCH", "GROUND_STYLES", "Scene", "ground_texture", "ray_test"]

#: pybullet's ``rayTestBatch`` limit (MAX_RAY_INTERSECTION_BATCH_SIZE − 1).
MAX_RAYS_PER_BATCH = 16383
#: Ground styles: ``green_blobs`` (Fig. 6.16: green on white), ``people`` (markers on grass).
GROUND_STYLES = ("green_blobs", "people")
#: [m] a visibility ray stops this short of its ground point (as World.line_of_sight does
#: with its exact fallback), so a ray ending at a wall's foot is not blocked by the wall.
GROUND_TOL_M = 1e-2

#: Colours (RGB 0–255) of the textures and (RGBA 0–1) of the bodies.
WHITE = (255, 255, 255)
BLOB_GREEN = (40, 165, 60)
GRASS = (86, 142, 58)
MARKER_ORANGE = (236, 112, 28)
HEAD_DARK = (58, 40, 30)
BODY_COLOURS = {
    "box": (0.62, 0.62, 0.66, 1.0),      # concrete
    "sphere": (0.33, 0.36, 0.20, 1.0),   # a tree's crown, olive (not the blobs' green)
    "cylinder": (0.74, 0.74, 0.80, 1.0),  # an opaque tower (reactor)
}


def ground_texture(grid: Grid, truth: np.ndarray, style: str = "people",
                   texels_per_cell: int = 16, seed: int = 0) -> np.ndarray:
    """The ground as an RGB image (ny·k, nx·k, 3) uint8, row 0 at ``y_min`` like grid images.

    ``green_blobs``: white, each cell of truth t in [0, 1] with a fraction t of its texels
    green (a fixed random threshold per texel, so t = 1 fills the cell and the share of
    green pixels a camera sees in a cell estimates t). ``people``: grass with a little
    brightness texture; each 4-connected group of cells with truth >= 0.5 is a person seen
    from above: an orange ellipse (clothing) inscribed in the group's bounding box with a
    dark head at its centre.

    Args:
        grid: the field.
        truth: (n,) ground truth.
        style: one of :data:`GROUND_STYLES`.
        texels_per_cell: texels along a cell edge (>= 1).
        seed: the texture's own randomness (not an episode's).
    """
    if style not in GROUND_STYLES:
        raise ValueError(f"style must be one of {GROUND_STYLES}, got {style!r}")
    k = int(texels_per_cell)
    if k < 1:
        raise ValueError(f"texels_per_cell must be >= 1, got {texels_per_cell}")
    t = np.clip(grid.to_image(np.asarray(truth, dtype=float)), 0.0, 1.0)
    ny, nx = grid.shape
    rng = np.random.default_rng(seed)
    if style == "green_blobs":
        thresholds = (rng.permutation(k * k).reshape(k, k) + 0.5) / (k * k)
        fine = np.repeat(np.repeat(t, k, axis=0), k, axis=1)
        green = fine > np.tile(thresholds, (ny, nx))
        img = np.empty((ny * k, nx * k, 3), dtype=np.uint8)
        img[:] = WHITE
        img[green] = BLOB_GREEN
        return img

    cv2 = _deps.cv2()
    from scipy import ndimage

    coarse = rng.normal(0.0, 1.0, (max(ny // 2, 2), max(nx // 2, 2)))
    smooth = cv2.resize(coarse, (nx * k, ny * k), interpolation=cv2.INTER_CUBIC)
    grain = rng.normal(0.0, 0.5, (ny * k, nx * k))
    shade = 1.0 + 0.07 * smooth + 0.05 * grain
    img = np.clip(np.asarray(GRASS, dtype=float)[None, None, :] * shade[..., None], 0, 255).astype(np.uint8)
    labels, count = ndimage.label(t >= 0.5)
    for sl in ndimage.find_objects(labels):
        if sl is None:
            continue
        (r0, r1), (c0, c1) = (sl[0].start, sl[0].stop), (sl[1].start, sl[1].stop)
        cx, cy = (c0 + c1) * k / 2.0, (r0 + r1) * k / 2.0
        ax, ay = (c1 - c0) * k / 2.0, (r1 - r0) * k / 2.0
        shift = 4  # sub-texel precision of cv2's drawing
        s = float(1 << shift)
        centre = (int(round((cx - 0.5) * s)), int(round((cy - 0.5) * s)))
        cv2.ellipse(img, centre, (int(round((ax - 0.5) * s)), int(round((ay - 0.5) * s))), 0, 0, 360,
                    MARKER_ORANGE, thickness=-1, lineType=cv2.LINE_8, shift=shift)
        head = max(int(round(0.16 * min(ax, ay) * s)), 1)
        cv2.circle(img, centre, head, HEAD_DARK, thickness=-1, lineType=cv2.LINE_8, shift=shift)
    return img


def ray_test(client: int, starts: np.ndarray, ends: np.ndarray,
             chunk: int = MAX_RAYS_PER_BATCH) -> tuple[np.ndarray, np.ndarray]:
    """``rayTestBatch`` over any number of rays, in chunks of at most ``chunk`` rays.

    Returns:
        (body (M,) int — the hit body's id or -1; fraction (M,) — where along start→end
        the first hit is, 1.0 where nothing is hit).
    """
    p = _deps.pybullet()
    a = as_points(starts)
    b = as_points(ends)
    if len(a) == 1 and len(b) > 1:
        a = np.repeat(a, len(b), axis=0)
    if a.shape != b.shape:
        raise ValueError(f"starts and ends must pair up, got {a.shape} and {b.shape}")
    if not 1 <= chunk <= MAX_RAYS_PER_BATCH:
        raise ValueError(f"chunk must be in [1, {MAX_RAYS_PER_BATCH}], got {chunk}")
    m = len(a)
    body = np.full(m, -1, dtype=np.int64)
    fraction = np.ones(m)
    for lo in range(0, m, chunk):
        hi = min(lo + chunk, m)
        res = p.rayTestBatch(a[lo:hi], b[lo:hi], physicsClientId=client)
        if len(res) != hi - lo:  # the trap this function exists for; never silently short
            raise RuntimeError(f"rayTestBatch returned {len(res)} results for {hi - lo} rays")
        body[lo:hi] = [r[0] for r in res]
        fraction[lo:hi] = [r[2] for r in res]
    fraction[body < 0] = 1.0
    return body, fraction


class Scene:
    """A world (and optionally its textured ground) in a private pybullet DIRECT client.

    Args:
        world: the obstacles; only opaque ones become bodies.
        grid: the field to texture; None gives a plain grey ground over the world's bounds.
        truth: (n,) ground truth for the texture (needs ``grid``); None: an empty field.
        style: the texture style (:data:`GROUND_STYLES`).
        texels_per_cell: texture resolution.
    """

    def __init__(self, world: World, grid: Grid | None = None, truth: np.ndarray | None = None,
                 style: str = "people", texels_per_cell: int = 16) -> None:
        p = _deps.pybullet()
        self.world = world
        self.grid = grid
        self.style = style
        self.client = p.connect(p.DIRECT)
        self._finalizer = weakref.finalize(self, _disconnect, self.client)
        self.obstacle_bodies: dict[int, int] = {}
        self.ground_body = self._add_ground(grid, truth, style, texels_per_cell)
        for i, ob in enumerate(world.obstacles):
            if ob.opaque:
                self.obstacle_bodies[self._add_obstacle(ob)] = i

    # ------------------------------------------------------------------ building
    def _add_ground(self, grid, truth, style, texels_per_cell) -> int:
        p = _deps.pybullet()
        if grid is not None:
            x0, x1, y0, y1 = grid.x_min, grid.x_max, grid.y_min, grid.y_max
        else:
            b = self.world.bounds
            x0, x1, y0, y1 = b.x_min, b.x_max, b.y_min, b.y_max
        verts = [[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]]
        # TinyRenderer reads texture row 0 at v = 1: v = 1 at y_min puts row 0 there.
        uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]
        shape = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=[0, 1, 2, 0, 2, 3], uvs=uvs,
                                    normals=[[0.0, 0.0, 1.0]] * 4, physicsClientId=self.client)
        body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=shape,
                                 physicsClientId=self.client)
        if grid is None:
            p.changeVisualShape(body, -1, rgbaColor=[0.55, 0.55, 0.55, 1.0], physicsClientId=self.client)
            return body
        t = np.zeros(grid.n) if truth is None else np.asarray(truth, dtype=float)
        image = ground_texture(grid, t, style, texels_per_cell)
        cv2 = _deps.cv2()
        with tempfile.TemporaryDirectory(prefix="ipp_gym_tex_") as tmp:
            path = Path(tmp) / "ground.png"
            if not cv2.imwrite(str(path), np.ascontiguousarray(image[:, :, ::-1])):
                raise RuntimeError(f"could not write the ground texture to {path}")
            tex = p.loadTexture(str(path), physicsClientId=self.client)
        if tex < 0:
            raise RuntimeError("pybullet could not load the ground texture")
        p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1.0, 1.0, 1.0, 1.0],
                            physicsClientId=self.client)
        self.texture = image
        return body

    def _add_obstacle(self, ob) -> int:
        p = _deps.pybullet()
        c = self.client
        colour = BODY_COLOURS[ob.kind]
        if isinstance(ob, Box):
            half = (ob.size_m / 2).tolist()
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=colour, physicsClientId=c)
            pos = ob.center_m.tolist()
        elif isinstance(ob, Sphere):
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=ob.radius_m, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=ob.radius_m, rgbaColor=colour, physicsClientId=c)
            pos = ob.center_m.tolist()
        elif isinstance(ob, Cylinder):
            length = ob.z_max - ob.z_min
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=ob.radius_m, height=length, physicsClientId=c)
            vis = p.createVisualShape(p.GEOM_CYLINDER, radius=ob.radius_m, length=length, rgbaColor=colour,
                                      physicsClientId=c)
            pos = [float(ob.center_m[0]), float(ob.center_m[1]), (ob.z_min + ob.z_max) / 2]
        else:  # pragma: no cover - geometry has no other primitive
            raise TypeError(f"unknown obstacle type {type(ob).__name__}")
        return p.createMultiBody(baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                 basePosition=pos, physicsClientId=c)

    # ------------------------------------------------------------------ use
    def render(self, view_matrix, projection_matrix, width: int, height: int,
               light_direction=(0.25, 0.15, 1.0)) -> tuple[np.ndarray, np.ndarray]:
        """TinyRenderer image: (rgb (height, width, 3) uint8, depth buffer (height, width) in [0, 1]).

        Row 0 is the image's top. No shadows (a nadir view's shadows would only recolour
        the ground the detectors read).
        """
        p = _deps.pybullet()
        _, _, rgba, depth, _ = p.getCameraImage(
            int(width), int(height), viewMatrix=view_matrix, projectionMatrix=projection_matrix,
            renderer=p.ER_TINY_RENDERER, shadow=0, lightDirection=list(light_direction),
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.client)
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(int(height), int(width), 4)
        depth = np.asarray(depth, dtype=np.float32).reshape(int(height), int(width))
        return rgba[:, :, :3], depth

    def ray_test(self, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chunked ray test in this scene (see :func:`ray_test`)."""
        return ray_test(self.client, starts, ends)

    def line_of_sight(self, origin: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Whether each ground point is visible from ``origin``, by pybullet ray tests.

        The pybullet counterpart of :meth:`World.line_of_sight` (Alg. 1): a ray from the
        camera to each target, stopped :data:`GROUND_TOL_M` short of it, is blocked when it
        hits any body (only opaque obstacles have collision shapes). A camera inside or
        touching an obstacle starts its rays ``uav_radius_m`` out, as Alg. 1 line 3 does.
        """
        o = np.asarray(origin, dtype=float).reshape(3)
        g = as_points(targets)
        if len(g) == 0:
            return np.zeros(0, dtype=bool)
        if not self.obstacle_bodies:
            return np.ones(len(g), dtype=bool)
        seg = g - o
        length = np.linalg.norm(seg, axis=1)
        direction = seg / np.maximum(length, 1e-12)[:, None]
        start = np.repeat(o[None, :], len(g), axis=0)
        if self.world.sight_distance(o[None, :])[0] < 1e-4:
            start = start + direction * self.world.uav_radius_m
        end = g - direction * GROUND_TOL_M
        short = length <= GROUND_TOL_M
        body, _ = self.ray_test(start, end)
        return (body < 0) | short

    def close(self) -> None:
        """Disconnect the client (also done when the scene is garbage collected)."""
        self._finalizer()

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __getstate__(self):
        raise TypeError("a pybullet Scene cannot be pickled; rebuild it from its world")


def _disconnect(client: int) -> None:
    try:
        p = _deps.pybullet()
        if p.isConnected(physicsClientId=client):
            p.disconnect(physicsClientId=client)
    except Exception:  # pragma: no cover - interpreter shutdown
        pass
