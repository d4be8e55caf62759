# Fig. 6.12: the Fig. 5.10 world on an occupancy grid, entropy-reduction objective.
# Identical to people_one_side except for map and objective.
kind: scenario
name: people_one_side_og
description: "Fig. 5.10 world with an OG map and the entropy objective (Fig. 6.12)"
thesis: "Fig. 5.10, 6.12, 6.15"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # guess: as in people_one_side
targets:   # guess: as in people_one_side
  - {center_m: [6.75, 9.75], size_m: [1.5, 1.5]}
  - {center_m: [11.25, 12.0], size_m: [1.5, 1.5]}
  - {center_m: [9.0, 4.5], size_m: [1.5, 1.5]}
  - {center_m: [12.75, 0.0], size_m: [1.5, 1.5]}
  - {center_m: [7.5, -4.5], size_m: [1.5, 1.5]}
  - {center_m: [11.25, -9.0], size_m: [1.5, 1.5]}
  - {center_m: [6.0, -12.0], size_m: [1.5, 1.5]}
sensor:
  measurement: detections
  classifier: {p_max: 0.95, p_min: 0.2, h_opt_m: 15, sigma_m: 20, h_sat_m: 25.5}   # ch. 6; its printed "P_min = 0.8" is 1 - p_min
map:
  type: og
  prior_mean: 0.1
  obstacle_prior: 0.02
objective:
  type: entropy
