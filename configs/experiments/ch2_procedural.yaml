# Issue 26, point 6: the chapter-2 verdict on the procedural family. The thesis dismisses
# policy learning for target search without testing it ("policy learning is not the most
# suitable solution for target search using UAV", ch. 2). Here every agent flies the
# learnable id ipp_gym/SearchSafeProcedural-v1's env (a contact ends the episode, the search
# reward, a spent budget terminates, a leg at least 1 m, one waypoint per action, x and y of
# an action a move from the UAV) on 25 worlds none has seen (seeds 0-24; training seeds are
# >= 100000): the thesis planner, coverage at 10 m (the thesis's) and at 12.5 m (the height
# the yardstick chose on training seeds), random sampling, PPO with SB3's default
# hyperparameters, 200k steps (configs/agents/ppo_search.yaml), and SAC with SB3's defaults
# for the steps this 2-core machine allowed (configs/agents/sac_search.yaml, its record says
# how many). The GP covariance is float64 here (the id's float32 differs by ~1e-5 in the
# reward). Metrics: people found over time, RSE; the report adds the time until all are found.
kind: experiment
name: ch2_procedural
description: "Chapter 2 on the procedural worlds: IPP vs coverage vs random vs default PPO and SAC, search reward"
thesis: "ch. 2 (policy learning), on Figs. 6.2-6.5's random worlds"
scenarios: [procedural_search]
agents:
  - ipp
  - coverage
  - {config: coverage, name: coverage_12.5m, params: {altitude_m: 12.5}}
  - random
  - ppo_search
  - sac_search
trials: 25
seed: 0
budget_s: 150
env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
overrides:
  flight: {control_points: 2}   # one waypoint per action, as the learnable id (n_waypoints 1)
metrics: [targets_found, rse]
claims:
  - {better: ppo_search, than: random, metric: targets_found, at: final,
     text: "default PPO finds more people than random sampling (issue 26)"}
  - {better: ipp, than: ppo_search, metric: targets_found, at: final,
     text: "policy learning is not the most suitable solution for target search using UAV (ch. 2)"}
  - {better: ipp, than: ppo_search, metric: rse, at: final}
  - {better: sac_search, than: random, metric: targets_found, at: final,
     text: "default SAC finds more people than random sampling (issue 26)"}
  - {better: ipp, than: sac_search, metric: targets_found, at: final}
quick: {trials: 2}
