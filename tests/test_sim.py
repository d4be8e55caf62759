"""The camera that sees: pybullet scenes, OpenCV detection, pixel consensus, ray-test visibility."""

import copy
import pickle

import numpy as np
import pytest

pytest.importorskip("pybullet")
cv2 = pytest.importorskip("cv2")

from ipp_gym.config import ConfigError, load_scenario, with_overrides  # noqa: E402
from ipp_gym.geometry import Bounds, Box, Cylinder, Sphere  # noqa: E402
from ipp_gym.grid import Grid  # noqa: E402
from ipp_gym.scenario import build  # noqa: E402
from ipp_gym.sensors import Sensor  # noqa: E402
from ipp_gym.sim.camera import CameraSensor, PinholeCamera  # noqa: E402
from ipp_gym.sim.scene import MAX_RAYS_PER_BATCH, Scene, ray_test  # noqa: E402
from ipp_gym.world import World, random_boxes  # noqa: E402

GRID = Grid.from_extent((-15, 15), (-15, 15), 0.75)
BOUNDS = Bounds(-15, 15, -15, 15, 26)
EMPTY = World(BOUNDS)
#: off the cell lattice, so that no pixel's sample point lies on a cell edge
POSE = np.array([0.213, -0.137, 9.0])


def _cells(ix, iy):
    """Flat indices of the block of columns ``ix`` × rows ``iy``."""
    return np.array([j * GRID.nx + i for j in iy for i in ix])


def _truth(*blocks, value=1.0):
    t = np.zeros(GRID.n)
    for b in blocks:
        t[b] = value
    return t


# ------------------------------------------------------------------ known targets
@pytest.mark.parametrize("kind", ["green", "people"])
def test_known_target_under_the_camera_is_found_in_its_cells(kind):
    under = _cells([20, 21], [19, 20])         # 2 × 2 cells right under the camera
    corner = _cells([17], [24, 25])            # 1 × 2 cells up and to the left (−x, +y)
    truth = _truth(under, corner)
    sensor = CameraSensor.create(detector=kind, pixel_consensus=16)
    shot = sensor.shot(POSE, GRID, EMPTY)
    m = sensor.measure(shot, truth, np.random.default_rng(0))
    # on an open field the rendered pixel counts are the predicted ones, cell for cell
    np.testing.assert_array_equal(m.cells, shot.cells)
    assert set(under) | set(corner) <= set(m.cells)
    found = m.cells[m.values > 0.5]
    np.testing.assert_array_equal(np.sort(found), np.sort(np.concatenate([under, corner])))
    if kind == "green":
        assert m.values[np.isin(m.cells, found)].min() > 0.95
        assert m.values[~np.isin(m.cells, found)].max() < 0.02
    else:
        assert set(np.unique(m.values)) == {0.0, 1.0}
    # the same cells mirrored must not light up (an image flip would put them there)
    mirrored = _cells([22], [24, 25]) if kind == "green" else _cells([17], [13, 14])
    assert not np.isin(mirrored, found).any()


def test_green_fraction_reads_the_share_of_green_in_a_cell():
    half = _cells([19], [20])
    full = _cells([21, 22], [18])
    truth = _truth(full)
    truth[half] = 0.5
    sensor = CameraSensor.create(detector="green", pixel_consensus=16)
    m = sensor.measure(sensor.shot(POSE, GRID, EMPTY), truth, np.random.default_rng(0))
    values = dict(zip(m.cells.tolist(), m.values.tolist()))
    assert values[int(half[0])] == pytest.approx(0.5, abs=0.08)
    assert all(values[int(c)] > 0.95 for c in full)


def test_pixel_consensus_drops_cells_with_too_few_pixels():
    truth = _truth(_cells([20], [20]))
    few = CameraSensor.create(detector="green", pixel_consensus=1)
    many = CameraSensor.create(detector="green", pixel_consensus=400)  # a whole cell has ~550 px at 9 m
    fa = few.frame(POSE, GRID, EMPTY, truth)
    fb = many.frame(POSE, GRID, EMPTY, truth)
    np.testing.assert_array_equal(fa.counts, fb.counts)
    partial = np.flatnonzero((fa.counts > 0) & (fa.counts < 400))
    assert partial.size > 0 and set(fa.cells) == set(np.flatnonzero(fa.counts > 0))
    assert set(fb.cells) == set(np.flatnonzero(fb.counts >= 400))
    assert not np.isin(partial, fb.cells).any()
    # the predicted shot applies the same rule, geometrically
    np.testing.assert_array_equal(many.shot(POSE, GRID, EMPTY).cells, fb.cells)
    # and the pinhole model's counts are the rendered ones (columns × rows of the lattice)
    cells, counts = PinholeCamera().pixel_counts(POSE, GRID)
    np.testing.assert_array_equal(fa.counts[cells], counts)


def test_measure_renders_the_world_its_shot_was_predicted_in():
    sensor = CameraSensor.create(detector="green", pixel_consensus=16)
    roof = World(BOUNDS, (Box([0.0, 0.0, 2.0], [12.0, 12.0, 4.0]),))
    covered = sensor.shot(POSE, GRID, roof, roof.obstacle_mask(GRID.centers))
    open_ = sensor.shot(POSE, GRID, EMPTY)
    truth = np.ones(GRID.n)
    m_open = sensor.measure(open_, truth, np.random.default_rng(0))
    m_covered = sensor.measure(covered, truth, np.random.default_rng(0))
    np.testing.assert_array_equal(m_open.cells, open_.cells)
    assert m_covered.cells.size == 0 and covered.cells.size == 0  # the roof hides the whole view
    with pytest.raises(ValueError, match="pose"):
        sensor.measure(m_open.shot, truth, np.random.default_rng(0))


# ------------------------------------------------------------------ a frame with an obstacle
def test_rendered_frame_shows_ground_targets_and_obstacle(tmp_path):
    box = Box([2.5, -2.0, 3.0], [2.0, 2.0, 6.0])
    world = World(BOUNDS, (box, Cylinder([-2.0, 2.0], 1.0, 0.0, 8.0, opaque=False)))
    person = _cells([18, 19], [21, 22])
    truth = _truth(person)
    sensor = CameraSensor.create(detector="people", pixel_consensus=16)
    exclude = world.obstacle_mask(GRID.centers)
    fr = sensor.frame(POSE, GRID, world, truth, exclude=exclude)
    path = tmp_path / "frame.png"
    fr.save_png(path)
    back = cv2.imread(str(path))
    assert back is not None and back.shape == (320, 240, 3)
    np.testing.assert_array_equal(back[:, :, ::-1], fr.rgb)

    hsv = cv2.cvtColor(fr.rgb, cv2.COLOR_RGB2HSV)
    grass = fr.ground & ~fr.detected
    assert grass.mean() > 0.5 and np.median(hsv[grass][:, 0]) == pytest.approx(50, abs=10)  # green ground
    assert fr.detected.sum() > 500  # the orange marker
    hidden = ~fr.ground
    assert 0.05 < hidden.mean() < 0.5  # the box (the transparent danger zone hides nothing)
    assert np.median(hsv[hidden][:, 1]) < 40  # grey, not grass
    # pixels flagged as obstacle really look at the box, the others at visible ground
    u, v = fr.pose, PinholeCamera().ground_xy(fr.pose)
    gx, gy = np.meshgrid(v[0], v[1])
    ground_pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    d = ground_pts - u
    ends = ground_pts - d / np.linalg.norm(d, axis=1)[:, None] * 1e-2
    blocked = world.segments_blocked(np.repeat(u[None], len(ends), 0), ends).reshape(fr.ground.shape)
    assert (blocked == hidden).mean() > 0.995
    # the box's cells are never read, nor any cell whose pixels the box hides
    m = fr.measurement()
    assert not np.isin(np.flatnonzero(exclude), m.cells).any()
    assert np.all(fr.counts[m.cells] >= 16)
    cells = GRID.cell_of(ground_pts[:, :2])
    visible = np.bincount(cells[(~blocked.ravel()) & (cells >= 0)], minlength=GRID.n)
    assert np.all(visible[m.cells] >= 16 * 0.9)
    # the marker is found where the person is
    np.testing.assert_array_equal(np.sort(m.cells[m.values > 0.5]), np.sort(person))


# ------------------------------------------------------------------ visibility by rays
def _random_world(k: int) -> World:
    rng = np.random.default_rng(100 + k)
    obs = list(random_boxes(BOUNDS, 6, (4.0, 4.0), float(rng.uniform(6, 20)), rng))
    obs += [Sphere(rng.uniform([-12, -12, 3], [12, 12, 12]), float(rng.uniform(1, 3))) for _ in range(3)]
    obs.append(Cylinder(rng.uniform(-10, 10, 2), 1.5, 0.0, 15.0, opaque=True))
    obs.append(Cylinder(rng.uniform(-10, 10, 2), 3.0, 0.0, 15.0, opaque=False))  # a danger zone
    return World(BOUNDS, tuple(obs))


def test_ray_test_visibility_agrees_with_the_distance_field():
    agree = total = blocked = 0
    for k in range(10):
        world = _random_world(k)
        rng = np.random.default_rng(k)
        with Scene(world) as scene:
            for _ in range(3):
                while True:
                    pose = rng.uniform([-14, -14, 2], [14, 14, 26])
                    if world.signed_distance(pose[None])[0] > world.uav_radius_m:
                        break
                df = world.line_of_sight(pose, GRID.centers3d)
                rays = scene.line_of_sight(pose, GRID.centers3d)
                agree += int((df == rays).sum())
                total += GRID.n
                blocked += int((~rays).sum())
    assert agree / total >= 0.99
    assert 0.1 < blocked / total < 0.9  # the comparison is not trivial


def test_ray_test_returns_every_result_past_the_batch_limit():
    world = World(BOUNDS, (Box([1.0, -2.0, 2.5], [6.0, 4.0, 5.0]),))
    n_side = 191
    assert n_side**2 > 2 * MAX_RAYS_PER_BATCH + 1
    xs = np.linspace(-14.0, 14.0, n_side) + 0.0123  # no ray along a face
    gx, gy = np.meshgrid(xs, xs)
    starts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 20.0)], axis=1)
    ends = starts * [1, 1, 0]
    with Scene(world) as scene:
        body, fraction = ray_test(scene.client, starts, ends)
        over = (np.abs(starts[:, 0] - 1.0) < 3.0) & (np.abs(starts[:, 1] + 2.0) < 2.0)
        assert len(body) == len(starts)
        np.testing.assert_array_equal(body >= 0, over)
        np.testing.assert_allclose(fraction[over], 15.0 / 20.0, atol=2e-3)  # the roof at z = 5
        assert np.all(fraction[~over] == 1.0)
        with pytest.raises(ValueError, match="chunk"):
            ray_test(scene.client, starts, ends, chunk=MAX_RAYS_PER_BATCH + 1)


# ------------------------------------------------------------------ scenario, config, env
def test_camera_scenario_builds_the_camera_and_config_errors_name_the_field():
    inst = build("green_blobs_camera", 0)
    s = inst.sensor
    assert isinstance(s, CameraSensor) and isinstance(s, Sensor)
    assert s.detector.type == "green" and s.measurement == "gaussian"
    assert (s.noise.a, s.noise.b) == (0.05, 0.2) and s.pixel_consensus == 16
    assert isinstance(build("people_one_side", 0).sensor, Sensor)
    assert build("people_one_side_camera", 0).sensor.detector.type == "people"
    cfg = load_scenario("green_blobs_camera")
    for over, path in [({"sensor.camera.detector.type": "people"}, "sensor.camera.detector.type"),
                       ({"sensor.camera.resolution_px": [4, 320]}, "sensor.camera.resolution_px.0"),
                       ({"sensor.camera.detector.hsv_lower": [90, 0, 0]}, "sensor.camera.detector.hsv_upper"),
                       ({"sensor.camera.detectr": {}}, "sensor.camera.detectr")]:
        with pytest.raises(ConfigError) as err:
            with_overrides(cfg, over)
        assert any(e.startswith(path + ":") for e in err.value.errors), err.value.errors


def test_simulated_sensor_shot_carries_its_pose():
    shot = Sensor().shot(POSE, GRID, EMPTY)
    np.testing.assert_array_equal(shot.pose, POSE)


def test_camera_sensor_in_the_env_and_its_copies():
    from ipp_gym.envs import SearchEnv

    env = SearchEnv("green_blobs_camera", overrides={"flight": {"budget_s": 20}})
    _, info0 = env.reset(seed=3)
    sensor = env.unwrapped.instance.sensor
    done, steps = False, 0
    while not done:
        _, reward, term, trunc, info = env.step(np.array([0.3, -0.2, 0.0, -0.4, 0.5, 0.2], dtype=np.float32))
        done, steps = term or trunc, steps + 1
    assert np.isfinite(reward) and info["trace"] < info0["trace"]
    fr = sensor.last_frame
    assert fr is not None and fr.cells.size > 0 and np.all((fr.values >= 0) & (fr.values <= 1))
    # the ray-test line of sight plugs into the predicted shot the same way
    rays = CameraSensor.create(detector="green", visibility="ray_test")
    world = World(BOUNDS, (Box([0.0, 0.0, 13.0], [10.0, 4.0, 26.0]),))
    a = rays.shot([-8.0, 1.0, 14.0], GRID, world).cells
    b = CameraSensor.create(detector="green").shot([-8.0, 1.0, 14.0], GRID, world).cells
    assert len(np.setxor1d(a, b)) <= 0.01 * len(b) and len(a) > 0
    for clone in (pickle.loads(pickle.dumps(sensor)), copy.deepcopy(sensor)):
        assert clone == sensor and clone.last_frame is None
