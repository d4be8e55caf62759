# Issue 27, point 8: 1,000 flights, 0 contacts. Every shipped planner and every shipped
# single-UAV policy flies the same random worlds (safety_worlds: low and tall buildings, two
# danger zones, a random start, seven people; seeds 0-83: 12 agents x 84 = 1,008 flights), and every leg each commands is
# audited independently of the env (audit: true, ipp_gym.envs.audit.SafetyAudit: the plan
# cut at the budget sampled every 0.01 s against the world's signed distance and the flight
# band). The env is the learnable id SearchSafeProcedural-v1's (a contact ends the episode,
# a leg at least 1 m, one waypoint per action, x and y of an action a move from the UAV),
# the hardest for a planner's own safety check: a short leg is stretched to 1 m by the env.
# The learned policies fly with the shield (agents.safety.shield_action: each action
# checked as the env will fly it, an unsafe one replaced by the nearest safe leg); the same
# policies raw, as trained, are experiment safety_unshielded (the contrast, not part of the
# 0-contact claim). Metrics: people found and RSE (what safety costs).
kind: experiment
name: safety
description: "1,000+ audited flights over random worlds with danger zones and random starts: contacts and band exits"
thesis: "3.3.1 (obstacles and danger zones), Alg. 4 (collision check); a reconstruction"
scenarios: [safety_worlds]
agents:
  - ipp
  - ipp_bo
  - greedy
  - coverage
  - coverage_20m
  - random
  - {config: ppo, name: ppo_shielded, params: {shield: true}}
  - {config: ppo_random_side, name: ppo_random_side_shielded, params: {shield: true}}
  - {config: sac_random_side, name: sac_random_side_shielded, params: {shield: true}}
  - {config: ppo_search, name: ppo_search_shielded, params: {shield: true}}
  - {config: ppo_search_v0, name: ppo_search_v0_shielded, params: {shield: true}}
  - {config: sac_search, name: sac_search_shielded, params: {shield: true}}
trials: 84
seed: 0
budget_s: 150
audit: true
env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
overrides:
  flight: {control_points: 2}   # one waypoint per action, as the learnable id (n_waypoints 1)
metrics: [targets_found, rse]
quick: {trials: 1}
