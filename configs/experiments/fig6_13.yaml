# Fig. 6.13: CMA-ES against BO as the path optimiser with variance reduction as the
# objective, the same number of evaluations; 25 flights each (as Figs. 6.14-6.15); RSE.
# The thesis: CMA-ES "slightly better" in mean, average standard deviation 0.2501 against
# 0.3507 for BO. BO costs ~4 s a decision: the quick variant is short.
kind: experiment
name: fig6_13
description: "CMA-ES vs BO with the variance objective"
thesis: "Fig. 6.13"
scenarios: [people_one_side]
agents:
  - {config: ipp_variance, name: cmaes_variance}
  - {config: ipp_bo, name: bo_variance, params: {objective: {type: variance}}}
trials: 25
budget_s: 150
metrics: [rse]
claims:
  - {better: cmaes_variance, than: bo_variance, metric: rse, at: final_half,
     text: "the CMAES can be found to be performing slightly better than BO. The final half of the plot is the relevent part"}
  - {lower_band_std: cmaes_variance, than: bo_variance, metric: rse,
     text: "the average standard deviation of flights with BO running is 0.3507, while that of CMAES is 0.2501"}
quick: {trials: 2, budget_s: 60}
