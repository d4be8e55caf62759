# Issue 28: the leaderboard's four small entries with every row but ipp_bo, the board in
# the README (1200 trials, ~36 min on 2 workers on the 2-core machine). The suite itself
# (configs/experiments/leaderboard.yaml) adds ipp_bo (~3 h on these entries) and large_field
# (hours a row: see the README). The rows and entries are the suite's, copied: a row's
# numbers here and there are the same flights.
kind: leaderboard
name: leaderboard_small
description: "The leaderboard's four small entries, every row but the thesis planner with BO"
agents:
  - lookahead             # the reference planner (ipp_gym.agents.lookahead)
  - {config: lookahead, name: lookahead_se, params: {value: squared_error, height_step_m: null}}   # its squared-error look value (choice 5), on choices 1-4's two heights as published
  - ipp                   # the thesis planner, its thesis settings (CMA-ES, 15 evaluations)
  - {config: ipp, name: ipp_60evals, params: {max_evals: 60, popsize: 15}}   # the thesis planner, stronger settings (issue 28, point 4)
  - {config: ipp, name: ipp_no_time_division, params: {objective: {per_second: false}}}   # 5.1 without dividing by flight time
  - coverage_best         # the lawnmower at the best height for the scenario's detector
  - greedy                # the greedy layered search alone (Alg. 5/6)
  - random                # random sampling (Alg. 7)
  - ppo                   # PPO, people_one_side (models/ppo_people_one_side.zip)
  - ppo_search            # PPO, SB3 defaults, SearchSafeProcedural-v1
  - ppo_search_v2         # PPO, SB3 defaults, 1M steps on SearchSafeProcedural-v2 (issue 29)
  - sac_search            # SAC, SB3 defaults, SearchSafeProcedural-v1
entries:
  - {scenario: people_one_side, label: default, trials: 25, budget_s: 150, quick_budget_s: 20}       # Fig. 6.11's world and budget
  - {scenario: people_scattered, label: scattered, trials: 25, budget_s: 150, quick_budget_s: 20}    # the released world's Scattered Humans
  - {scenario: random_tall_15, label: random_tall, trials: 25, budget_s: 300, quick_budget_s: 20}    # Figs. 6.3, 6.5: 15 tall obstacles, 7 random people
  - scenario: procedural_search                                                      # the learnable family (issue 26)
    label: procedural
    trials: 25
    budget_s: 150
    env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
    overrides: {flight: {control_points: 2}}
    quick_budget_s: 20
