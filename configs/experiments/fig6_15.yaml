# Fig. 6.15: CMA-ES against BO with entropy reduction on the occupancy grid
# (people_one_side_og); 25 flight trials; RSE. The thesis: both reach similar RSE, "BO
# having a slightly better mean", but CMA-ES spreads less (0.2869 against 0.3266).
kind: experiment
name: fig6_15
description: "CMA-ES vs BO with the entropy objective on an OG map"
thesis: "Fig. 6.15"
scenarios: [people_one_side_og]
agents:
  - {config: ipp_og, name: cmaes_entropy}      # the released discrete planner's CMA-ES settings
  - {config: ipp_og_bo, name: bo_entropy}
trials: 25
budget_s: 150
metrics: [rse, entropy]
claims:
  # margin stated before the run: 0.2 RSE, below the thesis's average band std here (0.29, 0.33)
  - {equivalent: cmaes_entropy, to: bo_entropy, margin: 0.2, metric: rse, at: final,
     text: "both optimizers are able to decrease the RSE to similar values, with BO having a slightly better mean"}
  - {lower_band_std: cmaes_entropy, than: bo_entropy, metric: rse,
     text: "CMAES is able to generate flights with very similar performance with an average standard deviation of 0.2869, when compared to 0.3266 by BO"}
quick: {trials: 2, budget_s: 60}
