# Issue 15: the thesis planner, coverage and random sampling on a field of nine hectares
# (configs/scenarios/large_field.yaml: 300 m x 300 m, 160,000 cells, the scalable GP map
# local_gp). Agents and their settings are Fig. 6.11's (coverage at its best altitude, 10 m).
# The budget is the scenario's, 15,000 s (the thesis's 150 s per 900 m^2); the quick variant
# flies a tenth of it. No thesis figure: the claims test the Fig. 6.11 question at scale.
kind: experiment
name: large_field
description: "IPP vs coverage at 10 m vs random sampling on a 300 m x 300 m field (local_gp map)"
scenarios: [large_field]
agents: [ipp, coverage, random]
trials: 5
metrics: [rse, trace, targets_found]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: auc}
  - {better: ipp, than: [coverage_10m, random], metric: trace, at: final}
quick: {trials: 2, budget_s: 1500}
