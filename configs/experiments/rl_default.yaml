# Issue 6: the shipped learned policy (configs/agents/ppo.yaml -> models/ppo_people_one_side.zip)
# beside the thesis planner and the baselines on the default scenario, over 20 seeds held out
# from its training (training episodes use seeds >= 100000, its model selection 1000-1005;
# these trials use 0-19). Ch. 2 of the thesis argues policy learning does not suit this
# problem; the claims test the two halves of that: does the policy beat random sampling, and
# does the planner still beat the policy.
kind: experiment
name: rl_default
description: "Learned policy (PPO) vs IPP, coverage at 10 m and 20 m, random sampling, on the policy's training world; GP map, 150 s"
# The world the shipped policy was trained on (issue 26): people_one_side_v1, the first
# reconstruction of the default world (per-cell detector, the released code's height
# weighting N(18, 7)), not people_one_side as issues 12 and 25 made it; the planners fly it too.
scenarios: [people_one_side_v1]
agents: [ppo, ipp, coverage, coverage_20m, random]
trials: 20
seed: 0
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ppo, than: random, metric: rse, at: final,
     text: "the shipped policy beats random sampling (issue 6)"}
  - {better: ipp, than: ppo, metric: rse, at: final,
     text: "policy learning is not the most suitable solution for target search using UAV (ch. 2)"}
quick: {trials: 4}
