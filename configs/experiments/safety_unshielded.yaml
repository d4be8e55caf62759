# Issue 27, point 8, the contrast to experiment safety: the same worlds, seeds, env and audit,
# every shipped single-UAV policy flying raw, as trained (no shield). A learned policy picks
# its action without looking at the world: these counts are what the shield prevents.
kind: experiment
name: safety_unshielded
description: "The shipped policies without the shield on the safety worlds: contacts and band exits"
thesis: "3.3.1 (obstacles and danger zones); a reconstruction"
scenarios: [safety_worlds]
agents: [ppo, ppo_random_side, sac_random_side, ppo_search, ppo_search_v0, sac_search]
trials: 50
seed: 0
budget_s: 150
audit: true
env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
overrides:
  flight: {control_points: 2}
metrics: [targets_found, rse]
quick: {trials: 1}
