"""Builds docs/fidelity.md: the hand-written setup and explanations below, the tables from
the results (scripts/fidelity_table.py). Run from the repository root after
scripts/thesis_figures.sh:  python docs/fidelity_figures.py results > docs/fidelity.md
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from fidelity_table import THESIS, sensitivity, summary, tables  # noqa: E402

HEAD = Path(__file__).with_name("fidelity_head.md")

VARIANCE_NOTE = """Issue 25 and this figure: the variance objective ignores the readings and has no height
weighting, so its flights and the trace its claims test are the same under either
detector (checked: a 60 s `ipp_variance` flight on `random_small_15` and on
`people_one_side`, seed 0, gives the same trace curve, bit for bit, under the per-cell and
the object-level detector); only the RSE and the people found move. Where the table below
has fewer trials than the thesis, the re-run was stopped for time.
"""

FIGURES = [
    ("fig6_1", "Fig. 6.1 — hard vs logistic collision penalty", """
**Thesis** (l. 1596–1615): 100 trials each of 250 s on the Fig. 5.10 world, variance
reduction as the objective, "uncertainty in the GP map ... plotted against run time". "CMAES
is capable of solving the IPP problem computationally faster by using a hard constraint";
"Both penalty functions successfully planned collision free paths"; "The uncertainty for
hard constraint drops faster"; average standard deviation 18.864 (hard) vs 24.473 (logistic).

**Here**: `ipp_variance` with `penalty: hard` and `penalty: logistic`, both aggregated as
the released code does (4 Hz samples, 25 each), `time_axis: run` (the UAV hovers while it
plans, its camera on, and the budget counts it). Remaining differences: planning time is
this machine's (2 cores, 2 workers), not the thesis's, and not constant: the 200 trials ran
in three sittings, and the last 106 of them (seeds 47–99 of each arm, interleaved) shared
the cores with other work, so their plans took longer in wall time (both arms alike); the thesis's hard constraint "3.7"
in the released code is a −25 per sample within 0.5 m, the logistic one is only reached
from its `testFunctions` (so the thesis's logistic runs used a build we do not have).
{VARIANCE_NOTE}Re-run for issue 25 at the thesis's count (100 + 100 flights, from a frozen install of
3ffb36d, in three sittings, on 1 or 2 workers sharing the cores with other work part of the
time: both arms alike, but the run-time axis and plan times are this loaded machine's). Its previous run at the thesis's count (100 + 100 flights, the per-cell detector;
the previous page) found: hard faster than logistic in plan time not supported (p = 0.61);
both collision free (supported); the trace of hard lower not supported (p = 0.40); its band
std lower not supported (p = 0.58). Those claims are about the trace and the plan time,
which the detector does not change (above); the re-run adds the per-agent facts (RSE against
the prior, shot heights, people found) under the object-level detector.
"""),
    ("fig6_4", "Fig. 6.4 — 5 vs 15 small (13 m) random obstacles", """
**Thesis** (l. 1625–1645): 100 flights per density, 300 s, variance objective; "as the
number of obstacles increases, the initial variance decreases"; "all the environments
result in approximately the same variance after a run time of 300s".

**Here**: `random_small_5`, `random_small_15` (4 × 4 × 13 m boxes drawn from each seed),
flight time (the claims are not about computation; run time would make them depend on the
machine). The equivalence margin, 50 trace units (under 2 % of the prior trace), was
written in the YAML before the run; it proved loose against the final traces themselves
(about 40 in both worlds), so its support is weak evidence: the measured difference of the
means is the figure to read (40.3 against 43.0 over 100 trials each: 6.5 %, the denser
world ending higher; that difference is itself clear, two-sided Welch t-test on the final
traces p = 4e-24: "approximately the same" within 50, not the same). It stays as written, not re-tuned after the
fact.
{VARIANCE_NOTE}"""),
    ("fig6_5", "Fig. 6.5 — 5 vs 15 tall (26 m) random obstacles", """
**Thesis** (l. 1646–1660): as Fig. 6.4 with 26 m buildings; the initial variance falls with
the number of obstacles, and with more obstacles "the planner finds it increasingly
difficult to decrease the variance".

**Here**: `random_tall_5`, `random_tall_15`, flight time.
{VARIANCE_NOTE}"""),
    ("fig6_9", "Fig. 6.9 — coverage at 10, 15 and 20 m", """
**Thesis** (l. 1745–1785): coverage from and back to (−10, 0, h), one pass, 150 s; "as
altitude increases, the performance of the coverage planner decreases"; 10 m is best and is
used for the benchmarks. No trial count is given: 25, as for the benchmarks.

**Here**: one pass, start = end = (−10, 0, h), then it lands (the landing is a
reconstruction). The detector is the object-level one. At 20 m it is at its saturation
height (s(20) = 0: it never fires), so the 20 m pass only reads "no person" everywhere and
the map ends near the all-zero map's RSE (7.07); at 15 m a person in view is seen with
recall 0.72 (0.90 at 10 m), over a larger footprint.
"""),
    ("fig6_10", "Fig. 6.10 — adaptive (UCB) vs non-adaptive (variance) IPP", """
**Thesis** (l. 1790–1806): 25 experiments each on the Fig. 5.10 world: "both planners
behave the same at the beginning and then saturates at different values", the adaptive
one lower; "if the victims are uniformly scattered in the environment, an adaptive planner
performs like a non-adaptive planner".

**Here**: `ipp` (UCB acquisition, eq. 5.8's height weight N(h; 10 m, 7 m)) and
`ipp_variance`, on `people_one_side` and on `people_scattered` (the released world's
"Scattered Humans"). The margins (0.2 RSE, below the thesis's band std of its GP runs) were
written in the YAML before the run.
"""),
    ("fig6_11", "Fig. 6.11 — IPP vs coverage at 10 m vs random sampling (GP map)", """
**Thesis** (l. 1810–1845): 25 flights each; its axis spans RSE 4.5–7.5 over 150 s; "the
adaptive IPP planner quickly reduces the RSE of the map compared to other planners".

**Here**: the released code's people (initial RSE 7.30: the thesis's axis starts at 7.5),
the object-level detector, eq. 5.8's height weight N(h; 10 m, 7 m), coverage in one pass.
This is the README's headline figure.
"""),
    ("fig6_12", "Fig. 6.12 — the same on an occupancy grid", """
**Thesis** (l. 1846–1852): "entropy reduction based IPP planner performs better than other
planners like random sampling and coverage planner" (no trial count: 25 as Fig. 6.11).

**Here**: `people_one_side_og` (the OG fuses with chapter 6's inverse model, the detector
is the same object-level one), `ipp_og` with the released discrete planner's CMA-ES settings (step
4.5 m, 15 offspring, 1 m between lattice levels).
"""),
    ("fig6_13", "Fig. 6.13 — CMA-ES vs BO, variance objective", """
**Thesis** (l. 1855–1875): "CMAES can be found to be performing slightly better than BO.
The final half of the plot is the relevent part"; average standard deviation 0.2501
(CMA-ES) vs 0.3507 (BO).

**Here**: `ipp_variance` vs `ipp_bo` with the variance objective, 25 each (the thesis gives
no count for this figure: 25 as Figs. 6.14–6.15). The band std is over the whole flight;
the "better" claim over the final half.
"""),
    ("fig6_14", "Fig. 6.14 — CMAES-BO vs BO-BO, UCB acquisition", """
**Thesis** (l. 1876–1888): 25 trials; "the CMAES decreases the resultant RSE to a lower
value"; average standard deviation 0.2707 (CMAES-BO) vs 0.4628 (BO-BO).
"""),
    ("fig6_15", "Fig. 6.15 — CMA-ES vs BO, entropy objective (OG)", """
**Thesis** (l. 1889–1897): 25 trials; "both optimizers are able to decrease the RSE to
similar values, with BO having a slightly better mean"; average standard deviation 0.2869
(CMA-ES) vs 0.3266 (BO). Formerly tested here as "BO better"; now an equivalence (margin
0.2 RSE, written before the run) and the band std.

**Here**: `ipp_og` vs `ipp_og_bo` (the released discrete planner's lattice for both).
"""),
    ("fig6_17", "Fig. 6.17 — a continuous colour sensor (green blobs)", """
**Thesis** (l. 1905–1927): 100 flights each; "the IPP planner reduces the variance of the
field faster than both other planners".

**Here**: `green_blobs_camera` (rendered with pybullet, an OpenCV colour sensor, noise 3.9
with A = 0.05, B = 0.2). The detector split does not apply (continuous readings).

Issue 25 does not touch this figure: the rendering camera is not the simulated detector,
and the variance objective has no height weighting (a 40 s episode of each agent on seed 0
gave bit-identical curves before, 8660ed8, and after, 3ffb36d). Re-run for issue 25 at the
thesis's count anyway (100 flights per planner, 300 in all, frozen install of 3ffb36d, one
worker sharing the cores with a training run): final RSE 0.631 ± 0.069 (ipp), 3.36 ± 0.95
(coverage at 10 m), 2.04 ± 1.26 (random); final trace 8.17 ± 0.51, 66.6, 76.2 ± 70.1; all
four claims supported (p ≤ 1.3e-34) — the figures of the previous page's run (79766d7) to
the digits it printed, as the bit-identity check predicted. Every planner ends below the
prior in every flight and finds almost all twelve blobs (ipp all twelve in 100/100).
"""),
    ("ch7_lab", "Chapter 7 — the lab flight", """
**Thesis** (l. 1940–2060): one real flight, 150 s, OG map with 7.1–7.2; "The UAV took
reliable paths that never collided"; "the UAV is restricted within an altitude of 1m" (the
saturation height); the entropy falls; all four people found.

**Here**: the `lab` scenario (a reconstruction: positions, start and FoV are guesses, see
its YAML), `ipp_og`, 10 seeds. The start (1.0 m, a guess) is itself at h_sat, so "below 1 m"
counts the start too.
"""),
    ("fig6_11_detector", "Fig. 6.11 under three detectors (not a thesis figure)", """
Not a thesis figure: the same experiment on the thesis world with the object-level detector
(`people_one_side`, the default), with the per-cell model drawn from the chapter-3 fit that
was the default before issue 25 (`per_cell`), and with a per-cell detector exactly as good
as the map's chapter-6 model assumes (`per_cell_ch6`: `sensor.detection_model: null`). The
per-cell rows are the old benchmark's detector; the height weighting is eq. 5.8's
N(h; 10 m, 7 m) in all three.
"""),
    ("ch2_procedural", "Chapter 2 on the procedural worlds — does policy learning search?", """
**Thesis** (ch. 2, l. 277–279): "Although reinforcement learning techniques demonstrate some
hope in IPP frameworks [53–55], they are far from being applied in a real-time active
perception problems. Therefore, policy learning is not the most suitable solution for target
search using UAV." The thesis tests no learned policy.

**Here** (issue 26): every agent flies the learnable id `SearchSafeProcedural-v1`'s env (a
contact ends the episode, the search reward of docs/rewards.md, a spent budget terminates,
legs of at least 1 m, an action's x, y a move from the UAV) on 25 worlds none of them has
seen (seeds 0–24; the buildings, low and tall, and the seven people drawn per seed; training
seeds are ≥ 100000): the thesis planner (`ipp`, CMA-ES with UCB acquisition), coverage at
10 m (the thesis's) and at 12.5 m (the height the yardstick chose on training seeds),
random sampling, PPO with stable-baselines3's default hyperparameters after 200k steps
(`ppo_search`), and SAC with SB3's defaults after the 10k steps this 2-core machine allowed
in the session (`sac_search`: SB3's SAC takes a gradient step through two CNNs per env step,
~5–8 steps/s here; models/README.md). The GP covariance is float64 here (the id's float32
moves the reward by about 1e-5). Run from the working tree at the commits the results'
sidecars name. Metrics: people found (the map's mean over a person's cells at 0.5 or more), RSE.
The harness's `random` is the random-sampling baseline (straight legs to random reachable
points, each checked against the flight model), not the yardstick's uniform random actions:
it finds 1.2 of 7, where uniform random actions find 0.1 on this id. Against it, neither
learned policy finds more people; the thesis planner finds more than both (p ≤ 7e-9), and
the lawnmower at 10 or 12.5 m finds the most (4.9). SAC's 10k steps are 1/20 of PPO's: it
flies high (median shot at 23 m, 65 % of its shots blind) and finds 0.2.
"""),
]


def _plots(folder: Path) -> list[Path]:
    """The report's plot of the experiment's first metric (and of plan_s, when plotted),
    copied to docs/img/fidelity/."""
    import json
    import shutil

    exp = json.loads((folder / "experiment.json").read_text())
    metrics = (exp.get("config") or exp).get("metrics") or ["rse"]
    wanted = [metrics[0]] + [m for m in metrics[1:] if m == "plan_s"]
    out = []
    dest = Path(__file__).with_name("img") / "fidelity"
    dest.mkdir(parents=True, exist_ok=True)
    for m in wanted:
        src = folder / "report" / f"{folder.name}_{m}.png"
        if src.is_file():
            shutil.copyfile(src, dest / src.name)
            out.append(dest / src.name)
    return out


CALIBRATION = """
## Fig. 3.13 — the detector's calibration, re-run on the simulated detectors

**Thesis** (l. 812–818): "100 flights were simulated in the environment shown in Figure 3.1
with a human mannequin placed below the UAV. The UAV takes off from a height of 2m, directly
above the human mannequin and flies to a height of 26m vertically, while capturing images.
F1 score is evaluated after transforming each image to a sub map on the field." The curve
"increases with height, reaches a maximum and then decreases to zero, staying zero beyond
the saturation height"; the detector does "not detect the humans correctly when the image
was taken at a very low height" (l. 780–781). Its fit (l. 868): h_opt 10 m, σ1 10 m, h_sat
20 m. The figure itself (and so the peak's value) is lost.

**Here**: `ipp-gym run fig3_13` (experiments/calibration.py): the `one_building` world, one
mannequin (a 2 × 3-cell block, the released code's person as its cells mark it) under the
UAV, 100 climbs from 2 to 26 m with a picture every 0.5 m, for the object-level detector
(the default) and the per-cell model it replaced. Each picture is scored as the released code
scores it (tmplanner_continuous `GridMap::updateMapFromImage`): over the picture's cells a
cell is predicted a person when its reading exceeds 0.1; F1 = 2PR/(P + R), and 0 when no
person cell is predicted. The three claims are the curve's shape, which is all the text
gives: the peak within 8–12 m, zero from h_sat, below the peak at 2 m.
"""

SENSITIVITY = """
## Sensitivity: the detector choices the thesis leaves open

Each choice of the object-level detector that the thesis does not fix, changed one at a
time on the Fig. 5.10 world (`ipp-gym run detector_sensitivity`: ipp, coverage at 10, 15
and 20 m, random; 25 seeds each), against the verdicts of Fig. 6.9 (coverage: lower altitude
better) and Fig. 6.11 (IPP better than coverage at 10 m and random, on the time-averaged RSE
and at the end). The default row is the detector as argued in the models table above, chosen
before these verdicts were measured; the other rows show what each choice does, not a
candidate to pick. `weight_18m` is the released code's height weighting N(h; 18 m, 7 m) for
the IPP planner (the coverage and random rows do not use the objective and repeat the
default's); `per_cell` is the per-cell detector of the previous benchmark. Cells: final RSE
mean ± std (people found of 7); ✓/✗ the one-sided Mann–Whitney verdict at α = 0.05 with its p.
"""


def main(root: Path) -> str:
    parts = [HEAD.read_text()]
    parts.append(CALIBRATION)
    cal = root / "fig3_13" / "report"
    if (cal / "report.md").is_file():
        import shutil

        dest = Path(__file__).with_name("img") / "fidelity"
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(cal / "fig3_13.png", dest / "fig3_13.png")
        parts.append("\n![fig3_13: F1 against height, mean ± one std over 100 climbs](img/fidelity/fig3_13.png)\n\n")
        text = (cal / "report.md").read_text()
        claims = text.split("## Claims", 1)[1].split("\n## ", 1)[0].strip()
        parts.append(claims + "\n")
        for label in text.split("\n## ")[1:]:
            head, _, body = label.partition("\n")
            if head.strip() in ("Setup", "Scoring (the released code's convention)", "Claims"):
                continue
            parts.append(f"\n**{head.strip()}** (every 2 m)\n\n" + body.strip() + "\n")
    else:
        parts.append("\n(not run: `ipp-gym run fig3_13`)\n")
    parts.append(SENSITIVITY)
    sens = root / "detector_sensitivity"
    if (sens / "report" / "summary.json").is_file():
        parts.append("\n" + sensitivity(sens))
    else:
        parts.append("\n(not run: `ipp-gym run detector_sensitivity`)\n")
    parts.append("\n## The fidelity table: every claim, its verdict and p\n\n"
                 "One row per tested claim (per compared pair). \"Figures\" are the numbers the test "
                 "compared; the thesis's own values are in its words. A figure marked (k/N trials) was "
                 "stopped for time and reports its first k trials (seeds 0, 1, ... evenly over agents).\n\n")
    parts.append(summary(root, [n for n in THESIS if n != "detector_sensitivity"]))
    for name, title, prose in FIGURES:
        parts.append(f"\n## {title}\n{prose.replace('{VARIANCE_NOTE}', VARIANCE_NOTE)}")
        if (root / name / "report" / "summary.json").is_file():
            for png in _plots(root / name):
                parts.append(f"\n![{name}: {png.stem}](img/fidelity/{png.name})\n")
            parts.append("\n" + tables(root / name))
        elif (root / f"{name}_quick" / "report" / "summary.json").is_file():
            parts.append(f"\n(only the quick variant was run on this page's code: `ipp-gym run {name} --quick`)\n")
            for png in _plots(root / f"{name}_quick"):
                parts.append(f"\n![{name}_quick: {png.stem}](img/fidelity/{png.name})\n")
            parts.append("\n" + tables(root / f"{name}_quick"))
        else:
            parts.append(f"\n(not run on this page's code: `ipp-gym run {name}`)\n")
    tail = Path(__file__).with_name("fidelity_tail.md")
    if tail.is_file():
        parts.append("\n" + tail.read_text())
    return "".join(parts)


if __name__ == "__main__":
    print(main(Path(sys.argv[1] if len(sys.argv) > 1 else "results")), end="")
