# Issue 30, part 2: obstacles found in flight. The thesis's random tall worlds (Figs. 6.3,
# 6.5: 5 or 15 boxes 4 m x 4 m, 26 m tall, the flight band's ceiling, so the UAV must fly
# between them) flown twice on the same seeds: with the world known (the thesis's setting) and
# with only the field's bounds known at take-off, the buildings mapped in flight by a range
# sensor into a log-odds voxel map, every planner planning on the signed distance to space not
# known free (ipp_gym/perception.py; configs/scenarios/random_tall_15_unknown.yaml). Every
# planner, the thesis's and the reference planner, the baselines and a shipped learned policy
# (with the shield, which checks its action on the known map), every leg audited against the
# true world (audit: true): the 0-contact claim counts the unknown-world flights (6 agents x 2
# worlds x 20 seeds = 240). The cost of not knowing is each metric against the known-world
# runs of the same seeds. The env is the safety experiment's (a contact ends the episode, one
# waypoint per action, x and y a move, a leg at least 1 m). Nothing is tuned toward a verdict;
# the sensor and the voxel size are the scenario's stated reconstruction.
kind: experiment
name: unknown_obstacles
description: "every planner in the random tall worlds, known and found in flight: contacts and the cost of not knowing"
thesis: "Figs. 6.3, 6.5's worlds; ch. 8, future work (reconstruction)"
scenarios:
  - {name: random_tall_5, label: tall_5_known}
  - {name: random_tall_5, label: tall_5_unknown, overrides: {perception: {}}}
  - {name: random_tall_15, label: tall_15_known}
  - {name: random_tall_15, label: tall_15_unknown, overrides: {perception: {}}}
agents:
  - ipp
  # the reference planner as these rows were published (2026-12-23): its two look heights,
  # choices 1-4 (agents/lookahead.py); its default since has the height ladder (choice 6)
  # and the found weight (choice 7)
  - {config: lookahead, name: lookahead, params: {height_step_m: null, found_weight: 0}}
  - greedy
  - coverage
  - random
  - {config: ppo_search, name: ppo_search_shielded, params: {shield: true}}
trials: 20
seed: 0
budget_s: 100
audit: true
env: {contact: terminate, reward: search, budget_end: terminated, min_leg_m: 1.0, action_frame: relative}
overrides:
  flight: {control_points: 2}   # one waypoint per action, as the learnable ids (n_waypoints 1)
metrics: [rse, targets_found, false_alarms]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: auc,
     text: "in the unknown worlds too the thesis's planner keeps the map closer to the truth than coverage and random (not a thesis claim)"}
quick: {trials: 1, budget_s: 30}
