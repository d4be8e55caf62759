# Chapter 7: the real flight in the lab (thesis.txt l. 1940-2060), simulated: the 3.4 m x
# 3.4 m x 2 m room with one cuboid and four A4 prints of people (configs/scenarios/lab.yaml),
# an occupancy grid fused with eqs. 7.1-7.2, 150 s, the UAV at 0.2 m/s. The thesis flew once;
# 10 seeds here (a reconstruction). The planner: the released discrete planner's settings
# (ipp_og; the thesis states none for the lab). The thesis: "The UAV took reliable paths that
# never collided with obstacles"; "the UAV is restricted within an altitude of 1m. This is due
# to the role of saturation height hsat = 1m"; the entropy of the map falls (Fig. 7.8); "all
# the four humans were found" at the end of the 150 s.
kind: experiment
name: ch7_lab
description: "Ch. 7: the lab flight (OG map, eqs. 7.1-7.2, one cuboid, four people)"
thesis: "Ch. 7, Figs. 7.5-7.8"
scenarios: [lab]
agents: [ipp_og]
trials: 10
budget_s: 150
metrics: [entropy, targets_found, max_height_m]
claims:
  - {equals: ipp_og, value: 0, metric: collisions,
     text: "The UAV took reliable paths that never collided with obstacles"}
  - {below: ipp_og, threshold: 1.0, metric: max_height_m, at: max,
     text: "the UAV is restricted within an altitude of 1m. This is due to the role of saturation height hsat = 1m"}
  - {decreasing: ipp_og, metric: entropy,
     text: "the entropy of the map decreases over the flight"}
  - {equals: ipp_og, value: 4, metric: targets_found, at: final,
     text: "all the four humans were found at the end of the 150 s flight"}
quick: {trials: 2}
