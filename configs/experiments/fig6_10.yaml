# Fig. 6.10: adaptive (UCB acquisition, the scenario's objective) against non-adaptive
# (variance reduction) planning on the Fig. 5.10 world; "the average result of 25
# experiments each"; RSE. The thesis: both behave alike at first and then saturate at
# different values, the adaptive one lower; with the victims scattered (people_scattered:
# the released world's "Scattered Humans") the two perform alike.
kind: experiment
name: fig6_10
description: "Adaptive IPP (UCB acquisition) vs non-adaptive IPP (variance reduction)"
thesis: "Fig. 6.10"
scenarios: [people_one_side, people_scattered]
agents: [ipp, ipp_variance]
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ipp, than: ipp_variance, metric: rse, at: final, scenario: people_one_side,
     text: "an adaptive strategy performs better than a non-adaptive strategy in reducing the RSE of the map"}
  # margins stated before the run: 0.2 RSE, below the thesis's average band std of its GP runs (0.25-0.46)
  - {equivalent: ipp, to: ipp_variance, margin: 0.2, metric: rse, at: {window: [0, 30]}, scenario: people_one_side,
     text: "both planners behave the same at the beginning and then saturates at different values"}
  - {equivalent: ipp, to: ipp_variance, margin: 0.2, metric: rse, at: final, scenario: people_scattered,
     text: "if the victims are uniformly scattered in the environment, an adaptive planner performs like a non-adaptive planner"}
quick: {trials: 4}
