# Fig. 6.11: the adaptive IPP planner against coverage at its best altitude (10 m, Fig. 6.9)
# and random sampling (Alg. 7) on the Fig. 5.10 world with a GP map. The thesis text says
# "the results of 25 flights each" (the design note's 100 is the count of Figs. 6.1-6.5 and
# 6.17); its plot runs to 150 s. RSE (6.1) against flight time.
kind: experiment
name: fig6_11
description: "IPP (CMA-ES, UCB acquisition) vs coverage at 10 m vs random sampling, GP map"
thesis: "Fig. 6.11"
scenarios: [people_one_side]
agents: [ipp, coverage, random]
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: auc,
     text: "the adaptive IPP planner quickly reduces the RSE of the map compared to other planners"}
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: final}
quick: {trials: 4}
