# Fig. 6.10: adaptive (UCB acquisition, the scenario's objective) against non-adaptive
# (variance reduction) planning on the Fig. 5.10 world; "the average result of 25
# experiments each"; RSE. The thesis: both behave alike at first and then saturate at
# different values, the adaptive one lower.
kind: experiment
name: fig6_10
description: "Adaptive IPP (UCB acquisition) vs non-adaptive IPP (variance reduction)"
thesis: "Fig. 6.10"
scenarios: [people_one_side]
agents: [ipp, ipp_variance]
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ipp, than: ipp_variance, metric: rse, at: final,
     text: "an adaptive strategy performs better than a non-adaptive strategy in reducing the RSE of the map"}
quick: {trials: 4}
