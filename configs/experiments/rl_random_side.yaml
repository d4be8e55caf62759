# Issue 13, point 6: the fair test of the thesis's chapter-2 argument against policy
# learning. rl_default's policy was trained and tested on one world whose people never
# move, so it could learn where they stand. Here the people are redrawn for every seed
# (people_random_side: seven people on a random half of the field, at random places in
# it), the policies are trained on seeds >= 100000 and selected on 1000-1004, and every
# agent is tested on seeds 0-19, worlds none of them has seen. The planners fly the
# thesis's env (a contact ends the trial), the learned policies included.
kind: experiment
name: rl_random_side
description: "PPO and SAC trained on people redrawn per seed vs IPP, coverage, random; GP map, 150 s"
scenarios: [people_random_side]
# the world the policies were trained on (issue 26): SearchSafeRandomPeople-v0 pins the
# per-cell detector and the released code's weighting over people_random_side
# (ipp_gym.PRE_DETECTOR_PIN), which issue 25 moved to the object-level detector
overrides:
  sensor: {type: per_cell}
  objective: {height_weight: {center_m: 18.0, width_m: 7.0}}
agents: [ppo_random_side, sac_random_side, ipp, coverage, coverage_20m, random]
trials: 20
seed: 0
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ppo_random_side, than: random, metric: rse, at: final,
     text: "PPO trained on redrawn people beats random sampling on unseen worlds"}
  - {better: sac_random_side, than: random, metric: rse, at: final,
     text: "SAC trained on redrawn people beats random sampling on unseen worlds"}
  - {better: ipp, than: ppo_random_side, metric: rse, at: final,
     text: "policy learning is not the most suitable solution for target search using UAV (ch. 2; PPO)"}
  - {better: ipp, than: sac_random_side, metric: rse, at: final,
     text: "policy learning is not the most suitable solution for target search using UAV (ch. 2; SAC)"}
quick: {trials: 4}
