# Benchmark the installed package by its bare entry-point name beside two shipped agents.
# From this folder, after `pip install .`:   ipp-gym run experiment.yaml
kind: experiment
name: varfrontier_vs_baselines
description: "varfrontier (a third-party package) vs random sampling and coverage, OG map, 30 s"
scenarios: [people_one_side_og]
agents:
  - varfrontier                                   # the entry point's bare name
  - {config: varfrontier, name: varfrontier_12m, params: {altitude_m: 12}}
  - random
seeds: [0, 1]                                     # seeds alone: two trials per agent
budget_s: 30
metrics: [rse, entropy]
claims:
  - {better: varfrontier, than: random, metric: entropy, at: final, text: "it removes more entropy than random"}
