# Issue 28: the reference planner's design choices on the leaderboard's four small entries and
# seeds (README, Leaderboard: the tables of choices 9 and 11). lookahead is the default
# (choice 9), lookahead_c7 choice 7 (the found term at every height), lookahead_routes choice
# 11 (legs around obstacles, an option); the thesis planner and coverage at its best height as
# the baselines. 500 trials, ~25 min on 2 workers: ipp-gym run configs/experiments/leaderboard_choices.yaml
kind: leaderboard
name: leaderboard_choices
description: "issue 28: the reference planner's choices 9, 7 and 11 beside the thesis planner and coverage, the suite's four small entries and seeds"
agents:
  - lookahead
  - {config: lookahead, name: lookahead_c7, params: {found_heights: all}}
  - {config: lookahead, name: lookahead_routes, params: {routes: true}}
  - ipp
  - coverage_best
entries:
  - {scenario: people_one_side, label: default, trials: 25, budget_s: 150, quick_budget_s: 20}
  - {scenario: people_scattered, label: scattered, trials: 25, budget_s: 150, quick_budget_s: 20}
  - {scenario: random_tall_15, label: random_tall, trials: 25, budget_s: 300, quick_budget_s: 20}
  - scenario: procedural_search
    label: procedural
    trials: 25
    budget_s: 150
    env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
    overrides: {flight: {control_points: 2}}
    quick_budget_s: 20
