# Fig. 6.4: obstacle density with small buildings (4 x 4 m, 13 m: the UAV flies over them),
# 5 and 15 of them at random positions drawn from each trial's seed; 100 flights each, 300 s;
# the thesis planner with the scenarios' variance objective; the trace of the GP covariance.
# The thesis: the initial variance decreases with the number of obstacles (no people under
# buildings) and "all the environments result in approximately the same variance after 300s".
kind: experiment
name: fig6_4
description: "IPP on 5 vs 15 random small (13 m) obstacles, variance objective"
thesis: "Fig. 6.4"
scenarios: [random_small_5, random_small_15]
agents: [ipp]
trials: 100
budget_s: 300
metrics: [trace]
claims:
  - {better: random_small_15/ipp, than: random_small_5/ipp, metric: trace, at: 0,
     text: "as the number of obstacles increases, the initial variance decreases"}
  # margin stated before the run: 50 (trace units), under 2 % of the field's prior trace (~2900)
  - {equivalent: random_small_15/ipp, to: random_small_5/ipp, margin: 50, metric: trace, at: final,
     text: "all the environments result in approximately the same variance after a run time of 300s"}
quick: {trials: 4, budget_s: 100}
