# Fig. 6.12: the same comparison on an occupancy grid (people_one_side_og), where the IPP
# planner reduces entropy. The thesis gives no trial count for it ("a similar experiment"
# to Fig. 6.11): 25 as there. RSE and entropy against flight time.
kind: experiment
name: fig6_12
description: "IPP (CMA-ES, entropy reduction) vs coverage at 10 m vs random sampling, OG map"
thesis: "Fig. 6.12"
scenarios: [people_one_side_og]
agents: [ipp_og, coverage, random]   # ipp_og: the released discrete planner's CMA-ES settings
trials: 25
budget_s: 150
metrics: [rse, entropy, targets_found]
claims:
  - {better: ipp_og, than: [coverage_10m, random], metric: rse, at: final,
     text: "entropy reduction based IPP planner performs better than other planners"}
  - {better: ipp_og, than: [coverage_10m, random], metric: entropy, at: final}
quick: {trials: 4}
