# Issue 7's separation check: over 50 seeds, no two UAVs of a 4-UAV team under the IPP
# planner with sequential allocation come within the separation distance (twice the UAV
# radius). The report's "UAV separation" section gives the closest approach over all
# trials (the env samples every pair every 0.05 s; a closer pass would also have ended the
# flight as a collision, counted in the collisions column).
kind: experiment
name: multi_uav_separation
description: "4 UAVs under the IPP planner, 50 seeds: the closest any two UAVs come"
scenarios: [scattered_people]
agents: [ipp]
n_uavs: [4]
trials: 50
metrics: [rse, collisions]
quick: {trials: 2}
