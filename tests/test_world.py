import warnings
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ipp_gym.geometry import Bounds, Box, Cylinder, Sphere
from ipp_gym.grid import Grid
from ipp_gym.world import World, random_boxes

B = Bounds(-15, 15, -15, 15, 26)


def test_box_distance_hand_values():
    box = Box(center_m=[0, 0, 13], size_m=[10, 4, 26])  # the building of Fig. 3.1
    pts = np.array([
        [0, 0, 13],      # centre: 2 m from the nearest face (y = ±2)
        [8, 0, 13],      # 3 m outside the x face
        [8, 6, 13],      # outside a vertical edge: hypot(3, 4) = 5
        [8, 6, 30],      # outside a corner: sqrt(9 + 16 + 16)
        [0, 1.5, 25],    # inside, 0.5 from the y face
        [5, 2, 26],      # on the corner
    ], dtype=float)
    expect = [-2.0, 3.0, 5.0, np.sqrt(41), -0.5, 0.0]
    np.testing.assert_allclose(box.signed_distance(pts), expect, atol=1e-12)


def test_sphere_and_cylinder_distance_hand_values():
    s = Sphere(center_m=[1, 2, 5], radius_m=2)
    np.testing.assert_allclose(s.signed_distance([[1, 2, 5], [1, 2, 10], [4, 6, 5]]), [-2, 3, 3], atol=1e-12)
    c = Cylinder(center_m=[0, 0], radius_m=3, z_min=0, z_max=10)
    pts = [[0, 0, 5], [5, 0, 5], [0, 0, 12], [6, 8, 14], [2, 0, 9.5]]
    np.testing.assert_allclose(c.signed_distance(pts), [-3, 2, 2, np.hypot(7, 4), -0.5], atol=1e-12)


def test_world_field_includes_ground_and_walls():
    w = World(B, (Box([0, 0, 13], [10, 4, 26]),))
    d = w.signed_distance([[-10, 0, 13], [-10, 0, 0.4], [-14.7, 0, 13], [-16, 0, 13], [0, 0, 13]])
    np.testing.assert_allclose(d, [min(5, 13, 5), 0.4, 0.3, -1.0, -2.0], atol=1e-12)
    assert w.is_clear([[-10, 0, 13]]).all()
    assert not w.is_clear([[-10, 0, 0.3]]).any()


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=3, max_size=3), st.floats(0.5, 6), st.floats(0.5, 6), st.floats(0.5, 6))
def test_box_distance_is_lipschitz_and_zero_on_surface(p, sx, sy, sz):
    box = Box([0, 0, 0], [sx, sy, sz])
    p = np.array(p)
    rng = np.random.default_rng(0)
    q = p + rng.normal(size=(20, 3))
    dp = box.signed_distance(p[None])[0]
    dq = box.signed_distance(q)
    assert np.all(np.abs(dq - dp) <= np.linalg.norm(q - p, axis=1) + 1e-9)
    # Projecting a point to the surface along x gives distance 0.
    assert abs(box.signed_distance([[sx / 2, 0, 0]])[0]) < 1e-12


def test_line_of_sight_tall_building_blocks_low_one_does_not():
    tall = World(B, (Box([0, 0, 13], [4, 4, 26]),))
    low = World(B, (Box([0, 0, 2], [4, 4, 4]),))
    pose = np.array([-8.0, 0.0, 10.0])
    behind = np.array([[12.0, 0.0, 0.0], [12.0, 1.0, 0.0]])
    shadow = np.array([[3.0, 0.0, 0.0]])  # right behind the low building: in its shadow
    beside = np.array([[-8.0, 5.0, 0.0]])
    assert not tall.line_of_sight(pose, behind).any()
    assert tall.line_of_sight(pose, beside).all()
    # Over a 4 m building from 10 m up: the ray to (12, 0, 0) is 5 m high above its far edge x = 2,
    # the ray to (3, 0, 0) only 0.9 m.
    assert low.line_of_sight(pose, behind).all()
    assert not low.line_of_sight(pose, shadow).any()
    assert low.segments_blocked(np.repeat(pose[None], 2, 0), behind).sum() == 0


def test_line_of_sight_agrees_with_exact_segment_test_on_random_worlds():
    rng = np.random.default_rng(3)
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    agree = total = 0
    for trial in range(6):
        boxes = random_boxes(B, 10, (4, 4), rng.choice([13.0, 26.0]), rng, keep_clear=[(np.array([-10, 0, 13]), 1.0)])
        trees = tuple(Sphere([rng.uniform(-12, 12), rng.uniform(-12, 12), rng.uniform(3, 8)], rng.uniform(1, 2.5)) for _ in range(3))
        w = World(B, boxes + trees)
        pose = np.array([rng.uniform(-14, 14), rng.uniform(-14, 14), rng.uniform(14, 26)])
        if w.sight_distance(pose[None])[0] <= 0:
            continue
        pts = grid.centers3d
        los = w.line_of_sight(pose, pts)
        exact = ~w.segments_blocked(np.repeat(pose[None], len(pts), 0), pts + np.array([0, 0, 1e-6]))
        under = w.obstacle_mask(grid.centers)
        keep = ~under
        agree += int(np.sum(los[keep] == exact[keep]))
        total += int(keep.sum())
    assert total > 0
    assert agree / total > 0.998


def test_danger_zone_is_solid_but_transparent():
    zone = Cylinder([0, 0], 4, 0, 26, opaque=False)
    w = World(B, (zone,))
    assert w.signed_distance([[0, 0, 10]])[0] < 0
    assert w.line_of_sight([-8, 0, 10], [[5, 0, 0], [0, 0, 0]]).all()
    assert not w.obstacle_mask(np.array([[0.0, 0.0]])).any()


def test_points_visible_from_respects_radius():
    w = World(B, (Box([0, 0, 13], [4, 4, 26]),), uav_radius_m=0.5)
    ok = w.points_visible_from([-8, 0, 10], [[8, 0, 10], [-8, 8, 10], [-8, 0, 20]])
    assert ok.tolist() == [False, True, True]
    # Parallel to the y = 2 face: 0.4 m of clearance is too little for a 0.5 m radius, 0.6 m is enough.
    assert not w.points_visible_from([-8, 2.4, 10], [[8, 2.4, 10]])[0]
    assert w.points_visible_from([-8, 2.6, 10], [[8, 2.6, 10]])[0]
    # Endpoints inside the flight volume but too close to the wall are refused.
    assert not w.points_visible_from([-8, 8, 10], [[-14.8, 8, 10]])[0]


def test_random_boxes_seeded_and_keep_start_clear():
    start = np.array([-10.0, 0.0, 13.0])
    a = random_boxes(B, 15, (4, 4), 26, np.random.default_rng(5), keep_clear=[(start, 0.5)])
    b = random_boxes(B, 15, (4, 4), 26, np.random.default_rng(5), keep_clear=[(start, 0.5)])
    assert a == b and len(a) == 15
    w = World(B, a)
    assert w.signed_distance(start[None])[0] >= 0.5
    for box in a:
        lo, hi = box.xy_extent()
        assert lo[0] >= -15 and lo[1] >= -15 and hi[0] <= 15 and hi[1] <= 15
    with pytest.raises(ValueError, match="too crowded"):
        random_boxes(B, 500, (10, 10), 26, np.random.default_rng(0), keep_clear=[(start, 0.5)], max_tries=200)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n_boxes=st.integers(1, 12), z=st.floats(2.0, 26.0))
def test_line_of_sight_prefilter_gives_the_traced_answer_ray_by_ray(seed, n_boxes, z):
    """The bounding-box pre-filter only skips rays the sphere trace would call visible:
    line_of_sight equals the trace of every ray, on random worlds of boxes, spheres and
    cylinders (grazing rays included: cameras just above roofs, targets at box feet)."""
    rng = np.random.default_rng(seed)
    obstacles = list(random_boxes(B, n_boxes, (4, 4), 26, rng))
    obstacles.append(Sphere(rng.uniform(-10, 10, 3) * [1, 1, 0] + [0, 0, 6], 2.0))
    obstacles.append(Cylinder(rng.uniform(-10, 10, 2), 1.5, 0.0, 8.0))
    w = World(B, tuple(obstacles))
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    targets = grid.centers3d
    for _ in range(4):
        o = np.array([rng.uniform(-14, 14), rng.uniform(-14, 14), z])
        np.testing.assert_array_equal(w.line_of_sight(o, targets), w._trace_sight(o, targets))
    roof = obstacles[0]
    top = np.array([*roof.center_m[:2], roof.upper[2] + 1e-4])  # a camera grazing a roof
    np.testing.assert_array_equal(w.line_of_sight(top, targets), w._trace_sight(top, targets))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_boxes=st.integers(9, 30), z=st.floats(2.0, 26.0))
def test_line_of_sight_on_many_boxes_traces_only_the_near_ones_with_the_same_answer(seed, n_boxes, z):
    """With more than 8 boxes (all boxes), line_of_sight traces only the boxes that meet the
    look's bounding box: the answer equals the trace over every obstacle, ray by ray, for
    looks of a few metres (most boxes left out) and over the whole field, grazing included."""
    rng = np.random.default_rng(seed)
    obstacles = tuple(random_boxes(B, n_boxes, (3, 3), 26, rng, max_tries=20_000))
    w = World(B, obstacles)
    assert w._boxes_only and len(w._sight_boxes[0]) > 8
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    for _ in range(4):
        o = np.array([rng.uniform(-14, 14), rng.uniform(-14, 14), z])
        near = grid.centers3d[np.max(np.abs(grid.centers3d[:, :2] - o[:2]), axis=1) < rng.uniform(2, 8)]
        for targets in (near, grid.centers3d):
            np.testing.assert_array_equal(w.line_of_sight(o, targets), w._trace_sight(o, targets))
    roof = obstacles[0]
    top = np.array([*roof.center_m[:2], roof.upper[2] + 1e-4])  # a camera grazing a roof
    np.testing.assert_array_equal(w.line_of_sight(top, grid.centers3d), w._trace_sight(top, grid.centers3d))


def test_line_of_sight_settles_deep_crossings_without_the_trace_and_agrees_with_it():
    """Behind the thesis's central building most rays cross deep into it: the slab test
    settles them (the trace is not asked about them) and every verdict equals the trace's,
    also for a camera low beside a wall and for targets at the building's foot."""
    from unittest import mock

    from ipp_gym.scenario import build

    w = build("people_one_side", 0).world
    grid = Grid.from_extent((w.bounds.x_min, w.bounds.x_max), (w.bounds.y_min, w.bounds.y_max), 0.75)
    box = next(ob for ob in w.obstacles if isinstance(ob, Box) and ob.opaque)
    lo, hi = box.xy_extent()
    cams = [np.array([lo[0] - 6.0, box.center_m[1], 5.0]),  # beside a wall, below the roof
            np.array([lo[0] - 0.5 - 1e-5, box.center_m[1], 2.0]),  # a UAV radius from the wall
            np.array([*box.center_m[:2], box.upper[2] + 3.0])]  # above the roof
    settled = 0
    for o in cams:
        traced = []
        real = w._trace_sight
        with mock.patch.object(type(w), "_trace_sight", autospec=True,
                               side_effect=lambda self, oo, g, b=None: traced.append(len(g)) or real(oo, g, b)):
            got = w.line_of_sight(o, grid.centers3d)
        np.testing.assert_array_equal(got, w._trace_sight(o, grid.centers3d))
        settled += len(grid.centers3d) - sum(traced)
        if o[2] < box.upper[2]:
            assert (~got).sum() > 50  # the building hides a good part of the field
    assert settled > 0.3 * 3 * len(grid.centers3d)


def _compare_traces(seed: int, n_boxes: int) -> int:
    """Both traces of the same hard rays, compared; how many rays ran out of steps."""
    rng = np.random.default_rng(seed)
    boxes = tuple(random_boxes(B, n_boxes, (4, 6), 26, rng))
    w = World(B, boxes)
    grid = Grid.from_extent((-15, 15), (-15, 15), 0.75)
    unsettled = 0
    from ipp_gym.world import _trace_ray_boxes

    for box in boxes[:3]:
        lo, hi = box.lower, box.upper
        cams = [np.array([lo[0] - w.uav_radius_m - rng.uniform(0, 1e-4), rng.uniform(lo[1], hi[1]), rng.uniform(2, 25)]),
                np.array([rng.uniform(lo[0], hi[0]), hi[1] + w.uav_radius_m, rng.uniform(2, 25)]),
                np.array([*box.center_m[:2], hi[2] + rng.choice([1e-5, 1e-4, 0.3])])]
        for o in cams:
            near = grid.centers3d[np.max(np.abs(grid.centers3d[:, :2] - o[:2]), axis=1) < 9.0]
            for boxes_arg in (None, w._boxes[1]):
                vis, t = w._trace_sight(o, near, boxes_arg, vectorised=True, return_t=True)
                one, t1 = w._trace_sight(o, near, boxes_arg, vectorised=False, return_t=True)
                np.testing.assert_array_equal(one, vis)
                np.testing.assert_array_equal(t1.view(np.int64), t.view(np.int64))
            start = w.uav_radius_m if w._sight_start_inside(o, None) else 0.0
            c, h = (v.tolist() for v in w._boxes[1])
            unsettled += sum(not _trace_ray_boxes(o.tolist(), g, c, h, start)[2] for g in near.tolist())
    return unsettled


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n_boxes=st.integers(1, 6))
def test_one_ray_trace_in_python_floats_is_the_vectorised_trace_bit_for_bit(seed, n_boxes):
    """The few rays the slab tests leave are traced one by one in Python floats: every
    verdict and the distance where each trace stopped equal the vectorised trace's to the
    bit, for grazing rays (cameras a UAV radius off a wall, just above a roof, targets
    beyond a corner) that march the whole step budget and go on to the exact test."""
    _compare_traces(seed, n_boxes)


def test_the_one_ray_trace_comparison_meets_rays_that_run_out_of_steps():
    """The comparison's rays include the hard ones, that march the whole step budget."""
    assert sum(_compare_traces(s, 3) for s in range(3)) > 0


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n_boxes=st.integers(0, 6))
def test_one_point_signed_distance_and_float_bisection_match_the_array_forms(seed, n_boxes):
    """signed_distance_at (Python floats, worlds of boxes) equals signed_distance to the
    bit, inside boxes, outside the field and below the ground; and first_contact's
    one-by-one float bisection finds exactly (==) the batched array bisection's contact."""
    from ipp_gym.trajectory import State, Trajectory, first_contact

    rng = np.random.default_rng(seed)
    w = World(B, tuple(random_boxes(B, n_boxes, (4, 6), 26, rng)))
    pts = np.concatenate([rng.uniform([-17, -17, -1], [17, 17, 28], (300, 3)),
                          np.array([ob.center_m for ob in w.obstacles]).reshape(-1, 3)])
    ref = w.signed_distance(pts)
    contacts = 0
    one = np.array([w.signed_distance_at(*p) for p in pts.tolist()])
    np.testing.assert_array_equal(one, ref)
    for _ in range(10):
        tr = Trajectory.through(State(position=rng.uniform([-14, -14, 2], [14, 14, 25])),
                                rng.uniform([-16, -16, 0], [16, 16, 28], (2, 3)))  # walls, band: contacts
        for tol in (1e-3, 1e-5):
            batched = first_contact(tr, w.signed_distance, w.uav_radius_m, 0.05, z_min=w.min_height_m,
                                    z_max=w.max_height_m, tol=tol)
            floats = first_contact(tr, w.signed_distance, w.uav_radius_m, 0.05, z_min=w.min_height_m,
                                   z_max=w.max_height_m, tol=tol, clearance_at=w.signed_distance_at)
            assert floats == batched
            contacts += batched is not None
    assert contacts > 0  # the bisection ran (contacts with boxes, walls or the flight band)
    other = World(B, (Sphere(np.array([0.0, 0.0, 5.0]), 1.0),))  # not only boxes: the array field, one point
    assert not other.boxes_only and other.signed_distance_at(0.0, 0.0, 3.5) == other.signed_distance(
        np.array([[0.0, 0.0, 3.5]]))[0]


@pytest.mark.parametrize("n_points", [7, 500, 20_000])
def test_box_distance_row_by_row_is_the_broadcast_formula_bit_for_bit(n_points):
    """_box_distance works on the points' coordinate rows, every box at once for few points
    and box by box for many (``_BOX_BATCH_PAIRS``: both paths here); it equals the plain
    (N, K, 3) broadcast formula (numpy.linalg.norm of the positive part plus the
    non-positive part of the largest component, nearest box) to the bit; so does the wall
    distance."""
    from ipp_gym.world import _BOX_BATCH_PAIRS, _box_distance

    rng = np.random.default_rng(11)
    p = rng.uniform(-20, 20, (n_points, 3))
    assert (5 * n_points <= _BOX_BATCH_PAIRS) == (n_points < 20_000)
    c, h = rng.uniform(-10, 10, (5, 3)), rng.uniform(0.5, 6, (5, 3))
    q = np.abs(p[:, None, :] - c[None]) - h[None]
    plain = (np.linalg.norm(np.maximum(q, 0.0), axis=2) + np.minimum(q.max(axis=2), 0.0)).min(axis=1)
    np.testing.assert_array_equal(_box_distance(p, c, h), plain)
    qw = np.abs(p[:, :2] - B.center_xy) - B.half_xy
    wall = -(np.linalg.norm(np.maximum(qw, 0.0), axis=1) + np.minimum(qw.max(axis=1), 0.0))
    np.testing.assert_array_equal(B.wall_distance(p), wall)


def test_slab_interval_on_rows_is_the_plain_slab_formula():
    """The slab test on coordinate rows gives the plain (m, 3) formula's entry and exit
    times (numpy.nanmax/nanmin over the axes), rays parallel to faces and starts on faces
    included, for one start or one per segment, closed or open, clipped or not."""
    from ipp_gym.world import _slab_interval

    rng = np.random.default_rng(5)
    lo, hi = np.array([-2.0, -1.0, 0.0]), np.array([3.0, 2.0, 4.0])
    d = rng.uniform(-5, 5, (400, 3))
    d[rng.random((400, 3)) < 0.15] = 0.0  # parallel to a face
    for a in (np.array([-2.0, 0.5, 5.0]), rng.choice([-2.0, 0.0, 3.0, 4.0], (400, 3))):
        for closed in (True, False):
            for clip in (True, False):
                with np.errstate(divide="ignore", invalid="ignore"):
                    inv = 1.0 / d
                    ta, tb = (lo - a) * inv, (hi - a) * inv
                par = d == 0
                inside = ((a >= lo) & (a <= hi)) if closed else ((a > lo) & (a < hi))
                tmin = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
                tmax = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    want0, want1 = np.nanmax(tmin, axis=1), np.nanmin(tmax, axis=1)
                if clip:
                    want0, want1 = np.maximum(want0, 0.0), np.minimum(want1, 1.0)
                got0, got1 = _slab_interval(a, d, lo, hi, closed=closed, clip=clip)
                np.testing.assert_array_equal(got0, want0)
                np.testing.assert_array_equal(got1, want1)


@pytest.mark.parametrize("seed", range(6))
def test_grid_obstacle_mask_is_the_signed_distance_mask_cell_for_cell(seed):
    # the lattice form (a row test times a column test per box) against the definition,
    # sight_distance(centres at 1 cm) < 0, on random boxes, see-through ones and boxes whose
    # faces lie exactly on cell centres or whose base sits above the test height
    rng = np.random.default_rng(seed)
    bounds = Bounds(-15.0, 15.0, -15.0, 15.0, 30.0)
    grid = Grid(-15.0, -15.0, 0.75, 40, 40)
    boxes = list(random_boxes(bounds, 8, (3.0, 4.5), 10.0, rng))
    boxes.append(Box(center_m=[0.375, 0.375, 5.0], size_m=[1.5, 3.0, 10.0]))  # faces on centres
    boxes.append(Box(center_m=[-6.0, 6.0, 8.0], size_m=[4.0, 4.0, 2.0]))  # floating: no footprint
    boxes.append(Box(center_m=[6.0, -6.0, 5.0], size_m=[4.0, 4.0, 10.0], opaque=False))
    for obstacles in (boxes, boxes[:1], [boxes[-1]], []):
        w = World(bounds, tuple(obstacles))
        np.testing.assert_array_equal(w.grid_obstacle_mask(grid), w.obstacle_mask(grid.centers))
    w = World(bounds, tuple(boxes) + (Sphere(center_m=[3.0, 3.0, 0.0], radius_m=2.0),))  # not boxes only
    np.testing.assert_array_equal(w.grid_obstacle_mask(grid), w.obstacle_mask(grid.centers))
    assert w.grid_obstacle_mask(grid)[grid.cell_of(np.array([[3.0, 3.0]]))[0]]


@pytest.mark.parametrize("seed", range(4))
def test_rect_cells_are_the_cells_whose_centres_lie_in_the_rectangle(seed):
    from ipp_gym.scenario import rect_cells

    rng = np.random.default_rng(seed)
    grid = Grid(-15.0, -10.0, 0.75, 40, 27)
    c = grid.centers
    for _ in range(50):
        lo = rng.uniform([-16.0, -11.0], [14.0, 9.0])
        if rng.random() < 0.5:  # on the lattice, as the scenario's people are
            lo = np.array([grid.x_min, grid.y_min]) + np.round((lo - [grid.x_min, grid.y_min]) / 0.75) * 0.75
        hi = lo + rng.uniform(0.0, 6.0, 2)
        want = np.flatnonzero((c[:, 0] >= lo[0] - 1e-9) & (c[:, 0] < hi[0] - 1e-9)
                              & (c[:, 1] >= lo[1] - 1e-9) & (c[:, 1] < hi[1] - 1e-9))
        np.testing.assert_array_equal(rect_cells(grid, lo, hi), want)
