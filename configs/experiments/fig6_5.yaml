# Fig. 6.5: obstacle density with high-rise buildings (4 x 4 m, 26 m: the UAV cannot fly
# over them), 5 and 15 at random positions per trial; 100 flights each, 300 s; trace metric.
# The thesis: the initial variance again decreases with the number of obstacles, but with
# more of them "the planner finds it increasingly difficult to decrease the variance".
kind: experiment
name: fig6_5
description: "IPP on 5 vs 15 random tall (26 m) obstacles, variance objective"
thesis: "Fig. 6.5"
scenarios: [random_tall_5, random_tall_15]
agents: [ipp]
trials: 100
budget_s: 300
metrics: [trace]
claims:
  - {better: random_tall_15/ipp, than: random_tall_5/ipp, metric: trace, at: 0,
     text: "the initial variance decreases with the number of obstacles"}
  - {better: random_tall_5/ipp, than: random_tall_15/ipp, metric: trace, at: final,
     text: "as the number of obstacles increases, the planner finds it increasingly difficult to decrease the variance"}
quick: {trials: 4, budget_s: 100}
