# Fig. 6.14: the layered optimisation with the UCB acquisition objective: CMAES-BO (the
# field by BO-UCB acquisition, the path by CMA-ES: the default planner) against BO-BO (the
# path by BO too); 25 flight trials; RSE. The thesis: BO finds it hard to reach the optimum
# towards the end; average standard deviation 0.2707 (CMAES-BO) against 0.4628 (BO-BO).
kind: experiment
name: fig6_14
description: "CMAES-BO vs BO-BO with the UCB acquisition objective"
thesis: "Fig. 6.14"
scenarios: [people_one_side]
agents:
  - {config: ipp, name: cmaes_bo}
  - {config: ipp_bo, name: bo_bo}
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: cmaes_bo, than: bo_bo, metric: rse, at: final,
     text: "the CMAES decreases the resultant RSE to a lower value"}
  - {lower_band_std: cmaes_bo, than: bo_bo, metric: rse,
     text: "an average standard deviation of 0.2707 for CMAES-BO, and 0.4628 for BO-BO"}
quick: {trials: 2, budget_s: 60}
