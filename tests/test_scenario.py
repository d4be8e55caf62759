import subprocess
import sys

import numpy as np
import pytest

from ipp_gym.config import list_scenarios, load_scenario, with_overrides
from ipp_gym.maps import GaussianProcessMap, OccupancyGridMap
from ipp_gym.metrics import precision_recall, rse, squared_error_parts, targets_found
from ipp_gym.maps_local import LocalGPMap
from ipp_gym.scenario import build


@pytest.mark.parametrize("name", list_scenarios())
def test_every_scenario_builds(name):
    inst = build(name, seed=0)
    assert inst.truth.shape == (inst.grid.n,)
    assert inst.world.signed_distance(inst.start_m[None])[0] >= inst.world.uav_radius_m
    belief = inst.new_belief()
    expect = {"gp": GaussianProcessMap, "local_gp": LocalGPMap, "og": OccupancyGridMap}[inst.config.map.type]
    assert isinstance(belief, expect)
    # nothing to find under a building, and the prior is low there
    assert not (inst.truth[inst.obstacle_mask] > 0).any()
    if inst.obstacle_mask.any() and not inst.finds_obstacles:
        assert belief.mean[inst.obstacle_mask].max() < belief.mean[~inst.obstacle_mask].max()
    if inst.finds_obstacles:  # the UAV knows no building at take-off: the prior is flat
        assert np.ptp(belief.mean) == pytest.approx(0.0, abs=1e-12)
    m = inst.metrics(belief)
    assert m["rse"] == pytest.approx(rse(belief.mean, inst.truth))
    assert m["targets_found"] == 0


def test_random_worlds_follow_the_seed():
    a, b, c = build("random_tall_15", 4), build("random_tall_15", 4), build("random_tall_15", 5)
    assert a.world.obstacles == b.world.obstacles and np.array_equal(a.truth, b.truth)
    assert a.world.obstacles != c.world.obstacles
    assert len(a.world.obstacles) == 15 and len(a.target_cells) == 7


def test_people_cover_two_by_two_cells_and_rse_at_start():
    inst = build("people_one_side", 0)
    # the released code's 0.75 m x 2 m people: 6 or 8 cells each (tests/test_fidelity.py)
    assert sorted(len(c) for c in inst.target_cells) == [6, 6, 6, 8, 8, 8, 8]
    assert np.all(inst.grid.centers[np.concatenate(inst.target_cells), 1] < 0)  # all on one side
    # RSE of a constant 0.1 prior against 50 target cells, no building: sqrt(0.81·50 + 0.01·1550)
    flat = with_overrides(load_scenario("people_one_side"), {"obstacles": []})
    b = build(flat, 0)
    assert b.metrics(b.new_belief())["rse"] == pytest.approx(np.sqrt(0.81 * 50 + 0.01 * 1550), rel=1e-9)


def test_truth_file_scenario(tmp_path):
    img = np.zeros((40, 40))
    img[5:7, 5:7] = 1.0
    img[30:33, 20:22] = 1.0
    np.save(tmp_path / "truth.npy", img)
    (tmp_path / "s.yaml").write_text("name: from_file\ntruth_file: truth.npy\n")
    inst = build(str(tmp_path / "s.yaml"), 0)
    assert sorted(len(c) for c in inst.target_cells) == [4, 6]
    assert inst.truth.sum() == 10


def test_metrics_closed_forms():
    truth = np.array([1.0, 1.0, 0.0, 0.0, 0.0])
    mean = np.array([0.9, 0.2, 0.6, 0.1, 0.0])
    assert rse(mean, truth) == pytest.approx(np.sqrt(0.01 + 0.64 + 0.36 + 0.01))
    assert precision_recall(mean, truth) == (0.5, 0.5)
    assert targets_found(mean, [np.array([0]), np.array([1]), np.array([0, 1])], 0.5) == 2
    # the three parts: people's cells, the ring (a person cell in it still counts as a person), the rest
    parts = squared_error_parts(mean, truth, near=np.array([True, False, True, False, False]))
    assert parts == pytest.approx({"person": 0.01 + 0.64, "near": 0.36, "far": 0.01})
    assert sum(parts.values()) == pytest.approx(rse(mean, truth) ** 2)


def test_rse_parts_near_mask_is_the_ring_around_people():
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "scripts"))
    from rse_parts import near_mask

    truth = np.zeros(25)
    truth[12] = 1.0  # the centre of a 5 x 5 grid
    ring = near_mask(truth, (5, 5), 1).reshape(5, 5)
    assert ring.sum() == 8 and not ring[2, 2] and ring[1:4, 1:4].sum() == 8
    assert near_mask(truth, (5, 5), 2).sum() == 24
    assert not near_mask(np.zeros(25), (5, 5), 3).any()


def test_demo_cli_writes_a_png(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "ipp_gym.cli", "demo", "--out", str(tmp_path), "--seed", "1"],
        capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    png = tmp_path / "people_one_side_seed1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import json

    curve = json.loads((tmp_path / "people_one_side_seed1.json").read_text())
    # the flight's shots changed the map (under the ch. 3 detector random heights do not
    # improve it: docs/fidelity.md)
    assert len(curve) > 1 and curve[-1]["rse"] != curve[0]["rse"]


def test_demo_cli_reports_unknown_scenario(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ipp_gym.cli", "demo", "--scenario", "nope", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "nope" in out.stdout and "people_one_side" in out.stdout
    assert "Traceback" not in out.stderr
