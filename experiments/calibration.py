"""Detector calibration: the thesis's Fig. 3.13 protocol run on the simulated detector.

``ipp-gym run fig3_13`` (``configs/experiments/fig3_13.yaml``, ``kind: calibration``) calls
:func:`run_calibration`.

What this module owns:

* **The protocol** (thesis l. 812-818): "100 flights were simulated in the environment shown
  in Figure 3.1 with a human mannequin placed below the UAV. The UAV takes off from a height
  of 2m, directly above the human mannequin and flies to a height of 26m vertically, while
  capturing images." Per scenario label and flight ``f`` (0 … ``flights`` − 1): the instance
  is built once, ``ipp_gym.scenario.build(scenario, seed + f)``, with the scenario's own
  targets replaced by the one mannequin (``mannequin``: a rectangle on the cell lattice,
  clear of the building); the detector draws from one generator per flight,
  ``numpy.random.default_rng([seed, f])`` (the same streams for every label: common random
  numbers); the UAV sits at the mannequin's centre and takes one image at every height
  ``h_start_m``, ``h_start_m + step_m``, …, ``h_end_m`` (both ends included), in that order.
* **The scoring** of each image, as the released code scores it (tmplanner_continuous
  ``src/grid_map.cpp``, ``GridMap::updateMapFromImage``): over the image's cells
  (``Measurement.cells``: the occlusion-aware footprint), a cell is *predicted a person* when
  its reading is > 0.1 (:data:`DETECTION_THRESHOLD`) and *is* a person when its ground truth
  is >= 0.5 (:data:`TRUTH_THRESHOLD`). TP, FP, FN are counted over those cells; precision =
  TP / (TP + FP), recall = TP / (TP + FN), F1 = 2PR / (P + R) (thesis 3.10-3.12).
  Convention for the empty cases: **F1 = 0 when TP = 0** (the code's 0/0 would be NaN; the
  thesis's curve reads 0 beyond h_sat); precision is NaN when the image predicts nothing
  (TP + FP = 0) and recall NaN when no person cell is in view (TP + FN = 0). Mean F1 (and
  its std, ddof 1) is over every flight; mean precision is over the images that predict
  something (the report gives their count), mean recall over the images that see the
  mannequin.
* **The report**: the files (``<results>/<name>/``, ``<name>_quick`` with ``--quick``)::

      calibration.json        the resolved config, each label's scenario, its detector's h_sat
      <label>.csv             one row per image: flight, height_m, tp, fp, fn, precision,
                              recall, f1 (floats by repr; NaN empty)
      report/<fig>.png, .svg  mean F1 ± one std against height per label, the chapter-3 fit
                              overlaid (scaled to the first label's peak); mean precision and
                              recall against height
      report/report.md        setup, the convention, a table per label, the claims

  and the claims per label (:func:`calibration_claims`): (a) the height of peak mean F1 lies
  in ``claims.peak_range_m``; (b) mean F1 is 0 at every height >= the detector's h_sat
  (:func:`detector_h_sat`); (c) mean F1 at the lowest height is below the peak (l. 780–781: "the
  classifier was observed to not detect the humans correctly when the image was taken at a
  very low height"). The report is written from the files (:func:`write_calibration_report`;
  ``ipp-gym report <results>/fig3_13`` rewrites it), never from memory of the run.

What it exposes: :class:`CalibrationConfig` (the config kind ``calibration``, an entry point
of ``ipp_gym.config_kinds``), :func:`run_calibration`, :func:`score_image`,
:func:`calibration_claims`; also :func:`write_calibration_report`, :func:`load_calibration`,
:func:`is_calibration`, :func:`detector_h_sat`, :func:`fit_curve`.

What it never knows: the detector's internals. It builds the instance with
:func:`ipp_gym.scenario.build` and only calls ``Sensor.shot`` / ``Sensor.measure``; the one
thing it reads from the sensor's config is the h_sat that claim (b) tests against.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, model_validator

from ipp_gym import configio
from ipp_gym.config import ScenarioConfig, load_scenario
from ipp_gym.configio import ConfigError, PositiveVec2, StrictModel, raise_errors
from ipp_gym.experiments.config import ScenarioRef, scenario_refs
from ipp_gym.experiments.harness import atomic_write, read_curve
from ipp_gym.scenario import build, rect_cells

__all__ = [
    "CalibrationConfig",
    "CalibrationRun",
    "CalibrationClaim",
    "Curve",
    "ImageScore",
    "DETECTION_THRESHOLD",
    "TRUTH_THRESHOLD",
    "CSV_COLUMNS",
    "run_calibration",
    "fly_calibration",
    "score_image",
    "calibration_claims",
    "write_calibration_report",
    "load_calibration",
    "is_calibration",
    "detector_h_sat",
    "fit_curve",
]

#: a cell whose reading is above this is predicted a person (the released code's threshold)
DETECTION_THRESHOLD = 0.1
#: a cell whose ground truth is at least this is a person
TRUTH_THRESHOLD = 0.5
#: the per-image CSV's columns
CSV_COLUMNS = ("flight", "height_m", "tp", "fp", "fn", "precision", "recall", "f1")
#: heights closer than this are the same height [m]
_H_EPS = 1e-9


# --------------------------------------------------------------------------- config


class Mannequin(StrictModel):
    """The one person under the UAV: an axis-aligned rectangle on the ground, on the cell
    lattice (it covers whole cells), clear of the building. The default, 1.5 m × 2.25 m
    (2 × 3 cells of 0.75 m: the released code's 0.75 × 2 m person strip as its cells mark
    it) centred at (8.25, 8.625), covers cells whole on the chapter-6 grid."""

    center_m: tuple[float, float] = Field((8.25, 8.625), description="centre (x, y) [m]; the UAV climbs above it")
    size_m: PositiveVec2 = Field((1.5, 2.25), description="(sx, sy) [m]")


class ChapterThreeFit(StrictModel):
    """The chapter-3 fit of Fig. 3.13 (thesis l. 868): F1 shape exp(−½((h − h_opt)/σ)²)
    below h_sat, 0 from h_sat up; plotted for comparison (scaled to the first label's peak)."""

    h_opt_m: float = Field(10.0, description="height of best F1 [m]")
    sigma_m: float = Field(10.0, gt=0, description="sigma_1 [m]")
    h_sat_m: float = Field(20.0, gt=0, description="saturation height [m]")


class CalibrationClaims(StrictModel):
    """The thresholds of the three claims tested per label."""

    peak_range_m: tuple[float, float] = Field((8.0, 12.0), description="(a) the peak's height must lie in it [m]")
    zero_tolerance: float = Field(0.0, ge=0, description="(b) a mean F1 <= this counts as 0")

    @model_validator(mode="after")
    def _ordered(self) -> "CalibrationClaims":
        lo, hi = self.peak_range_m
        if lo > hi:
            raise_errors([(("peak_range_m",), f"must be [low, high] (got [{lo:g}, {hi:g}])", [lo, hi])])
        return self


class CalibrationQuick(StrictModel):
    """What ``--quick`` changes."""

    flights: int | None = Field(None, ge=1)
    step_m: float | None = Field(None, gt=0)


class CalibrationConfig(StrictModel):
    """A detector calibration (``kind: calibration``): the Fig. 3.13 protocol per scenario."""

    kind: Literal["calibration"] = "calibration"
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$", description="names the results folder")
    description: str = ""
    thesis: str | None = Field(None, description="the thesis figure it reproduces")
    scenarios: tuple[ScenarioRef, ...] = Field(
        min_length=1, description="names or YAML paths, or {name, label, overrides}; the first is the default "
                                  "detector the fit is scaled to")
    flights: int = Field(100, ge=1, description="flights per scenario label")
    seed: int = Field(0, ge=0, description="flight f builds its instance with seed + f, its detector draws "
                                           "from default_rng([seed, f])")
    h_start_m: float = Field(2.0, gt=0, description="first image's height [m]")
    h_end_m: float = Field(26.0, gt=0, description="last image's height [m] (included)")
    step_m: float = Field(0.5, gt=0, description="height between images [m]")
    mannequin: Mannequin = Mannequin()
    fit: ChapterThreeFit = ChapterThreeFit()
    claims: CalibrationClaims = CalibrationClaims()
    table_every_m: float = Field(2.0, gt=0, description="report.md tabulates heights h_start + k * this")
    quick: CalibrationQuick | None = None

    @model_validator(mode="before")
    @classmethod
    def _resolve_refs(cls, data: Any, info: ValidationInfo) -> Any:
        """Scenario strings → refs; relative YAML paths against the config file's folder."""
        if not isinstance(data, dict):
            return data
        base = (info.context or {}).get("base_dir")
        scen = scenario_refs(data.get("scenarios"), Path(base) if base is not None else None)
        return data if scen is None else {**data, "scenarios": scen}

    @model_validator(mode="after")
    def _check(self) -> "CalibrationConfig":
        errors: list[tuple[tuple, str, Any]] = []
        if not self.h_end_m > self.h_start_m:
            errors.append((("h_end_m",), f"must be > h_start_m {self.h_start_m:g}", self.h_end_m))
        else:
            steps = (self.h_end_m - self.h_start_m) / self.step_m
            if abs(steps - round(steps)) > 1e-6:
                errors.append((("step_m",), f"the climb {self.h_start_m:g}-{self.h_end_m:g} m is not a whole number "
                               f"of steps ({steps:.6g})", self.step_m))
        labels = [s.key for s in self.scenarios]
        for i, lab in enumerate(labels):
            if lab in labels[:i]:
                errors.append((("scenarios", i, "label"), f"scenario {lab!r} appears twice: give each its own label",
                               lab))
        for i, ref in enumerate(self.scenarios):
            try:
                base = load_scenario(ref.name)
            except ConfigError as exc:
                errors.append((("scenarios", i, "name"), "; ".join(exc.errors), ref.name))
                continue
            try:
                if ref.overrides:
                    base = configio.with_overrides(base, ref.overrides)
            except ConfigError as exc:
                errors.append((("scenarios", i, "overrides"), "; ".join(exc.errors), None))
                continue
            problem = _mannequin_geometry_problem(base, self.mannequin)
            if problem is None:
                try:
                    problem = _mannequin_cells_problem(self.scenario_config(i), self.mannequin)
                except ConfigError as exc:
                    problem = "; ".join(exc.errors)
            if problem:
                errors.append((("mannequin",), f"in scenario {labels[i]!r}: {problem}", None))
        raise_errors(errors)
        return self

    # ------------------------------------------------------------------ derived
    def labels(self) -> list[str]:
        """The scenario labels, in order (the CSV names, the plot's lines)."""
        return [s.key for s in self.scenarios]

    def heights(self) -> np.ndarray:
        """Every image's height [m], h_start to h_end inclusive every step."""
        n = int(round((self.h_end_m - self.h_start_m) / self.step_m))
        return np.round(self.h_start_m + self.step_m * np.arange(n + 1), 9)

    def scenario_config(self, i: int) -> ScenarioConfig:
        """Scenario ``i`` with its overrides, its targets replaced by the mannequin (no random
        targets, no truth file)."""
        ref = self.scenarios[i]
        over: dict[str, Any] = configio.expand_dotted(ref.overrides) if ref.overrides else {}
        over = configio.deep_merge(over, {
            "targets": [{"center_m": list(self.mannequin.center_m), "size_m": list(self.mannequin.size_m)}],
            "random_targets": None,
            "truth_file": None,
        })
        return configio.with_overrides(load_scenario(ref.name), over)  # type: ignore[return-value]

    def quick_variant(self) -> "CalibrationConfig":
        """The calibration with its ``quick`` block applied, named ``<name>_quick``."""
        data = self.model_dump()
        data.pop("kind", None)
        q = self.quick or CalibrationQuick()
        data["name"] = f"{self.name}_quick"
        data["quick"] = None
        if q.flights is not None:
            data["flights"] = q.flights
        if q.step_m is not None:
            data["step_m"] = q.step_m
        return CalibrationConfig.model_validate(data)


def _mannequin_geometry_problem(cfg: ScenarioConfig, man: Mannequin) -> str | None:
    """What keeps the mannequin from lying on the field's cell lattice (None: nothing)."""
    (cx, cy), (sx, sy) = man.center_m, man.size_m
    lo, hi = (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)
    fx, fy, res = cfg.field.x_m, cfg.field.y_m, cfg.field.resolution_m
    if lo[0] < fx[0] - _H_EPS or hi[0] > fx[1] + _H_EPS or lo[1] < fy[0] - _H_EPS or hi[1] > fy[1] + _H_EPS:
        return f"the rectangle ({lo[0]:g}, {lo[1]:g})-({hi[0]:g}, {hi[1]:g}) m is not inside the field"
    for v, origin, what in ((lo[0], fx[0], "x"), (hi[0], fx[0], "x"), (lo[1], fy[0], "y"), (hi[1], fy[0], "y")):
        k = (v - origin) / res
        if abs(k - round(k)) > 1e-6:
            return (f"its {what} edge {v:g} m is not on the {res:g} m cell lattice: pick a centre and size "
                    "that cover whole cells")
    return None


def _mannequin_cells_problem(cfg: ScenarioConfig, man: Mannequin) -> str | None:
    """What keeps the mannequin (the one target of ``cfg``) from being seen whole: cells
    under an obstacle (None: nothing)."""
    (cx, cy), (sx, sy) = man.center_m, man.size_m
    lo, hi = (cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy + sy / 2)
    inst = build(cfg, 0)
    want = rect_cells(inst.grid, lo, hi).size
    got = sum(len(c) for c in inst.target_cells)
    if got != want:
        return f"{want - got} of its {want} cells lie under an obstacle: place it clear of the buildings"
    return None


def is_calibration(name_or_path: str | os.PathLike[str]) -> bool:
    """Whether ``name_or_path`` (an experiment name or a YAML path) is a calibration config
    (its ``kind:``), without validating it."""
    return configio.names_kind("experiment", name_or_path, "calibration")


def load_calibration(name_or_path: str | os.PathLike[str]) -> CalibrationConfig:
    """A calibration by name (``configs/experiments/<name>.yaml``) or path; raises ConfigError."""
    return configio.load_config(configio.find_config("experiment", name_or_path),  # type: ignore[return-value]
                                kind="calibration")


def detector_h_sat(cfg: ScenarioConfig) -> float | None:
    """The height from which the scenario's detector sees nothing [m]
    (:attr:`ipp_gym.config.SensorConfig.saturation_height`: ``sensor.objects.h_sat_m`` for
    type ``objects``, the drawing model's for the per-cell one; None for continuous readings
    and the rendering camera)."""
    return cfg.sensor.saturation_height


# --------------------------------------------------------------------------- scoring


@dataclass(frozen=True)
class ImageScore:
    """One image's counts and scores (see the module docstring for the convention)."""

    tp: int
    fp: int
    fn: int

    @property
    def precision(self) -> float:
        """TP / (TP + FP); NaN when the image predicts nothing."""
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else math.nan

    @property
    def recall(self) -> float:
        """TP / (TP + FN); NaN when no person cell is in the image."""
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else math.nan

    @property
    def f1(self) -> float:
        """2PR / (P + R); 0 when TP = 0."""
        if self.tp == 0:
            return 0.0
        p, r = self.precision, self.recall
        return 2.0 * p * r / (p + r)


def score_image(cells: np.ndarray, values: np.ndarray, truth: np.ndarray) -> ImageScore:
    """Score one image the released code's way: over ``cells`` (the image's flat cell
    indices) with their readings ``values``, a cell is predicted a person when its reading
    is > :data:`DETECTION_THRESHOLD` and is one when ``truth[cell]`` >=
    :data:`TRUTH_THRESHOLD`; returns the TP, FP, FN counts (and P, R, F1 from them)."""
    cells = np.asarray(cells, dtype=np.intp)
    pred = np.asarray(values, dtype=float) > DETECTION_THRESHOLD
    true = np.asarray(truth, dtype=float)[cells] >= TRUTH_THRESHOLD
    if pred.shape != true.shape:
        raise ValueError(f"score_image: {pred.size} readings for {true.size} cells")
    tp = int(np.count_nonzero(pred & true))
    return ImageScore(tp=tp, fp=int(np.count_nonzero(pred)) - tp, fn=int(np.count_nonzero(true)) - tp)


def fly_calibration(cfg: CalibrationConfig, i: int, *, progress: bool = False) -> list[dict]:
    """The images of scenario ``i``: one row per (flight, height), in flight then height order."""
    scenario = cfg.scenario_config(i)
    heights = cfg.heights()
    x, y = (float(v) for v in cfg.mannequin.center_m)
    rows: list[dict] = []
    flights = range(cfg.flights)
    if progress:
        from tqdm import tqdm

        flights = tqdm(flights, desc=cfg.labels()[i], unit="flight", leave=False)
    for f in flights:
        inst = build(scenario, cfg.seed + f)
        rng = np.random.default_rng([cfg.seed, f])
        for h in heights:
            shot = inst.sensor.shot(np.array([x, y, h]), inst.grid, inst.world, inst.obstacle_mask)
            m = inst.sensor.measure(shot, inst.truth, rng, targets=inst.target_cells)
            s = score_image(m.cells, m.values, inst.truth)
            rows.append({"flight": f, "height_m": float(h), "tp": s.tp, "fp": s.fp, "fn": s.fn,
                         "precision": s.precision, "recall": s.recall, "f1": s.f1})
    return rows


def _cell(v: Any) -> str:
    if isinstance(v, (bool, int, np.integer)):
        return str(int(v))
    v = float(v)
    return "" if math.isnan(v) else repr(v)


def _csv(rows: list[dict]) -> bytes:
    lines = [",".join(CSV_COLUMNS)] + [",".join(_cell(r[c]) for c in CSV_COLUMNS) for r in rows]
    return ("\n".join(lines) + "\n").encode()


# --------------------------------------------------------------------------- curves and claims


@dataclass(frozen=True)
class Curve:
    """One label's curves against height, over its flights."""

    label: str
    heights: np.ndarray
    f1_mean: np.ndarray
    f1_std: np.ndarray
    precision_mean: np.ndarray    # over the images that predict something (NaN: none does)
    precision_n: np.ndarray       # how many images that is, per height
    recall_mean: np.ndarray       # over the images that see the mannequin
    tp_mean: np.ndarray
    fp_mean: np.ndarray
    fn_mean: np.ndarray
    flights: int

    @classmethod
    def from_columns(cls, label: str, cols: dict[str, list[float]]) -> "Curve":
        h = np.asarray(cols["height_m"], dtype=float)
        heights = np.unique(np.round(h, 9))
        idx = np.searchsorted(heights, np.round(h, 9))
        flights = len(set(cols["flight"]))

        def per_height(name: str) -> list[np.ndarray]:
            v = np.asarray(cols[name], dtype=float)
            return [v[idx == k] for k in range(len(heights))]

        def nanmean(groups: list[np.ndarray]) -> np.ndarray:
            return np.array([float(np.mean(g[~np.isnan(g)])) if np.any(~np.isnan(g)) else math.nan for g in groups])

        f1 = per_height("f1")
        prec = per_height("precision")
        return cls(
            label=label, heights=heights,
            f1_mean=np.array([float(np.mean(g)) for g in f1]),
            f1_std=np.array([float(np.std(g, ddof=1)) if len(g) > 1 else 0.0 for g in f1]),
            precision_mean=nanmean(prec),
            precision_n=np.array([int(np.count_nonzero(~np.isnan(g))) for g in prec]),
            recall_mean=nanmean(per_height("recall")),
            tp_mean=np.array([float(np.mean(g)) for g in per_height("tp")]),
            fp_mean=np.array([float(np.mean(g)) for g in per_height("fp")]),
            fn_mean=np.array([float(np.mean(g)) for g in per_height("fn")]),
            flights=flights,
        )

    def at(self, h: float) -> int | None:
        """The index of height ``h`` (None if it was not flown)."""
        k = int(np.argmin(np.abs(self.heights - h))) if len(self.heights) else 0
        return k if len(self.heights) and abs(self.heights[k] - h) < 1e-6 else None


@dataclass(frozen=True)
class CalibrationClaim:
    """One claim about one label's mean F1 curve: ``verdict`` SUPPORTED, NOT SUPPORTED or
    NOT TESTED (``supported`` True, False, None), ``detail`` the measured numbers."""

    key: str
    text: str
    supported: bool | None
    detail: str
    label: str = ""

    @property
    def verdict(self) -> str:
        return {True: "SUPPORTED", False: "NOT SUPPORTED", None: "NOT TESTED"}[self.supported]

    def line(self) -> str:
        who = f"{self.label}: " if self.label else ""
        return f"{who}({self.key}) {self.text}: {self.verdict} — {self.detail}"


def calibration_claims(heights, f1_mean, h_sat: float | None, claims: CalibrationClaims | None = None,
                       label: str = "") -> list[CalibrationClaim]:
    """The three claims on one mean F1 curve (``f1_mean`` at ``heights``, ascending):

    (a) the height of peak mean F1 lies within ``claims.peak_range_m`` (the first height of
        the maximum; not supported when F1 is 0 everywhere);
    (b) mean F1 is 0 (at most ``claims.zero_tolerance``) at every height >= ``h_sat``
        (NOT TESTED when h_sat is None or the climb ends below it);
    (c) mean F1 at the lowest height is below the peak.
    """
    c = claims or CalibrationClaims()
    h = np.asarray(heights, dtype=float)
    f = np.asarray(f1_mean, dtype=float)
    if h.shape != f.shape or not h.size:
        raise ValueError("calibration_claims: heights and f1_mean must be non-empty and of one length")
    k = int(np.argmax(f))
    peak_h, peak = float(h[k]), float(f[k])
    lo, hi = c.peak_range_m
    out = []
    if peak <= 0:
        out.append(CalibrationClaim("a", f"the height of peak mean F1 lies within [{lo:g}, {hi:g}] m", False,
                                    "mean F1 is 0 at every height: there is no peak", label))
    else:
        out.append(CalibrationClaim("a", f"the height of peak mean F1 lies within [{lo:g}, {hi:g}] m",
                                    bool(lo - _H_EPS <= peak_h <= hi + _H_EPS),
                                    f"peak mean F1 {peak:.3f} at {peak_h:g} m", label))
    text_b = ("mean F1 is 0 at every height >= the detector's h_sat"
              + (f" ({h_sat:g} m)" if h_sat is not None else ""))
    if h_sat is None:
        out.append(CalibrationClaim("b", text_b, None, "the detector states no h_sat", label))
    else:
        above = h >= h_sat - _H_EPS
        if not above.any():
            out.append(CalibrationClaim("b", text_b, None, f"the climb ends at {h[-1]:g} m, below h_sat", label))
        else:
            j = int(np.argmax(np.where(above, f, -np.inf)))
            worst = float(f[j])
            ok = bool(worst <= c.zero_tolerance)
            detail = (f"mean F1 is 0 at all {int(above.sum())} heights {h[above][0]:g}-{h[above][-1]:g} m" if worst == 0
                      else f"max mean F1 over {h[above][0]:g}-{h[above][-1]:g} m is {worst:.3g} at {h[j]:g} m"
                      + (f" (tolerance {c.zero_tolerance:g})" if c.zero_tolerance else ""))
            out.append(CalibrationClaim("b", text_b, ok, detail, label))
    low = float(f[0])
    out.append(CalibrationClaim("c", f"mean F1 at the lowest height ({h[0]:g} m) is below the peak",
                                bool(low < peak), f"mean F1 {low:.3f} at {h[0]:g} m vs peak {peak:.3f} at {peak_h:g} m",
                                label))
    return out


def fit_curve(h, fit: ChapterThreeFit | None = None) -> np.ndarray:
    """The chapter-3 fit's F1 shape: exp(−½((h − h_opt)/σ)²) for h < h_sat, 0 from h_sat."""
    fit = fit or ChapterThreeFit()
    h = np.asarray(h, dtype=float)
    return np.where(h < fit.h_sat_m, np.exp(-0.5 * ((h - fit.h_opt_m) / fit.sigma_m) ** 2), 0.0)


# --------------------------------------------------------------------------- run and report


@dataclass
class CalibrationRun:
    """What :func:`run_calibration` did and wrote."""

    folder: Path
    csvs: dict[str, Path]
    images: int
    wall_s: float
    plots: list[Path] = field(default_factory=list)
    report: Path | None = None
    claims: list[CalibrationClaim] = field(default_factory=list)
    curves: dict[str, Curve] = field(default_factory=dict)


def run_calibration(cfg: CalibrationConfig, results: str | os.PathLike[str] = "results", *,
                    progress: bool = False, report: bool = True) -> CalibrationRun:
    """Fly the protocol for every scenario label, write ``<results>/<name>/<label>.csv`` and
    ``calibration.json``, then (``report``) the plot and report.md from those files."""
    folder = Path(results) / cfg.name
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    labels = cfg.labels()
    csvs: dict[str, Path] = {}
    meta: dict[str, Any] = {}
    images = 0
    for i, label in enumerate(labels):
        scenario = cfg.scenario_config(i)
        rows = fly_calibration(cfg, i, progress=progress)
        images += len(rows)
        csvs[label] = folder / f"{label}.csv"
        atomic_write(csvs[label], _csv(rows))
        meta[label] = {"csv": csvs[label].name, "sensor_type": scenario.sensor.type,
                       "h_sat_m": detector_h_sat(scenario), "scenario": scenario.model_dump(mode="json")}
    wall = time.perf_counter() - t0
    from ipp_gym import __version__ as version

    record = {"kind": "calibration", "config": cfg.model_dump(mode="json"), "labels": meta, "images": images,
              "wall_s": wall, "ipp_gym": version, "created": datetime.now(timezone.utc).isoformat()}
    atomic_write(folder / "calibration.json", (json.dumps(record, indent=2) + "\n").encode())
    run = CalibrationRun(folder=folder, csvs=csvs, images=images, wall_s=wall)
    if report:
        rep = write_calibration_report(folder)
        run.plots, run.report, run.claims, run.curves = rep["plots"], rep["report"], rep["claims"], rep["curves"]
    return run


def _f(x: float, digits: int = 3) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def write_calibration_report(folder: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The plot, report.md and claims of a calibration results folder, from its files
    (``calibration.json`` and the CSVs). Returns ``plots``, ``report``, ``claims``,
    ``curves``, ``markdown``."""
    folder = Path(folder)
    record_path = folder / "calibration.json"
    if not record_path.is_file():
        raise FileNotFoundError(f"no calibration results in {folder} (calibration.json is missing)")
    record = json.loads(record_path.read_text())
    conf = record["config"]
    claims_cfg = CalibrationClaims.model_validate(conf.get("claims", {}))
    fit = ChapterThreeFit.model_validate(conf.get("fit", {}))
    out_dir = Path(out) if out is not None else folder / "report"
    curves: dict[str, Curve] = {}
    claims: list[CalibrationClaim] = []
    for label, m in record["labels"].items():
        curves[label] = cur = Curve.from_columns(label, read_curve(folder / m["csv"]))
        claims += calibration_claims(cur.heights, cur.f1_mean, m["h_sat_m"], claims_cfg, label=label)
    name = conf["name"]
    stem = name.removesuffix("_quick")  # the quick variant's plot has the figure's name too
    plots = _plot(curves, record, fit, out_dir / stem)
    md = _markdown(curves, claims, record, fit, claims_cfg, plots[0].name)
    report = out_dir / "report.md"
    atomic_write(report, md.encode())
    return {"plots": plots, "report": report, "claims": claims, "curves": curves, "markdown": md}


def _fit_scale(curves: dict[str, Curve], fit: ChapterThreeFit) -> tuple[str, float, float]:
    """(label, its peak mean F1, the factor) scaling the fit to the first label's peak."""
    first = next(iter(curves.values()))
    peak = float(np.max(first.f1_mean))
    shape_max = float(np.max(fit_curve(first.heights, fit)))
    return first.label, peak, (peak / shape_max if shape_max > 0 else 0.0)


def _plot(curves: dict[str, Curve], record: dict, fit: ChapterThreeFit, stem: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    conf = record["config"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12.0, 4.4), dpi=110)
    for n, cur in enumerate(curves.values()):
        colour = f"C{n % 10}"
        ax.plot(cur.heights, cur.f1_mean, color=colour, lw=1.8, marker=".", ms=4,
                label=f"{cur.label} (n = {cur.flights} flights)")
        ax.fill_between(cur.heights, cur.f1_mean - cur.f1_std, cur.f1_mean + cur.f1_std, color=colour, alpha=0.18,
                        lw=0)
        ax2.plot(cur.heights, cur.precision_mean, color=colour, lw=1.6, label=f"{cur.label}: precision")
        ax2.plot(cur.heights, cur.recall_mean, color=colour, lw=1.6, ls="--", label=f"{cur.label}: recall")
    label, peak, scale = _fit_scale(curves, fit)
    hh = np.linspace(conf["h_start_m"], conf["h_end_m"], 600)
    ax.plot(hh, scale * fit_curve(hh, fit), color="k", lw=1.2, ls=":",
            label=(f"ch. 3 fit: exp(-½((h-{fit.h_opt_m:g})/{fit.sigma_m:g})²), 0 from {fit.h_sat_m:g} m,\n"
                   f"scaled to {label}'s measured peak ({peak:.2f})"))
    title = conf["name"] + (f" — thesis {conf['thesis']}" if conf.get("thesis") else "")
    ax.set_title(f"{title}: F1 per image, mean ± 1 std", fontsize=10)
    ax.set_xlabel("Height (m)")
    ax.set_ylabel("F1 score")
    ax2.set_title("Mean precision (images that predict a person) and recall", fontsize=10)
    ax2.set_xlabel("Height (m)")
    ax2.set_ylabel("Precision / recall")
    for a in (ax, ax2):
        a.set_xlim(conf["h_start_m"], conf["h_end_m"])
        a.set_ylim(-0.02, 1.05)
        a.grid(alpha=0.3)
        a.legend(fontsize=7.5, frameon=False, loc="upper right")
    fig.tight_layout()
    from ipp_gym.experiments.report import save_plot

    return save_plot(fig, stem)


def _markdown(curves: dict[str, Curve], claims: list[CalibrationClaim], record: dict, fit: ChapterThreeFit,
              claims_cfg: CalibrationClaims, plot_name: str) -> str:
    conf = record["config"]
    man = conf["mannequin"]
    n_h = len(next(iter(curves.values())).heights)
    title = conf["name"] + (f" — thesis {conf['thesis']}" if conf.get("thesis") else "")
    lines = [f"# {title}: detector calibration", ""]
    if conf.get("description"):
        lines += [conf["description"], ""]
    lines += [
        "## Setup",
        "",
        "The thesis's protocol (l. 812-818): the UAV takes off 2 m directly above a human mannequin and climbs "
        "vertically to 26 m, capturing images; each image is scored on the field's cells.",
        "",
        f"- {conf['flights']} flights per label; flight f builds the instance with seed {conf['seed']} + f and draws "
        f"the detector from `numpy.random.default_rng([{conf['seed']}, f])` (the same streams for every label).",
        f"- Heights {conf['h_start_m']:g}-{conf['h_end_m']:g} m every {conf['step_m']:g} m ({n_h} images a flight), "
        f"the UAV at (x, y) = ({man['center_m'][0]:g}, {man['center_m'][1]:g}) m.",
        f"- The mannequin: a {man['size_m'][0]:g} m x {man['size_m'][1]:g} m rectangle centred under the UAV, "
        "on the cell lattice (whole cells); the scenario's own targets are replaced by it.",
        f"- {record['images']} images in {record['wall_s']:.1f} s (ipp-gym {record.get('ipp_gym', '?')}).",
        "",
        "| label | scenario | sensor type | detector h_sat (m) |",
        "|---|---|---|---|",
    ]
    for label, m in record["labels"].items():
        hs = m["h_sat_m"]
        lines.append(f"| {label} | {m['scenario']['name']} | {m['sensor_type']} | {'–' if hs is None else f'{hs:g}'} |")
    lines += [
        "",
        "## Scoring (the released code's convention)",
        "",
        "As tmplanner_continuous `GridMap::updateMapFromImage` scores an image: over the image's cells (the "
        f"occlusion-aware footprint), a cell is predicted a person when its reading is > {DETECTION_THRESHOLD:g} and "
        f"is a person when its ground truth is >= {TRUTH_THRESHOLD:g}. TP, FP, FN count those cells; precision = "
        "TP/(TP+FP), recall = TP/(TP+FN), F1 = 2PR/(P+R). **F1 = 0 when TP = 0** (the code's 0/0 would be NaN; the "
        "thesis's curve reads 0 beyond h_sat). Precision is NaN when an image predicts nothing: the mean precision "
        "is over the images that predict something (their count is given); recall is over the images that see the "
        "mannequin. Mean F1 and its std (ddof 1) are over every flight.",
        "",
        f"![F1 against height]({plot_name})",
        "",
        f"The dotted curve is the chapter-3 fit (l. 868: h_opt {fit.h_opt_m:g} m, sigma_1 {fit.sigma_m:g} m, h_sat "
        f"{fit.h_sat_m:g} m), its shape scaled to the first label's measured peak mean F1.",
        "",
        "## Claims",
        "",
        "(a) the height of peak mean F1 lies within "
        f"[{claims_cfg.peak_range_m[0]:g}, {claims_cfg.peak_range_m[1]:g}] m (the fit's h_opt {fit.h_opt_m:g} m); "
        "(b) mean F1 is 0 at every height >= the detector's h_sat (\"there is a saturation height beyond which the "
        "classifier fails completely\", l. 818–819); (c) mean F1 at the lowest height is below the peak (\"the classifier "
        "was observed to not detect the humans correctly when the image was taken at a very low height\", l. 780–781).",
        "",
    ]
    lines += [f"- {c.line()}" for c in claims]
    every = float(conf.get("table_every_m", 2.0))
    for label, cur in curves.items():
        lines += ["", f"## {label}", "",
                  "| height (m) | mean F1 | std F1 | mean precision (images) | mean recall | mean TP | mean FP | mean FN |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for k, h in enumerate(cur.heights):
            q = (h - conf["h_start_m"]) / every
            if abs(q - round(q)) > 1e-6 and k != len(cur.heights) - 1:
                continue
            lines.append(f"| {h:g} | {_f(cur.f1_mean[k])} | {_f(cur.f1_std[k])} | {_f(cur.precision_mean[k])} "
                         f"({int(cur.precision_n[k])}) | {_f(cur.recall_mean[k])} | {_f(cur.tp_mean[k], 2)} | "
                         f"{_f(cur.fp_mean[k], 2)} | {_f(cur.fn_mean[k], 2)} |")
    return "\n".join(lines) + "\n"
