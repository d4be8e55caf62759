# Multi-UAV search (issue 7; the thesis's future work, ch. 8): RSE against flight time for
# teams of 1, 2 and 4 UAVs under each planner, on the two thesis worlds with people. A team
# shares one belief and one clock (the multi-UAV env's synchronised segments); the budget is
# per UAV, so every team flies the scenario's budget. Each planner flies as a team through
# ipp_gym.agents.team.TeamAgent: the IPP planner with sequential allocation (each UAV plans on the
# belief after its teammates' predicted looks, keeping twice its radius from their flights),
# coverage with the field cut into one strip per UAV, random sampling per UAV, and the
# shared-parameter PPO policy (configs/agents/ppo_team.yaml: trained on people_one_side with
# 2 UAVs; on scattered_people and at 1 and 4 UAVs it flies outside its training).
# The names in the results are <agent>_x<N>; ipp_x1 is the single-UAV planner itself.
kind: experiment
name: multi_uav
description: "Teams of 1, 2 and 4 UAVs: IPP with sequential allocation, coverage strips, random; GP maps"
thesis: "ch. 8 (future work)"
scenarios: [scattered_people, people_one_side]
agents: [ipp, coverage, random, ppo_team]
n_uavs: [1, 2, 4]
start_spacing_m: 3.0
trials: 10
metrics: [rse, targets_found, collisions]
claims:
  - {faster: ipp_x4, than: ipp_x1, ratio: 0.5, metric: rse, scenario: scattered_people,
     text: "4 UAVs reach the single UAV's final RSE in less than half its flight time (issue 7)"}
  - {better: ipp_x2, than: ipp_x1, metric: rse, at: final}
  - {better: ipp_x4, than: ipp_x2, metric: rse, at: final}
  - {better: ppo_team_x2, than: random_x2, metric: rse, at: final, scenario: people_one_side,
     text: "the team policy beats random sampling where it was trained"}
  - {better: ipp_x4, than: [coverage_10m_x4, random_x4, ppo_team_x4], metric: rse, at: auc}
quick: {trials: 2, n_uavs: [1, 4]}   # the claims about ipp_x2 drop out
