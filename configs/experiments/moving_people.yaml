# Issue 30: searching for people who walk. The thesis's future work ("search for spatio-
# temporal phenomena", thesis.txt l. 2109-2111); no thesis figure, and nothing here is tuned
# toward a verdict. people_scattered's seven people walk a correlated random walk (ipp_gym.motion)
# at two speeds, a slow walk (0.5 m/s) and a normal one (1.4 m/s), and the GP map forgets with
# the correlation time of the cells' occupancy measured under each walk (2.4 s and 1.0 s;
# configs/scenarios/people_scattered_moving.yaml). Every map metric is taken against the truth
# at the time of each decision; a walking person is found at the first look or decision at
# which the map's mean over the cells they stand on then reaches 0.5, and stays found
# (ipp_gym.scenario.Instance.metrics).
# The planners: the thesis's IPP planner (on the temporal map), the lawnmower at 10 m repeated
# until the budget ends (a single pass would land after ~100 s and stop looking), random
# sampling, greedy, and the reference planner (lookahead). The third scenario flies the slow
# walk on the static map (no time model), to measure what forgetting is worth. What wins is
# reported as measured.
kind: experiment
name: moving_people
description: "IPP, lookahead, greedy, repeated coverage and random on people walking at 0.5 and 1.4 m/s"
thesis: "ch. 8, future work (reconstruction)"
scenarios:
  - {name: people_scattered_moving, label: walk_0.5}
  - name: people_scattered_moving
    label: walk_1.4
    overrides: {target_motion: {speed_mps: 1.4}, map: {time_constant_s: 1.0}}
  - name: people_scattered_moving   # the slow walk on a map without the time model: what forgetting is worth
    label: walk_0.5_static_map
    overrides: {map: {time_constant_s: null}}
agents:
  - ipp
  - {config: coverage, name: coverage_repeated, params: {passes: null, return_to_start: false}}
  - random
  - greedy
  # the reference planner as these rows were published (2026-12-23): its two look heights,
  # choices 1-4 (agents/lookahead.py); its default since has the height ladder (choice 6)
  # and the found weight (choice 7)
  - {config: lookahead, name: lookahead, params: {height_step_m: null, found_weight: 0}}
trials: 25
budget_s: 150
metrics: [rse, targets_found, false_alarms]
claims:
  - {better: lookahead, than: [ipp, coverage_repeated, random, greedy], metric: rse, at: auc,
     text: "the reference planner keeps the map of walking people closest to the truth (not a thesis claim)"}
  - {better: ipp, than: [coverage_repeated, random], metric: rse, at: auc,
     text: "the thesis's adaptive planner beats the repeated lawnmower and random sampling on walking people (not a thesis claim)"}
  - {better: lookahead, than: [ipp, coverage_repeated, random, greedy], metric: targets_found, at: final,
     text: "the reference planner locates more of the walking people (not a thesis claim)"}
  - {better: ipp, than: [coverage_repeated, random], metric: targets_found, at: final,
     text: "the thesis's adaptive planner locates more walking people than the lawnmower and random sampling (not a thesis claim)"}
quick: {trials: 2, budget_s: 30}
