"""The reference planner: a receding-horizon beam search over looks (issue 28).

Design, written down before it was measured
-------------------------------------------
The thesis's planner (``ipp``) is myopic in two ways: it optimises the next plan alone
(CMA-ES over one plan's control points, 15 evaluations), and its score 5.1 divides the
information of that plan by its duration, which favours short legs. Its camera shoots on
a clock (every 1/f s, ``sensor.frequency_hz``; 6.7 s at the scenarios' 0.15 Hz), not at the
waypoints, so what a plan is worth is where the UAV is *at the shot times*. None of the
anchors (ipp-rl's MCTS, CAtNIPP's attention policy) is obstacle-aware in 3D and aware of the
detector's height trade-off at once. This planner is built on four choices, a sixth that
widens the third and a seventh that adds to the first two (a fifth, an alternative to the
first two, and an eighth, a variant of the seventh, are options; a ninth narrows the
seventh):

1. **Looks, valued by what the detector can do from there.** A shot from height h covers
   the camera footprint (half sides h·tan(θ/2)) and, per cell, lowers the GP variance from
   σ² to σ²r²/(σ² + r²), with r² = the scenario's noise model σ²(h) (3.9): the gain
   σ⁴/(σ² + r²). The gain is weighted by the detector's *look quality* q(h): for the
   object-level detector the recall R(h) divided by (1 + the false boxes per picture λ(h))
   (a look that misses a person, or reports one that is not there, is worth that much
   less); for a per-cell detector the informedness a(h) − b(h) of its forward rates; 1 for
   continuous readings. Above the saturation height q = 0: a blind look is worth nothing.
2. **Confirmation.** A cell the map thinks may hold a person counts ``1 + confirm_weight ·
   μ`` times (μ the map's mean, clipped to [0, 1]), so the planner goes back to look again
   at a possible detection, as the thesis's adaptive strategy does with its UCB term.
3. **Non-myopic, on the sensor's clock.** A beam search (``beam`` paths, ``depth`` legs)
   over straight legs to a lattice of viewpoints (spacing: the footprint's half side at
   the search height, at two heights: the one with the most quality-weighted gain per
   look, and the one of best look quality), each leg flown from rest to rest (the
   scenarios' plans end at rest), its duration the env's time allocation, its shots at
   the sensor's times along the rest-to-rest profile, each look's gain counted on the map
   as the earlier looks of the path leave it (diagonal update). A path is scored by its
   gain per second, the time floored at one shot period (a leg with no shot gains
   nothing). Only the first leg is flown; the next decision plans again.
4. **Safe as flown.** Every leg of the search is swept with the UAV's sphere
   (``world.points_visible_from``) and kept in the band; the leg that is flown is checked
   with the env's own flight (:func:`ipp_gym.agents.safety.flies_safely`), the next best
   path's leg otherwise, then :func:`~ipp_gym.agents.safety.safe_hover_action`.

5. **The squared-error value** (``value: squared_error``; not the default, the leaderboard's
   row ``lookahead_se``). Choices 1-2 value a look by the fall of the cell's variance, which
   is the expected fall of its squared error if the truth were Gaussian about the map's
   mean; it shrinks with σ², so a second look at a likely person is worth less than any
   patch not yet seen (on ``large_field`` the planner had seen 99.9 % of the cells by
   3,000 s and confirmed nobody). The truth is 0 or 1, so this value reads the map's mean as
   the chance of a person, p = clip(μ, 0, 1), takes the detector's chance of a detection on
   a person cell R(h) and on an empty one F(h) (:func:`detection_rates`: its recall; its
   false boxes a picture times a box's area over the footprint's) and the two readings the
   map fuses, and counts the expected fall of (μ − T)² under the Kalman update
   (:func:`squared_error_fall`). At 10 m it weighs a cell seen once that may hold a person
   (μ 0.4, σ² 0.5) at 0.17 and a fresh one at the prior (μ 0.1, σ² 1.82) at 0.076; choices
   1-2 weigh them 0.63 and 1.8. Expected effect: second looks at possible detections, so
   people confirmed sooner, and the GP's raised halo around a detection looked at again.
   The rule (the one the footprints were chosen by) was written down when 29 of the
   development sweep's 48 trials had flown and been read, not before: the default if its
   mean RSE AUC over seeds 1000-1005 is lower on at least 3 of the 4 small entries. Measured
   (variance / squared_error, RSE AUC; people found): people_one_side 785.8 / 770.3 (5.33 /
   4.50), people_scattered 755.8 / 791.4 (6.50 / 4.33), random_tall_15 1182.6 / 1182.5
   (4.33 / 4.83), procedural_search 766.8 / 750.4 (3.17 / 4.67). That is 3 of 4, but
   random_tall's margin is 0.1 in 1183, a tie, and it finds fewer people on two entries, so
   the rule is met by noise: the default stays ``variance`` (the board's published row) and
   the new value is a row of its own.

6. **A ladder of look heights** (``height_step_m``, default 1 m; written down before it was
   flown, the default since 2026-12-25). Choice 3's two heights are the ends of a range:
   the search height (most quality-weighted gain per look at the prior) and the confirm
   height (best look quality). On the small entries' detector the per-look gain is flat
   from 14 to 19 m (within 8 % of its peak at 17 m) while the recall falls from 0.78 to
   0.46, so the two ends leave out the middle, where the thesis planner's strongest row
   shoots (a median 14-15 m). The planner now looks from every ``height_step_m`` between
   the two (both included; the lattice of each height spaced by its own footprint, as in
   choice 3). Expected effect: shots at 12-16 m, people found sooner, RSE AUC lower on
   the default world and the scattered people; planning time up (more lattice nodes, the
   expansion still capped at ``max_candidates``). The rule, fixed before the development
   flights: the default if its mean RSE AUC over seeds 1000-1011 is lower than choices
   1-4's on at least 3 of the 4 small entries and lower on average by at least 1 %.
   Measured (two heights / ladder, RSE AUC; people found): people_one_side 794.4 / 774.2
   (5.33 / 5.17), people_scattered 764.1 / 764.2 (6.25 / 6.08), random_tall_15 1211.0 /
   1201.0 (4.42 / 4.42), procedural_search 792.1 / 774.4 (3.17 / 4.67): lower on 3 of 4,
   by 1.4 % on average, so it is the default; ``height_step_m: null`` flies choices 1-4.

7. **A look is worth the people it finds** (``found_weight``, default 4; written down before
   it was flown, the default since 2026-12-25, docs/rules/choice7.md). Diagnosis of choice
   6 on development seeds 1000-1011 of the default world: every person was inside 3-6
   footprints, yet 20 of 84 ended unfound after a detection (their cells' mean had peaked at
   0.3 or more). The map fuses a detection as reading 1 and a miss as ``miss_reading``, so a
   person's mean drifts toward the recall of the heights it is seen from and a later miss
   drops it under the found threshold; choices 1-2 weigh a possible person (μ 0.4, σ² 0.3)
   at 0.29 a cell against 1.8 for a fresh cell, so the planner seldom goes back. A cell's
   value now adds ``found_weight`` times the expected gain in its correct found / not-found
   call after the look (:func:`classification_gain`: the chance of a person p = clip(μ, 0, 1),
   the detector's R(h) and F(h), the Kalman update, the scenarios' found threshold 0.5):
   per unit weight 0.36 for that possible person at the confirm height, 0.09 for a fresh cell.
   Expected effect: second looks at possible people from low heights, more flights that find
   everyone; RSE AUC within 1 %. The rule, fixed before the development flights: of weights
   1 and 4, the one whose flights find everyone more often; the default if it finds everyone
   in more flights than choice 6 and its RSE AUC is not higher by more than 1 % on average.
   Measured (choice 6 / weight 1 / weight 4; RSE AUC, flights of 12 that find everyone):
   people_one_side 774.2 / 748.9 / 754.8 (2 / 1 / 5), people_scattered 764.2 / 776.9 / 789.2
   (5 / 2 / 1), random_tall_15 1201.0 / 1178.3 / 1191.8 (1 / 3 / 2), procedural_search 774.4 /
   755.3 / 748.0 (1 / 2 / 4): weight 4 finds everyone in 12 flights of 48 against 9, at an
   RSE AUC 0.85 % lower on average (worse on scattered, by 3.3 %), so it is the default;
   ``found_weight: 0`` flies choice 6. It applies to ``value: variance`` and a detector
   (continuous readings have no found call).

8. **A found person is a person** (``person_chance: called``; written down before it was
   flown, docs/rules/choice8.md; not the default). Choice 7 reads the chance of a person
   as clip(μ, 0, 1), but a found person's cells sit at μ 0.6-0.7 (the mean drifts toward the
   recall), so it credits a re-look at a found person with correcting a false alarm (+0.30 a
   cell a unit weight at μ 0.6 from 13 m), while the detector's false detections are rare
   (F 3e-4 to 8e-4 against R 0.59-0.91 at 10-17 m: one detection is a person with chance
   0.99). On the default world's development flights choice 7's legs covered a found person
   310 times against choice 6's 167. Choice 8 takes p = 1 where μ ≥ the found threshold, so
   a look there gains −(1 − R) where a miss would lose the call. The rule: the default if
   its mean RSE AUC over the four small entries (seeds 1000-1011) is lower than choice 7's
   and it finds everyone in no fewer flights. Measured (choice 7 / choice 8, RSE AUC; flights
   of 12 that find everyone): people_one_side 754.8 / 755.3 (5 / 5), people_scattered 789.2 /
   788.4 (1 / 2), random_tall_15 1191.8 / 1186.9 (2 / 2), procedural_search 748.0 / 748.0
   (4 / 2): RSE AUC 0.15 % lower, 11 flights against 12, so the rule is not met and the
   default stays ``person_chance: mean``. Its legs covered found people 231 times (lost 27,
   against 30), and it ended with as many people found (73 of 84 on the default world).

9. **Confirm from the confirm height** (``found_heights``, default ``confirm``; written down
   before it was flown, the default since 2026-12-25, docs/rules/choice9.md). A person's
   map mean settles near the mean reading of the looks at it: looked at 30 times from one
   height, a large_field person (3 cells, windowed GP) settles at 0.68 from 10 m, 0.55 from
   14 m and 0.47 from 16 m (people_one_side's 0.80 / 0.68 / 0.60), so people looked at
   from higher up may never reach the found threshold. Choice 7's one-look Kalman step
   with a hit read as 1 cannot see that and rates a confirmation from 14 m nearly as high
   as one from 10 m. The found term now counts only for looks from the confirm height (the
   rung of best look quality); the variance term is unchanged at every height;
   ``found_heights: all`` flies choice 7. The rule: the default if on the small entries
   (seeds 1000-1011) it finds everyone in no fewer flights with a mean RSE AUC not more
   than 1 % higher, and on large_field (seeds 1000-1001) it finds more people. Measured
   (choice 7 / choice 9; RSE AUC, flights of 12 that find everyone): people_one_side
   754.8 / 770.9 (5 / 6), people_scattered 789.2 / 807.4 (1 / 2), random_tall_15 1191.8 /
   1180.3 (2 / 3), procedural_search 748.0 / 732.7 (4 / 5): 16 flights against 12, mean RSE
   AUC 0.21 % higher; large_field 35 + 24 against 38 + 35 people found. So it is the
   default.

10. **Choice 9 with a found person a person** (``person_chance: called`` with
   ``found_heights: confirm``; written down before it was flown, docs/rules/choice10.md;
   not the default). On random_tall's development flights, of the 520 times a leg's shots
   covered a person, 317 were of a person already found, and on seed 1005 it spent
   130 s of 300 flying between two poses re-looking at two found people from 10 and 14 m
   while three people detected once from 14-15 m were never looked at again. Choice 8
   (which takes away the credit for re-looking at found people) had been flown only with
   choice 7's found term at all heights. The rule: the default if on the small entries
   (seeds 1000-1011) it finds everyone in more flights than choice 9 with a mean RSE AUC
   not more than 1 % higher (then large_field seeds 1000-1001). Measured (choice 9 /
   choice 10; RSE AUC, flights of 12 that find everyone): people_one_side 770.9 / 774.6
   (6 / 5), people_scattered 807.4 / 812.3 (2 / 2), random_tall_15 1180.3 / 1206.2 (3 / 0),
   procedural_search 732.7 / 742.6 (5 / 3): 10 flights against 16, RSE AUC higher on all
   four, so the rule is not met and large_field was not flown. On seed 1005 the loop ended
   sooner (decision 15 instead of 26), but the planner went on re-looking at the two from
   17 m (the variance term counts at every height) and then flew over empty cells; the
   three candidates were never looked at again and it ended with 3 of 7 found again.

11. **Legs around obstacles** (``routes``, default false; written down before it was
   flown, docs/rules/choice11.md; not the default). Probed at decision 14 of that seed-1005
   flight, 191 of the 192 look-lattice nodes were within a leg's reach but only 10 were in
   a straight, contact-free line from the UAV, all within 7.8 m: the candidates (looks
   worth 2-8 against the best visible leg's 2.4) were hidden behind the tall obstacles, and
   a beam of rate-ranked straight legs keeps the local re-looks over the zero-gain hops that
   would lead out. With ``routes: true`` a node within reach that is not in a straight line
   from the leg's start gets a two-segment leg through the visible end from which it is in
   a straight line and that makes the path shortest (two rest-to-rest segments, the shots
   on the sensor's clock along both, the action the first segment; ``World.segments_flyable``
   tests all the pairs at once). Where every node within reach is in a straight line the
   legs are unchanged. The rule: the default if on the small entries (seeds 1000-1011) it
   finds everyone in no fewer flights than choice 9 with a mean RSE AUC at most 1 % higher,
   and finds more people on random_tall (then large_field seeds 1000-1001). Measured
   (choice 9 / choice 11; RSE AUC, flights of 12 that find everyone): people_one_side 770.9
   / 786.5 (6 / 4), people_scattered 807.4 / 806.6 (2 / 5), random_tall_15 1180.3 / 1137.7
   (3 / 3; people found 63 / 71 of 84), procedural_search 732.7 / 744.0 (5 / 2): mean RSE
   AUC 0.5 % lower and more people found on random_tall, but 14 flights against 16, so the
   rule is not met, large_field was not flown and the default stays false. On seed 1005 it
   found all 7 (at 222 s; choice 9: 3). Planning on large_field's first 12 decisions: 0.18-0.38
   s a decision with routes, 0.20-0.32 s without.

Each shot pose is valued over its camera footprint rectangle at the pose itself
(``footprints: rectangle``, the default): the per-cell gain summed with four lookups in an
integral image per look height, the obstacle mask's cells counting 0, occlusion by
buildings left out. ``footprints: exact`` values it instead over the exact look
(:meth:`Sensor.shot`: occlusion and the mask) of the node of a fine look lattice (one grid
cell apart) it snaps to, computed once per episode when first needed. Both were flown on
development seeds 1000-1005, disjoint from the leaderboard's 0-24, before the board was
run: mean RSE AUC rectangle / exact 786 / 792 (people_one_side), 756 / 787
(people_scattered), 767 / 771 (procedural_search), 1183 / 1176 (random_tall_15); the
rectangle, better on three of four and cheaper, is the default.

Expected effect (before measuring): against the thesis planner, more looks at the detector's
best heights (never above h_sat), fewer short legs, people confirmed sooner (earlier "all
found"); against coverage, looks concentrated where the map is uncertain or a person may be
instead of a fixed sweep. Planning time: tens of milliseconds per decision on the 40 × 40
fields, a 7 s leg: far under a tenth of the flight it plans.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ipp_gym.agents.base import BaseAgent, straight_leg_action
from ipp_gym.agents.safety import flies_safely, safe_hover_action
from ipp_gym.trajectory import nfabian_time

__all__ = ["LookaheadPlanner", "look_quality", "look_heights", "height_ladder", "detection_rates",
           "squared_error_fall", "classification_gain"]

#: the rest-to-rest minimum-snap profile of one straight segment (value, velocity,
#: acceleration and jerk zero at both ends): s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷
_S_COEF = (35.0, -84.0, 70.0, -20.0)


def _profile(tau: np.ndarray) -> np.ndarray:
    t = np.clip(tau, 0.0, 1.0)
    t4 = t ** 4
    return t4 * (_S_COEF[0] + t * (_S_COEF[1] + t * (_S_COEF[2] + t * _S_COEF[3])))


def look_quality(sensor: Any, heights: np.ndarray) -> np.ndarray:
    """q(h) of choice 1 in the module docstring, for the scenario's sensor, at ``heights``."""
    h = np.asarray(heights, dtype=float)
    obj = getattr(sensor, "objects", None)
    if obj is not None:
        rec = np.array([float(obj.recall(x)) for x in h.ravel()]).reshape(h.shape)
        fr = np.array([float(obj.false_rate(x)) for x in h.ravel()]).reshape(h.shape)
        return rec / (1.0 + fr)
    if getattr(sensor, "measurement", None) == "detections":
        model = getattr(sensor, "drawing_model", None)
        if model is not None:
            q = []
            for x in h.ravel():
                a, b = model.forward_rates(x)
                q.append(max(float(a) - float(b), 0.0))
            return np.array(q).reshape(h.shape)
    return np.ones_like(h)


def look_heights(sensor: Any, lo: float, hi: float, prior_var: float, step: float = 0.5) -> tuple[float, float]:
    """``(search height, confirm height)``: over the band [lo, hi] every ``step`` m, the
    height of the most quality-weighted gain per look on a map at ``prior_var`` (footprint
    area × q(h) × σ⁴/(σ² + r²(h))) and the height of best look quality q(h)."""
    hs = np.arange(lo, hi + 1e-9, step)
    q = look_quality(sensor, hs)
    r2 = np.asarray(sensor.noise.variance(hs), dtype=float)
    hx, hy = sensor.camera._tan_half
    area = (2 * hs * hx) * (2 * hs * hy)
    per_look = area * q * prior_var ** 2 / (prior_var + r2)
    if not np.any(per_look > 0):
        return float(hs[0]), float(hs[0])
    return float(hs[int(np.argmax(per_look))]), float(hs[int(np.argmax(q))])


def height_ladder(search: float, confirm: float, step: float | None) -> list[float]:
    """Choice 6: the look heights from the lower of ``search`` and ``confirm`` up every
    ``step`` m, and the higher one (both ends included, sorted, distinct); ``step`` None:
    the two alone (choices 1-4)."""
    lo, hi = sorted((float(search), float(confirm)))
    if step is None or hi - lo <= 1e-9:
        return sorted({lo, hi})
    n = int(np.floor((hi - lo) / step - 1e-9))          # rungs strictly below the top
    return [lo + k * step for k in range(n + 1)] + [hi]


#: a false box's ground size when the detector names none [m]: the released code's person
#: (0.75 m x 2 m, tmplanner_discrete grid_map.cpp), as ObjectDetector.false_box_size_m's default
_PERSON_BOX_M = (0.75, 2.0)


def detection_rates(sensor: Any, heights: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """The detector as choice 5 sees it, per look height: ``(R, F, z_hit, z_miss)`` with R(h)
    the chance a cell holding a person reads a detection, F(h) the chance an empty cell in
    the footprint does, and the two readings the map fuses (a box pixel reads 1, a cell
    without a detection ``sensor.miss_reading``). None for continuous readings.

    Object detector: R = its recall; F = the false boxes a picture (person-sized, plus giant
    ones when the size filter is off) times a box's area over the footprint's area, capped
    at 1. Per-cell detector: its forward rates (a(h), b(h))."""
    h = np.asarray(heights, dtype=float).reshape(-1)
    z_miss = float(getattr(sensor, "miss_reading", 0.0))
    obj = getattr(sensor, "objects", None)
    if obj is not None:
        tx, ty = sensor.camera._tan_half
        area = (2 * h * tx) * (2 * h * ty)
        bx, by = obj.false_box_size_m or _PERSON_BOX_M
        giant = 0.25 * (obj.giant_size_m[0] + obj.giant_size_m[1]) ** 2
        boxes = np.array([obj.false_rate(x) * bx * by + obj.giant_rate(x) * giant for x in h])
        rec = np.array([float(obj.recall(x)) for x in h])
        return rec, np.minimum(boxes / np.maximum(area, 1e-12), 1.0), 1.0, z_miss
    if getattr(sensor, "measurement", None) == "detections":
        model = getattr(sensor, "drawing_model", None)
        if model is not None:
            ab = np.array([[float(v) for v in model.forward_rates(x)] for x in h]).reshape(-1, 2)
            return ab[:, 0], ab[:, 1], 1.0, z_miss
    return None


def _look_outcomes(mean, gain, z_hit: float, z_miss: float) -> tuple[np.ndarray, ...]:
    """What :func:`squared_error_fall` and :func:`classification_gain` read of one look: the
    cell's mean μ, its chance of a person p = clip(μ, 0, 1), and its Kalman means after a
    hit and after a miss, μ + K(z − μ) = (1 − K)μ + Kz."""
    mu = np.asarray(mean, dtype=float)
    k = np.asarray(gain, dtype=float)
    m = (1.0 - k) * mu
    return mu, np.clip(mu, 0.0, 1.0), m + k * z_hit, m + k * z_miss


def squared_error_fall(mean, gain, recall, false_rate, z_hit: float, z_miss: float) -> np.ndarray:
    """Choice 5: the expected fall of a cell's squared error (M − T)² after one look, for a
    0/1 truth T with P(T = 1) = p = clip(μ, 0, 1), the look reading ``z_hit`` with chance
    R (T = 1) or F (T = 0) and ``z_miss`` otherwise, fused by the Kalman update
    μ' = μ + K(z − μ) with gain K = σ²/(σ² + r²):

        S − E[(μ' − T)²],  S = p(1 − μ)² + (1 − p)μ².

    0 for K = 0; for R = 1, F = 0 and z_miss = 0 it is (2K − K²)·μ(1 − μ). Negative where a
    look is likelier to mislead than to correct (a high F, a low R)."""
    mu, p, hit, miss = _look_outcomes(mean, gain, z_hit, z_miss)
    before = p * (1.0 - mu) ** 2 + (1.0 - p) * mu * mu
    after = (p * (recall * (hit - 1.0) ** 2 + (1.0 - recall) * (miss - 1.0) ** 2)
             + (1.0 - p) * (false_rate * hit * hit + (1.0 - false_rate) * miss * miss))
    return before - after


def classification_gain(mean, gain, recall, false_rate, z_hit: float, z_miss: float,
                        threshold: float, called_is_person: bool = False) -> np.ndarray:
    """Choice 7: the expected gain in a cell's correct found / not-found call after one look.
    The cell is called a person where its mean reaches ``threshold`` (the scenarios'
    ``metrics.found_threshold``); its truth is 1 with chance p = clip(μ, 0, 1); the look reads
    ``z_hit`` with chance R (truth 1) or F (truth 0) and ``z_miss`` otherwise, fused by the
    Kalman update μ' = μ + K(z − μ):

        p·(E[1(μ' ≥ θ) | T = 1] − 1(μ ≥ θ)) − (1 − p)·(E[1(μ' ≥ θ) | T = 0] − 1(μ ≥ θ)).

    0 for K = 0 (nothing changes); at most p·R for a cell below θ whose hit would lift it.

    ``called_is_person`` (choice 8): p = 1 where μ ≥ θ, the cells the map calls people (a
    detection is a person with chance ~0.99 when F ≪ R), so a look there gains
    −(1 − R)·1(μ_miss < θ): it can only keep the call or lose it."""
    mu, p, hit, miss = _look_outcomes(mean, gain, z_hit, z_miss)
    now = (mu >= threshold).astype(float)
    if called_is_person:
        p = np.maximum(p, now)
    up_hit = (hit >= threshold).astype(float)
    up_miss = (miss >= threshold).astype(float)
    person = recall * up_hit + (1.0 - recall) * up_miss - now
    empty = false_rate * up_hit + (1.0 - false_rate) * up_miss - now
    return p * person - (1.0 - p) * empty


def _shot_clock(dur: np.ndarray, phase: float, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shots of legs of durations ``dur`` on the sensor's clock (``phase`` since the last
    shot at the legs' start, one every ``period``): the leg index of each shot, its time from
    the leg's start, and each leg's phase at its end."""
    first = period - phase                                  # the next shot, from the leg's start
    n_shots = np.where(dur >= first, np.floor((dur - first) / period) + 1, 0).astype(int)
    leg_of = np.repeat(np.arange(len(dur)), n_shots)
    k_in = np.arange(leg_of.size) - np.repeat(np.cumsum(n_shots) - n_shots, n_shots)
    last = np.where(n_shots > 0, first + (n_shots - 1) * period, -phase)
    return leg_of, first + k_in * period, dur - last


class LookaheadPlanner(BaseAgent):
    """The reference planner of issue 28 (see the module docstring)."""

    name = "lookahead"

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
        depth: int = Field(3, ge=1, le=6, description="legs a path looks ahead")
        beam: int = Field(4, ge=1, le=32, description="paths kept at each depth")
        value: Literal["variance", "squared_error"] = Field(
            "variance", description="variance: q(h)·(1 + confirm_weight·μ)·σ⁴/(σ² + r²) (choices 1-2); squared_error: "
                                    "the expected fall of the cell's squared error against a 0/1 truth (choice 5)")
        confirm_weight: float = Field(4.0, ge=0, le=100,
                                      description="value variance: a cell of mean μ counts 1 + confirm_weight·μ times "
                                                  "(choice 2)")
        max_leg_periods: float = Field(2.0, gt=0, le=10,
                                       description="the longest leg, in shot periods of flight at the reference speed")
        max_candidates: int = Field(400, ge=8, le=20000, description="viewpoints tried per expansion (nearest first)")
        footprints: Literal["exact", "rectangle"] = Field(
            "rectangle", description="exact: each look's occlusion-aware footprint at the lattice point it snaps to; "
                                 "rectangle: the camera rectangle at the pose itself, no occlusion")
        heights_m: tuple[float, ...] | None = Field(
            None, description="the look heights; null: the search and confirm heights of look_heights() and the "
                              "ladder between them (height_step_m)")
        height_step_m: float | None = Field(
            1.0, gt=0, le=50, description="choice 6: the look heights every height_step_m from the confirm height to "
                                          "the search height (both included); null: those two alone (choices 1-4)")
        found_weight: float = Field(
            4.0, ge=0, le=100, description="choice 7: a cell's value adds found_weight times the expected gain in its "
                                           "correct found / not-found call (classification_gain); 0: choices 1-6")
        person_chance: Literal["mean", "called"] = Field(
            "mean", description="choice 7's chance of a person in classification_gain: mean, clip(μ, 0, 1); called "
                                "(choice 8), 1 where the map calls the cell a person (μ ≥ found_threshold)")
        found_heights: Literal["all", "confirm"] = Field(
            "confirm", description="the look heights choice 7's found term counts at: all; confirm (choice 9), the "
                               "confirm height alone (the rung of best look quality)")
        routes: bool = Field(
            False, description="choice 11: a lattice node within reach but not in a straight line from a leg's "
                               "start gets a two-segment leg through the visible end that makes it shortest (the "
                               "action flies the first segment); false: straight legs alone (choices 1-10)")
        found_threshold: float = Field(
            0.5, gt=0, lt=1, description="the map mean at which a cell is called a person (choice 7): the "
                                         "scenarios' metrics.found_threshold")

    def __init__(self, params: Params | None = None) -> None:
        super().__init__()
        self.params = params if params is not None else self.Params()
        self._lattice = None
        self.n_fallbacks = 0

    # ------------------------------------------------------------------ setup
    def reset(self, context: Any, seed: int | None = None) -> None:
        super().reset(context, seed)
        self.n_fallbacks = 0
        self._lattice = None
        if context is not None:
            self._setup(context)

    def _setup(self, context: Any) -> None:
        grid, sensor, world = context.grid, context.sensor, context.world
        low, high = np.asarray(context.mapping.low, float), np.asarray(context.mapping.high, float)
        var0 = float(np.max(np.asarray(context.belief.uncertainty, dtype=float)))
        if self.params.heights_m:
            heights = sorted({float(np.clip(h, low[2], high[2])) for h in self.params.heights_m})
        else:
            heights = height_ladder(*look_heights(sensor, low[2], high[2], max(var0, 1e-9)), self.params.height_step_m)
        self._heights = np.array(heights)
        self._quality = look_quality(sensor, self._heights)
        self._r2 = np.asarray(sensor.noise.variance(self._heights), dtype=float).reshape(-1)
        self._rates = detection_rates(sensor, self._heights)
        # where the found term counts (choice 9: the confirm height, the rung of best look quality)
        self._found_on = (np.ones(len(self._heights)) if self.params.found_heights == "all"
                          else (np.arange(len(self._heights)) == int(np.argmax(self._quality))).astype(float))
        tx, ty = sensor.camera._tan_half
        self._half = np.stack([self._heights * tx, self._heights * ty], axis=1)   # (H, 2) footprint half sides
        pts = []
        for k, h in enumerate(self._heights):
            step = max(float(min(self._half[k])), grid.resolution)
            xs = np.arange(low[0], high[0] + 1e-9, step)
            ys = np.arange(low[1], high[1] + 1e-9, step)
            gx, gy = np.meshgrid(xs, ys)
            p = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, h)], axis=1)
            pts.append(np.concatenate([p, np.full((len(p), 1), k)], axis=1))
        lattice = np.concatenate(pts)
        clear = world.is_clear(lattice[:, :3])
        self._lattice = lattice[clear]
        self._mask = np.asarray(context.obstacle_mask, dtype=bool)
        # the looks are valued on a finer lattice than the legs' end points: a shot pose snaps to
        # the nearest node (a grid cell apart, at its nearest look height), whose exact footprint
        # is computed once, when first needed
        self._cells: dict[int, np.ndarray] = {}
        self._look_step = float(grid.resolution)
        self._origin = low[:2].copy()
        self._look_n = (int(np.floor((high[0] - low[0]) / self._look_step)) + 1,
                        int(np.floor((high[1] - low[1]) / self._look_step)) + 1)

    # ------------------------------------------------------------------ values
    def _snap(self, poses: np.ndarray) -> np.ndarray:
        """The look-lattice node of each shot pose: its nearest look height, then the nearest
        node in x and y (one grid cell apart), as one integer key."""
        kidx = np.abs(poses[:, 2][:, None] - self._heights[None, :]).argmin(axis=1)
        nx, ny = self._look_n
        ix = np.clip(np.rint((poses[:, 0] - self._origin[0]) / self._look_step), 0, nx - 1).astype(int)
        iy = np.clip(np.rint((poses[:, 1] - self._origin[1]) / self._look_step), 0, ny - 1).astype(int)
        return (kidx * ny + iy) * nx + ix

    def _node(self, key: int) -> tuple[np.ndarray, int]:
        nx, ny = self._look_n
        k, rest = divmod(int(key), nx * ny)
        iy, ix = divmod(rest, nx)
        return np.array([self._origin[0] + ix * self._look_step, self._origin[1] + iy * self._look_step,
                         self._heights[k]]), k

    def _footprints(self, context: Any, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Concatenated cells of the look-lattice nodes ``keys`` (each its exact look,
        :meth:`Sensor.shot` with the world's occlusion and the obstacle mask, computed once)
        and the segment start of each."""
        cells = []
        for key in keys:
            key = int(key)
            if key not in self._cells:
                pose, _ = self._node(key)
                self._cells[key] = np.asarray(context.sensor.shot(pose, context.grid, context.world,
                                                                  context.obstacle_mask).cells, dtype=int)
            cells.append(self._cells[key])
        lengths = np.array([len(c) for c in cells], dtype=int)
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]) if len(cells) else np.zeros(0, int)
        return (np.concatenate(cells) if cells else np.zeros(0, int)), starts

    def _cell_terms(self, mean: np.ndarray) -> np.ndarray:
        """What the per-cell value needs of the map's mean, computed once a decision: the
        confirmation weight 1 + confirm_weight·clip(μ, 0, 1) (``value: variance``; with
        ``found_weight`` > 0 and a detector, an (n, 2) array of that weight and the mean), or the
        mean itself (``value: squared_error``)."""
        if self.params.value == "variance":
            weight = 1.0 + self.params.confirm_weight * np.clip(mean, 0.0, 1.0)
            if self.params.found_weight > 0 and self._rates is not None:   # choice 7 needs the mean too
                return np.stack([weight, np.asarray(mean, dtype=float)], axis=1)
            return weight
        return np.asarray(mean, dtype=float)

    def _cell_gain(self, k, var: np.ndarray, terms: np.ndarray) -> np.ndarray:
        """Per cell, the value of one look from look height ``k`` (an index, or one per cell)
        on a cell of variance ``var`` and mean terms ``terms`` (:meth:`_cell_terms`): choices
        1-2 (``value: variance``) or choice 5 (``value: squared_error``)."""
        r2 = self._r2[k]
        if self.params.value == "variance":
            if terms.ndim == 1:                                 # choices 1-6: the confirmation weight
                return self._quality[k] * terms * var * var / (var + r2)
            rec, fal, z_hit, z_miss = self._rates               # choice 7: (weight, mean) per cell
            base = self._quality[k] * terms[:, 0] * var * var / (var + r2)
            if np.ndim(k) == 0 and not self._found_on[k]:       # choice 9: no found term at this height
                return base
            return (base
                    + self.params.found_weight * self._found_on[k] * classification_gain(
                        terms[:, 1], var / (var + r2), rec[k], fal[k], z_hit, z_miss, self.params.found_threshold,
                        self.params.person_chance == "called"))
        rates = self._rates
        if rates is None:                       # continuous readings: the Gaussian truth's fall, σ²K
            return var * var / (var + r2)
        return squared_error_fall(terms, var / (var + r2), rates[0][k], rates[1][k], rates[2], rates[3])

    def _look_values(self, context: Any, var: np.ndarray, terms: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """Each shot pose's value on the map (``var``; ``terms`` of :meth:`_cell_terms`): the
        per-cell value (:meth:`_cell_gain`) summed over the exact footprint of the look-lattice
        node it snaps to."""
        if len(poses) == 0:
            return np.zeros(0)
        keys = self._snap(poses)
        uniq, inv = np.unique(keys, return_inverse=True)
        cells, starts = self._footprints(context, uniq)
        nx, ny = self._look_n
        k = uniq // (nx * ny)
        seg = np.repeat(np.arange(len(uniq)), np.diff(np.append(starts, len(cells))))
        g = self._cell_gain(k[seg], var[cells], terms[cells])
        return np.bincount(seg, weights=g, minlength=len(uniq))[inv]

    def _rect_values(self, context: Any, var: np.ndarray, terms: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """``footprints: rectangle``: each shot pose's value over the camera rectangle at the
        pose itself (no occlusion; the obstacle mask's cells count 0), four lookups in an
        integral image of the per-cell gain per look height."""
        if len(poses) == 0:
            return np.zeros(0)
        grid = context.grid
        kidx = np.abs(poses[:, 2][:, None] - self._heights[None, :]).argmin(axis=1)
        ii = self._integral(var, terms, grid)
        ix0, ix1, iy0, iy1 = self._rect(poses, kidx, grid)
        return ii[kidx, iy1, ix1] - ii[kidx, iy0, ix1] - ii[kidx, iy1, ix0] + ii[kidx, iy0, ix0]

    def _integral(self, var: np.ndarray, terms: np.ndarray, grid) -> np.ndarray:
        out = []
        for k in range(len(self._heights)):
            g = np.where(self._mask, 0.0, self._cell_gain(k, var, terms))
            img = grid.to_image(g)
            ii = np.zeros((img.shape[0] + 1, img.shape[1] + 1))
            ii[1:, 1:] = img.cumsum(0).cumsum(1)
            out.append(ii)
        return np.stack(out)

    def _rect(self, poses: np.ndarray, kidx: np.ndarray, grid) -> tuple[np.ndarray, ...]:
        """Cell index ranges [ix0, ix1) x [iy0, iy1) of each pose's footprint rectangle."""
        r = grid.resolution
        hx, hy = self._half[kidx, 0], self._half[kidx, 1]
        ix0 = np.clip(np.ceil((poses[:, 0] - hx - grid.x_min) / r - 0.5), 0, grid.nx).astype(int)
        ix1 = np.clip(np.floor((poses[:, 0] + hx - grid.x_min) / r - 0.5) + 1, 0, grid.nx).astype(int)
        iy0 = np.clip(np.ceil((poses[:, 1] - hy - grid.y_min) / r - 0.5), 0, grid.ny).astype(int)
        iy1 = np.clip(np.floor((poses[:, 1] + hy - grid.y_min) / r - 0.5) + 1, 0, grid.ny).astype(int)
        return ix0, np.maximum(ix1, ix0), iy0, np.maximum(iy1, iy0)

    def _apply_looks(self, context: Any, var: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """The diagonal variance after looks at ``poses`` (choice 3)."""
        if len(poses) == 0:
            return var
        if self.params.footprints == "rectangle":
            grid = context.grid
            img = grid.to_image(var).copy()
            kidx = np.abs(poses[:, 2][:, None] - self._heights[None, :]).argmin(axis=1)
            ix0, ix1, iy0, iy1 = self._rect(poses, kidx, grid)
            for j in range(len(poses)):
                block = img[iy0[j]:iy1[j], ix0[j]:ix1[j]]
                img[iy0[j]:iy1[j], ix0[j]:ix1[j]] = block * self._r2[kidx[j]] / (block + self._r2[kidx[j]])
            return grid.to_flat(img)
        out = var.copy()
        nx, ny = self._look_n
        for key in self._snap(poses):
            cells, _ = self._footprints(context, np.array([key]))
            r2 = self._r2[int(key) // (nx * ny)]
            v = out[cells]
            out[cells] = v * r2 / (v + r2)
        return out

    # ------------------------------------------------------------------ legs
    def _legs(self, context: Any, start: np.ndarray, phase: float, remaining: float):
        """Candidate legs from ``start``: end points, durations, shot poses (flat, with the
        index of the leg each belongs to), the phase after each leg and each leg's first
        segment's end (the leg's end itself for a straight leg; choice 11's routes: the
        visible end they pass through)."""
        p = self.params
        f = float(context.sensor.frequency_hz)
        period = 1.0 / f
        reach = p.max_leg_periods * period * float(context.speed_mps)
        lat = self._lattice[:, :3]
        d = np.linalg.norm(lat - start, axis=1)
        near = np.flatnonzero((d > 0.5) & (d <= reach))
        if near.size > p.max_candidates:
            near = near[np.argsort(d[near])[: p.max_candidates]]
        ends = lat[near]
        hidden = np.zeros((0, 3))
        if len(ends):
            seen = context.world.points_visible_from(start, ends)
            hidden = ends[~seen]
            ends = ends[seen]
        if len(ends) == 0:
            return ends, np.zeros(0), np.zeros((0, 3)), np.zeros(0, int), np.zeros(0), ends
        dist = np.linalg.norm(ends - start, axis=1)
        dur = np.maximum(nfabian_time(dist, context.speed_mps, context.accel_mps2), 0.1)
        dur = np.minimum(dur, max(remaining, 1e-3))
        leg_of, t, next_phase = _shot_clock(dur, phase, period)
        s = _profile(t / dur[leg_of])[:, None]
        shots = start + s * (ends[leg_of] - start)
        hops = ends
        if p.routes and len(hidden):
            routed = self._routes(context, start, ends, dist, hidden, reach, phase, remaining, period)
            if routed is not None:
                r_ends, r_dur, r_shots, r_leg_of, r_phase, r_hops = routed
                leg_of = np.concatenate([leg_of, r_leg_of + len(ends)])
                shots = np.concatenate([shots, r_shots])
                ends, dur = np.concatenate([ends, r_ends]), np.concatenate([dur, r_dur])
                next_phase = np.concatenate([next_phase, r_phase])
                hops = np.concatenate([hops, r_hops])
        return ends, dur, shots, leg_of, next_phase, hops

    def _routes(self, context: Any, start: np.ndarray, ends: np.ndarray, dist: np.ndarray, hidden: np.ndarray,
                reach: float, phase: float, remaining: float, period: float):
        """Choice 11: each node of ``hidden`` (within reach, not in a straight line from
        ``start``) through the visible end m of ``ends`` (``dist`` from the start) from which
        it is in a straight line and that makes |start - m| + |m - node| shortest (at most the
        reach). Two rest-to-rest segments, the shots on the sensor's clock along both. The
        same tuple as :meth:`_legs`, or None when no hidden node can be reached so."""
        n_e, n_h = len(ends), len(hidden)
        via = np.repeat(ends, n_h, axis=0)
        to = np.tile(hidden, (n_e, 1))
        ok = context.world.segments_flyable(via, to).reshape(n_e, n_h)
        total = dist[:, None] + np.linalg.norm(hidden[None, :, :] - ends[:, None, :], axis=2)
        total = np.where(ok & (total <= reach), total, np.inf)
        best = total.argmin(axis=0)
        keep = np.flatnonzero(np.isfinite(total[best, np.arange(n_h)]))
        if keep.size == 0:
            return None
        r_end, r_hop = hidden[keep], ends[best[keep]]
        d1 = np.maximum(nfabian_time(dist[best[keep]], context.speed_mps, context.accel_mps2), 0.1)
        d2 = np.maximum(nfabian_time(np.linalg.norm(r_end - r_hop, axis=1), context.speed_mps,
                                     context.accel_mps2), 0.1)
        dur = np.minimum(d1 + d2, max(remaining, 1e-3))
        leg_of, t, next_phase = _shot_clock(dur, phase, period)
        on_first = t <= d1[leg_of]
        s1 = _profile(np.minimum(t / d1[leg_of], 1.0))[:, None]
        s2 = _profile(np.clip((t - d1[leg_of]) / d2[leg_of], 0.0, 1.0))[:, None]
        shots = np.where(on_first[:, None], start + s1 * (r_hop[leg_of] - start),
                         r_hop[leg_of] + s2 * (r_end[leg_of] - r_hop[leg_of]))
        return r_end, dur, shots, leg_of, next_phase, r_hop

    # ------------------------------------------------------------------ decide
    def act(self, observation: Any, context: Any) -> np.ndarray:
        if context is None:
            raise ValueError("the lookahead planner needs the env's planning context")
        if self._lattice is None:
            self._setup(context)
        for end in self.plan(context):
            action = straight_leg_action(context, end)
            if flies_safely(context, action):
                return action
        self.n_fallbacks += 1
        return safe_hover_action(context)

    def plan(self, context: Any) -> list[np.ndarray]:
        """The first legs' end points of the best paths, best first (distinct)."""
        p = self.params
        grid = context.grid
        belief = context.belief
        var0 = np.asarray(belief.uncertainty, dtype=float).copy()
        terms = self._cell_terms(np.asarray(belief.mean, dtype=float))
        period = 1.0 / float(context.sensor.frequency_hz)
        start = np.asarray(context.position, dtype=float)
        # a path: (score, gain, time, position, phase, variance, first end)
        paths = [(0.0, 0.0, 0.0, start, float(context.sensor_phase_s), var0, None)]
        finished = []
        for _level in range(p.depth):
            grown = []
            for _, gain, time, pos, phase, var, first in paths:
                remaining = float(context.remaining_s) - time
                if remaining <= 1e-6:
                    finished.append((gain / max(time, period), gain, time, pos, phase, var, first))
                    continue
                ends, dur, shots, leg_of, nphase, hops = self._legs(context, pos, phase, remaining)
                if len(ends) == 0:
                    finished.append((gain / max(time, period), gain, time, pos, phase, var, first))
                    continue
                value_of = self._rect_values if p.footprints == "rectangle" else self._look_values
                vals = np.bincount(leg_of, weights=value_of(context, var, terms, shots), minlength=len(ends))
                tot_gain = gain + vals
                tot_time = time + dur
                score = tot_gain / np.maximum(tot_time, period)
                best = np.argsort(-score)[: p.beam]
                for j in best:
                    new_var = self._apply_looks(context, var, shots[leg_of == j])
                    grown.append((float(score[j]), float(tot_gain[j]), float(tot_time[j]), ends[j],
                                  float(nphase[j]), new_var, hops[j] if first is None else first))
            if not grown:
                break
            grown.sort(key=lambda x: -x[0])
            paths = grown[: p.beam]
        finished.extend(paths)
        finished.sort(key=lambda x: -x[0])
        out: list[np.ndarray] = []
        for path in finished:
            first = path[6]
            if first is not None and not any(np.allclose(first, o) for o in out):
                out.append(np.asarray(first, dtype=float))
        return out
