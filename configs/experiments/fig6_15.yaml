# Fig. 6.15: CMA-ES against BO with entropy reduction on the occupancy grid
# (people_one_side_og); 25 flight trials; RSE. The thesis: both reach similar RSE, "BO
# having a slightly better mean", but CMA-ES spreads less (0.2869 against 0.3266).
kind: experiment
name: fig6_15
description: "CMA-ES vs BO with the entropy objective on an OG map"
thesis: "Fig. 6.15"
scenarios: [people_one_side_og]
agents:
  - {config: ipp, name: cmaes_entropy}
  - {config: ipp_bo, name: bo_entropy}
trials: 25
budget_s: 150
metrics: [rse, entropy]
claims:
  - {lower_std: cmaes_entropy, than: bo_entropy, metric: rse, at: auc,
     text: "CMAES is able to generate flights with very similar performance with an average standard deviation of 0.2869, when compared to 0.3266 by BO"}
  - {better: bo_entropy, than: cmaes_entropy, metric: rse, at: final,
     text: "both optimizers are able to decrease the RSE to similar values, with BO having a slightly better mean"}
quick: {trials: 2, budget_s: 60}
