"""The detector calibration (Fig. 3.13, ``ipp-gym run fig3_13``): the image scoring against
hand-counted examples, the claims on synthetic curves, the quick run's files, determinism,
the config's checks and the command line."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from ipp_gym.configio import ConfigError, validate_file
from ipp_gym.experiments.calibration import (
    CSV_COLUMNS,
    CalibrationClaims,
    CalibrationConfig,
    calibration_claims,
    detector_h_sat,
    fit_curve,
    is_calibration,
    load_calibration,
    run_calibration,
    score_image,
)
from ipp_gym.experiments.config import list_experiments, load_experiment
from ipp_gym.experiments.harness import read_curve


def _tiny(**extra) -> CalibrationConfig:
    data = dict(name="tiny", scenarios=["one_building"], flights=3, step_m=4.0)
    data.update(extra)
    return CalibrationConfig.model_validate(data)


# --------------------------------------------------------------------------- scoring


def test_score_counts_by_hand():
    truth = np.zeros(10)
    truth[[2, 3, 4]] = 1.0                       # the person: cells 2, 3, 4
    cells = np.array([1, 2, 3, 4, 5, 6])         # the image
    values = np.array([0.9, 1.0, 0.05, 0.5, 0.11, 0.1])
    # predicted (> 0.1): 1, 2, 4, 5 (6 reads exactly 0.1: not predicted); persons: 2, 3, 4
    s = score_image(cells, values, truth)
    assert (s.tp, s.fp, s.fn) == (2, 2, 1)
    assert s.precision == pytest.approx(0.5) and s.recall == pytest.approx(2 / 3)
    assert s.f1 == pytest.approx(2 * 0.5 * (2 / 3) / (0.5 + 2 / 3))
    assert s.f1 == pytest.approx(2 * 2 / (2 * 2 + 2 + 1))


def test_score_tp_zero_is_f1_zero():
    truth = np.zeros(6)
    truth[0] = 1.0
    # nothing predicted: precision undefined, recall 0, F1 0 (not NaN)
    s = score_image(np.array([0, 1, 2]), np.array([12 / 255, 12 / 255, 0.0]), truth)
    assert (s.tp, s.fp, s.fn) == (0, 0, 1)
    assert math.isnan(s.precision) and s.recall == 0.0 and s.f1 == 0.0
    # only false alarms
    s = score_image(np.array([0, 1, 2]), np.array([0.0, 1.0, 1.0]), truth)
    assert (s.tp, s.fp, s.fn) == (0, 2, 1) and s.precision == 0.0 and s.f1 == 0.0
    # no person in the image: recall undefined, F1 still 0
    s = score_image(np.array([1, 2]), np.array([1.0, 0.0]), truth)
    assert (s.tp, s.fp, s.fn) == (0, 1, 0) and math.isnan(s.recall) and s.f1 == 0.0
    # truth is a person from 0.5 up
    s = score_image(np.array([3]), np.array([1.0]), np.array([0, 0, 0, 0.5]))
    assert (s.tp, s.fp, s.fn) == (1, 0, 0) and s.f1 == 1.0


def test_score_rejects_mismatched_lengths():
    with pytest.raises(ValueError):
        score_image(np.array([0, 1]), np.array([1.0]), np.zeros(3))


# --------------------------------------------------------------------------- claims


H = np.arange(2.0, 26.01, 0.5)


def _verdicts(f1, h_sat=20.0, **kw):
    return {c.key: c.supported for c in calibration_claims(H, f1, h_sat, CalibrationClaims(**kw))}


def test_claims_on_the_thesis_shaped_curve():
    f1 = 0.8 * fit_curve(H)                      # peaks at 10 m, 0 from 20 m
    assert _verdicts(f1) == {"a": True, "b": True, "c": True}


def test_claim_a_fails_for_a_low_peak():
    f1 = np.where(H < 20, np.exp(-0.5 * ((H - 4.0) / 3.0) ** 2), 0.0)   # peaks at 4 m
    v = _verdicts(f1)
    assert v["a"] is False and v["b"] is True and v["c"] is True
    lines = [c.line() for c in calibration_claims(H, f1, 20.0)]
    assert "NOT SUPPORTED" in lines[0] and "at 4 m" in lines[0]


def test_claim_b_fails_when_nonzero_above_h_sat():
    f1 = 0.8 * np.exp(-0.5 * ((H - 10.0) / 10.0) ** 2)   # never drops to 0
    v = _verdicts(f1)
    assert v["a"] is True and v["b"] is False
    assert _verdicts(f1, h_sat=30.0)["b"] is None        # the climb ends below h_sat: not tested
    assert _verdicts(f1, h_sat=None)["b"] is None
    small = 0.8 * fit_curve(H) + np.where(H >= 20, 1e-3, 0.0)
    assert _verdicts(small)["b"] is False and _verdicts(small, zero_tolerance=1e-2)["b"] is True


def test_claim_c_fails_when_the_lowest_height_is_best():
    f1 = np.where(H < 20, 1.0 - H / 30, 0.0)             # best at 2 m
    v = _verdicts(f1)
    assert v["a"] is False and v["c"] is False
    zero = _verdicts(np.zeros_like(H))
    assert zero == {"a": False, "b": True, "c": False}


# --------------------------------------------------------------------------- config


def test_shipped_config():
    cfg = load_calibration("fig3_13")
    assert is_calibration("fig3_13") and not is_calibration("fig6_11") and not is_calibration("nope")
    assert "fig3_13" not in list_experiments() and "fig6_11" in list_experiments()
    assert validate_file("fig3_13") == []
    with pytest.raises(ConfigError, match="calibration"):
        load_experiment("fig3_13")
    assert cfg.flights == 100 and cfg.claims.peak_range_m == (8.0, 12.0)
    h = cfg.heights()
    assert h[0] == 2.0 and h[-1] == 26.0 and len(h) == 49
    assert cfg.labels() == ["one_building", "per_cell"]
    quick = cfg.quick_variant()
    assert quick.name == "fig3_13_quick" and quick.flights == 10 and len(quick.heights()) == 25
    for i in range(len(cfg.scenarios)):
        sc = cfg.scenario_config(i)
        assert len(sc.targets) == 1 and sc.targets[0].center_m == cfg.mannequin.center_m
        assert detector_h_sat(sc) == 20.0
    assert cfg.scenario_config(1).sensor.type in ("per_cell", "simulated")


@pytest.mark.parametrize("extra, where", [
    (dict(step_m=0.7), "step_m"),
    (dict(h_end_m=1.0), "h_end_m"),
    (dict(mannequin={"center_m": [8.0, 8.625], "size_m": [1.5, 2.25]}), "lattice"),
    (dict(mannequin={"center_m": [0.0, 0.0], "size_m": [1.5, 1.5]}), "obstacle"),
    (dict(mannequin={"center_m": [15.0, 0.0], "size_m": [1.5, 1.5]}), "inside the field"),
    (dict(scenarios=["one_building", "one_building"]), "twice"),
    (dict(scenarios=[{"name": "one_building", "overrides": {"sensor": {"type": "nope"}}}]), "overrides"),
    (dict(claims={"peak_range_m": [12, 8]}), "peak_range_m"),
])
def test_bad_configs_name_the_problem(extra, where, tmp_path):
    import yaml

    data = dict(kind="calibration", name="bad", scenarios=["one_building"])
    data.update(extra)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    errors = validate_file(path)
    assert errors and any(where in e for e in errors), errors


# --------------------------------------------------------------------------- runs


def test_quick_variant_writes_csv_plot_and_report(tmp_path):
    cfg = load_calibration("fig3_13").quick_variant()
    run = run_calibration(cfg, tmp_path)
    folder = tmp_path / "fig3_13_quick"
    assert run.folder == folder and run.images == 2 * 10 * 25
    for label in ("one_building", "per_cell"):
        cols = read_curve(folder / f"{label}.csv")
        assert tuple(cols) == CSV_COLUMNS and len(cols["f1"]) == 250
        assert min(cols["height_m"]) == 2.0 and max(cols["height_m"]) == 26.0
        f1 = np.asarray(cols["f1"])
        assert np.all((f1 >= 0) & (f1 <= 1)) and not np.isnan(f1).any()
    for ext in (".png", ".svg"):
        assert (folder / "report" / f"fig3_13{ext}").stat().st_size > 1000
    md = (folder / "report" / "report.md").read_text()
    assert "F1 = 0 when TP = 0" in md and "## per_cell" in md and "| 10 |" in md
    assert len(run.claims) == 6 and all(c.verdict in ("SUPPORTED", "NOT SUPPORTED") for c in run.claims)
    # above h_sat no detector sees anything: (b) holds for both
    assert all(c.supported for c in run.claims if c.key == "b")


def test_same_seed_same_csv(tmp_path):
    cfg = _tiny()
    a = run_calibration(cfg, tmp_path / "a", report=False)
    b = run_calibration(cfg, tmp_path / "b", report=False)
    assert a.csvs["one_building"].read_bytes() == b.csvs["one_building"].read_bytes()
    c = run_calibration(_tiny(seed=1), tmp_path / "c", report=False)
    assert c.csvs["one_building"].read_bytes() != a.csvs["one_building"].read_bytes()


def _cli(args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "ipp_gym.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_cli_run_and_errors(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_text("kind: calibration\nname: cal\nscenarios: [one_building]\nflights: 2\nstep_m: 6\n")
    r = _cli(["run", path, "--results", tmp_path / "res", "--no-progress"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "report:" in r.stdout and "(a) the height of peak mean F1" in r.stdout
    assert (tmp_path / "res" / "cal" / "report" / "cal.png").is_file()
    r = _cli(["report", tmp_path / "res" / "cal"], tmp_path)
    assert r.returncode == 0, r.stderr
    path.write_text("kind: calibration\nname: cal\nscenarios: [one_building]\nflights: 0\n")
    r = _cli(["run", path, "--results", tmp_path / "res"], tmp_path)
    assert r.returncode == 2 and "flights: must be >= 1" in r.stderr
