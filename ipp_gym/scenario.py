"""Scenario → problem instance: the one place a config becomes world, field, sensor and map.

A :class:`~ipp_gym.config.ScenarioConfig` is data; :func:`build` turns it, with a seed,
into an :class:`Instance`: the :class:`~ipp_gym.world.World`, the :class:`~ipp_gym.grid.Grid`,
the ground truth and its targets, the :class:`~ipp_gym.sensors.Sensor`, and a factory for
a fresh belief map. Random obstacles and random targets are drawn from the generator
passed in, so the same seed gives the same instance in any process.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ipp_gym.config import ScenarioConfig, load_scenario
from ipp_gym.geometry import Box
from ipp_gym.grid import Grid
from ipp_gym.maps import MAP_TYPES, BeliefMap
from ipp_gym.metrics import found_mask, map_metrics
from ipp_gym.motion import Walks
from ipp_gym.perception import KnownMap, RangeSensor
import ipp_gym.sim.camera  # noqa: F401  (registers the sensor type "camera"; no pybullet at import)
from ipp_gym.sensors import SENSOR_TYPES, Sensor
from ipp_gym.world import World, random_boxes, random_cylinders, random_start

__all__ = ["Instance", "build", "make_sensor", "rect_cells"]


@dataclass
class Instance:
    """Everything one episode needs, built from a scenario and a seed.

    Attributes:
        config: the scenario it came from.
        world: bounds, obstacles (fixed and drawn), flight band, UAV radius.
        grid: the field's cells.
        truth: (n,) ground truth in [0, 1] (1 where a target is).
        target_cells: flat cell indices of each target.
        obstacle_mask: (n,) cells under opaque obstacles (never measured, low prior).
        sensor: camera, noise and classifier models.
        start_m: (3,) start position [m] (``flight.start_m``, or drawn with ``random_start``).
        budget_s: flight-time budget [s].
        motion: the people's walks (``target_motion``), or None: they stand still and
            ``truth`` / ``target_cells`` hold for the whole episode. With walks, those are
            the truth at t = 0 and :meth:`truth_at` / :meth:`targets_at` give it at any time.
    """

    config: ScenarioConfig
    world: World
    grid: Grid
    truth: np.ndarray
    target_cells: list[np.ndarray]
    obstacle_mask: np.ndarray
    sensor: Sensor
    start_m: np.ndarray
    budget_s: float
    seed: int | None = None
    motion: Walks | None = None
    _belief_template: BeliefMap | None = field(default=None, repr=False)

    def new_belief(self) -> BeliefMap:
        """A fresh prior belief map of the scenario's type (built once, then copied). Where
        obstacles are found in flight (``perception``) the prior knows no building: it is
        not pinned under any."""
        if self._belief_template is None:
            mask = self.obstacle_mask if self.config.perception is None else np.zeros_like(self.obstacle_mask)
            self._belief_template = _make_belief(self.config, self.grid, mask)
        return self._belief_template.copy()

    @property
    def finds_obstacles(self) -> bool:
        """Whether the UAV finds the obstacles in flight (``perception``) instead of knowing them."""
        return self.config.perception is not None

    def new_known_map(self, rng: np.random.Generator) -> KnownMap | None:
        """The UAV's knowledge of the obstacles at take-off (``perception``; the range
        sensor's noise drawn from ``rng``), or None where the world is known."""
        pc = self.config.perception
        if pc is None:
            return None
        rs = pc.range_sensor
        sensor = RangeSensor(range_m=rs.range_m, resolution_deg=rs.resolution_deg, rate_hz=rs.rate_hz,
                             noise_std_m=rs.noise_std_m)
        return KnownMap(self.world, sensor, pc.voxel_m, rng)

    def __getstate__(self) -> dict:
        """Pickle without the prior template (rebuilt on the next :meth:`new_belief`): an
        env or trial sent to another process does not carry a second covariance."""
        state = dict(self.__dict__)
        state["_belief_template"] = None
        return state

    @property
    def moves(self) -> bool:
        """Whether the truth changes with time (people who walk)."""
        return self.motion is not None

    def truth_at(self, t_s: float) -> np.ndarray:
        """The ground truth (n,) at time ``t_s`` [s] of the episode's clock."""
        return self.truth if self.motion is None else self.motion.truth_at(t_s)

    def targets_at(self, t_s: float) -> list[np.ndarray]:
        """Each person's cells at time ``t_s`` [s]."""
        return self.target_cells if self.motion is None else self.motion.cells_at(t_s)

    def metrics(self, belief: BeliefMap, t_s: float = 0.0, found: set | None = None) -> dict:
        """Every map metric of ``belief`` against the truth at time ``t_s`` [s] (a static
        scenario's truth holds at every time).

        ``targets_found`` of people who walk (``found``: the indices of those the episode has
        located so far, see :meth:`note_found`) counts every person located at least once: a
        walking person is found at the first look, or decision, at which the map's mean over
        the cells they stand on at that moment reaches ``metrics.found_threshold``, and stays
        found (a search-and-rescue team has a fix on them; the map itself forgets). A static
        person is found while the map's mean over their cells is at the threshold, as before.
        The other metrics (RSE, false alarms, ...) read the map against the truth now."""
        out = map_metrics(belief, self.truth_at(t_s), self.targets_at(t_s), self.config.metrics.found_threshold)
        if self.motion is not None and found is not None:
            self.note_found(belief, t_s, found)
            out["targets_found"] = len(found)
        return out

    def note_found(self, belief: BeliefMap, t_s: float, found: set) -> None:
        """Add to ``found`` the people the map locates at time ``t_s``: the mean over the
        cells each stands on then at or above the found threshold."""
        hit = found_mask(belief.mean, self.targets_at(t_s), self.config.metrics.found_threshold)
        found.update(int(i) for i in np.flatnonzero(hit))


def make_sensor(cfg: ScenarioConfig) -> Sensor:
    """The scenario's sensor, from the builder registered for ``sensor.type`` in
    :data:`~ipp_gym.sensors.SENSOR_TYPES` (``simulated`` → :class:`~ipp_gym.sensors.Sensor`,
    ``camera`` → :class:`ipp_gym.sim.camera.CameraSensor`, which renders when it measures:
    the ``sim`` extra is needed then, not here)."""
    return SENSOR_TYPES.get(cfg.sensor.type)(cfg.sensor)


def rect_cells(grid: Grid, lo_xy, hi_xy) -> np.ndarray:
    """Cells whose centres lie in the half-open rectangle [lo, hi): a w × h m target covers
    exactly (w/res) × (h/res) cells wherever it sits on the cell lattice."""
    # the centres are a lattice: a column test times a row test, the same comparisons on the
    # same centre values, the cells in flat order
    r0, r1, c0, c1 = _rect_block(grid, lo_xy, hi_xy)
    return (np.arange(r0, r1)[:, None] * grid.nx + np.arange(c0, c1)[None, :]).ravel()


def _rect_block(grid: Grid, lo_xy, hi_xy) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the rows [r0, r1) and columns [c0, c1) of :func:`rect_cells`' cells."""
    eps = 1e-9
    c0, c1 = grid.lattice_span(lo_xy[0] - eps, hi_xy[0] - eps, 0)
    r0, r1 = grid.lattice_span(lo_xy[1] - eps, hi_xy[1] - eps, 1)
    return r0, r1, c0, c1


def build(scenario: ScenarioConfig | str, seed: int | np.random.Generator | None = None) -> Instance:
    """Build an instance of ``scenario`` (a config or a scenario name / YAML path).

    Args:
        scenario: the scenario.
        seed: an int, a generator, or None (fresh entropy). Only the random sections draw
            from it, in this order: ``random_obstacles`` (group by group),
            ``random_danger_zones``, ``random_start``, ``random_targets``, and last the seed
            of the people's walks (``target_motion``).
    """
    cfg = load_scenario(scenario) if isinstance(scenario, str) else scenario
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    fl = cfg.flight
    grid = Grid.from_extent(cfg.field.x_m, cfg.field.y_m, cfg.field.resolution_m)
    bounds = cfg.bounds()
    start = np.asarray(fl.start_m, dtype=float)
    obstacles = list(cfg.obstacle_geometries())

    fixed_targets = [(np.asarray(t.center_m) - np.asarray(t.size_m) / 2,
                      np.asarray(t.center_m) + np.asarray(t.size_m) / 2) for t in cfg.targets]
    # with a drawn start, the obstacles need not keep clear of flight.start_m: the start keeps clear of them
    keep_clear = [] if cfg.random_start is not None else [(start, fl.uav_radius_m + 0.5)]
    for ro in cfg.random_obstacle_groups():  # drawn in order from the one generator
        if ro.count == 0:
            continue
        boxes = random_boxes(
            bounds, ro.count, tuple(ro.footprint_m), ro.height_m, rng,
            keep_clear=keep_clear,
            keep_uncovered_xy=fixed_targets,
        )
        if not ro.opaque:
            boxes = tuple(Box(b.center_m, b.size_m, opaque=False) for b in boxes)
        obstacles.extend(boxes)
    rz = cfg.random_danger_zones  # then the danger zones (a scenario without them draws as before)
    if rz is not None and rz.count > 0:
        height = rz.height_m if rz.height_m is not None else fl.world_height_m
        obstacles.extend(random_cylinders(bounds, rz.count, rz.radius_range_m, height, rng, keep_clear=keep_clear))
    world = World(bounds, tuple(obstacles), fl.min_height_m, fl.max_height_m, fl.uav_radius_m)
    if cfg.random_start is not None:  # then the start, clear of everything drawn so far
        rs = cfg.random_start
        start = random_start(world, rng, rs.clearance_m, tuple(rs.height_m) if rs.height_m else None)
    obstacle_mask = world.grid_obstacle_mask(grid)

    truth = np.zeros(grid.n)
    target_cells: list[np.ndarray] = []
    kept: list = []  # the people's rectangles that hold a visible cell (the walks start from them)
    if cfg.truth_file is not None:
        image = cfg.load_truth()
        truth = grid.to_flat(np.asarray(image, dtype=float)).copy()
        target_cells = _components(grid, truth >= 0.5)
    else:
        rects = list(fixed_targets)
        rt = cfg.random_targets
        if rt is not None and rt.count > 0:
            rects.extend(_random_rects(cfg, grid, obstacle_mask, rng))
        for lo, hi in rects:
            cells = rect_cells(grid, lo, hi)
            cells = cells[~obstacle_mask[cells]]
            if cells.size:
                truth[cells] = 1.0
                target_cells.append(cells)
                kept.append((lo, hi))
    motion = None
    tm = cfg.target_motion
    if tm is not None and kept:  # drawn last, from a generator of its own: the static draws are unchanged
        motion = Walks(grid, obstacle_mask, kept, np.random.default_rng(int(rng.integers(2**63))),
                       speed_mps=tm.speed_mps, turn_std_deg=tm.turn_std_deg, step_s=tm.step_s)
    for arr in (truth, obstacle_mask, start):  # an episode's facts: read only (planners get views of them)
        arr.setflags(write=False)
    return Instance(
        config=cfg,
        world=world,
        grid=grid,
        truth=truth,
        target_cells=target_cells,
        obstacle_mask=obstacle_mask,
        sensor=make_sensor(cfg),
        start_m=start,
        budget_s=float(fl.budget_s),
        seed=seed if isinstance(seed, int) else None,
        motion=motion,
    )


def _random_rects(cfg: ScenarioConfig, grid: Grid, obstacle_mask: np.ndarray, rng: np.random.Generator):
    rt = cfg.random_targets
    rx = tuple(rt.region_x_m or cfg.field.x_m)
    ry = tuple(rt.region_y_m or cfg.field.y_m)
    if rt.half == "random":  # drawn first, so the side is the seed's first decision
        side = int(rng.integers(4))
        mx, my = (rx[0] + rx[1]) / 2, (ry[0] + ry[1]) / 2
        rx, ry = [((rx[0], mx), ry), ((mx, rx[1]), ry), (rx, (ry[0], my)), (rx, (my, ry[1]))][side]
    # the draws and the arithmetic of the numpy form, in Python floats (the same IEEE
    # operations: round is half-to-even in both; issue 29: a reset tries ~10 rectangles)
    lo_w, lo_h = (float(v) for v in rt.size_m)
    hi_w, hi_h = (float(v) for v in (rt.max_size_m or rt.size_m))
    res = float(grid.resolution)
    x_min, y_min = float(grid.x_min), float(grid.y_min)
    image = np.asarray(obstacle_mask).reshape(grid.ny, grid.nx)
    out = []
    tries = 0
    while len(out) < rt.count:
        tries += 1
        if tries > 10_000:
            raise ValueError(f"scenario {cfg.name!r}: could not place {rt.count} random targets clear of obstacles")
        u_w, u_h = rng.random(2).tolist()
        w = max(float(round((lo_w + u_w * (hi_w - lo_w)) / res)), 1.0) * res  # whole cells
        h = max(float(round((lo_h + u_h * (hi_h - lo_h)) / res)), 1.0) * res
        cx = rng.uniform(rx[0] + w / 2, rx[1] - w / 2)
        cy = rng.uniform(ry[0] + h / 2, ry[1] - h / 2)
        # snap to the cell lattice so a target covers whole cells
        lo_x = x_min + float(round((float(cx) - w / 2 - x_min) / res)) * res
        lo_y = y_min + float(round((float(cy) - h / 2 - y_min) / res)) * res
        hi_x, hi_y = lo_x + w, lo_y + h
        r0, r1, c0, c1 = _rect_block(grid, (lo_x, lo_y), (hi_x, hi_y))  # rect_cells' cells, as a block
        if c1 == c0 or r1 == r0 or image[r0:r1, c0:c1].any():
            continue
        out.append((np.array([lo_x, lo_y]), np.array([hi_x, hi_y])))
    return out


def _components(grid: Grid, mask: np.ndarray) -> list[np.ndarray]:
    from scipy import ndimage

    labels, count = ndimage.label(grid.to_image(mask))
    flat = labels.ravel()
    return [np.flatnonzero(flat == k) for k in range(1, count + 1)]


def _make_belief(cfg: ScenarioConfig, grid: Grid, obstacle_mask: np.ndarray) -> BeliefMap:
    return MAP_TYPES.get(cfg.map.type).from_config(cfg.map, grid, obstacle_mask)
