# Fig. 6.9: the coverage planner at several altitudes on the Fig. 5.10 world (GP map, RSE).
# "As altitude increases, the performance of the coverage planner decreases"; 10 m is kept
# for the benchmarks. The thesis gives no trial count here: 25, as for the benchmarks; the
# budget of Fig. 6.8, 150 s. The planner is deterministic; trials differ in the sensor's draws.
kind: experiment
name: fig6_9
description: "Coverage planner at 10, 15 and 20 m"
thesis: "Fig. 6.9"
scenarios: [people_one_side]
agents:
  - coverage                                                   # coverage_10m
  - {config: coverage, name: coverage_15m, params: {altitude_m: 15}}
  - coverage_20m
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: coverage_10m, than: [coverage_15m, coverage_20m], metric: rse, at: final,
     text: "as altitude increases, the performance of the coverage planner decreases"}
  - {better: coverage_15m, than: coverage_20m, metric: rse, at: final}
quick: {trials: 4}
