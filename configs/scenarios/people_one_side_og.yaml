# Fig. 6.12: the Fig. 5.10 world on an occupancy grid, entropy-reduction objective.
# Identical to people_one_side except for map, objective and the map's inverse model (the OG
# fuses detections with chapter 6's model; the simulated detector is the same).
kind: scenario
name: people_one_side_og
description: "Fig. 5.10 world with an OG map and the entropy objective (Fig. 6.12)"
thesis: "Fig. 5.10, 6.12, 6.15"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # tags_discrete.world box_1 at (0, 0, 13); models/box/box.sdf: 10 x 4 x 26 m
targets:   # the released code's seven people: a 0.75 m x 2 m strip each, from (x - 0.375, y) to (x + 0.375, y + 2),
  # in tmplanner_discrete/src/grid_map.cpp, GridMap::setGroundTruth ("human") and addHumanToGroundTruth; the same
  # people stand in the Gazebo world tmplanner_tools/sim/worlds/tags_discrete.world (person_1..person_8).
  # Each rectangle below is the block of cells the code's truncating index loop marks (6 or 8 cells).
  - {center_m: [8.25, -10.875], size_m: [1.5, 2.25]}   # person at (8, -12)
  - {center_m: [-6.0, -6.0], size_m: [1.5, 3.0]}       # person at (-6, -7)
  - {center_m: [12.0, -6.0], size_m: [1.5, 3.0]}       # person at (12, -7)
  - {center_m: [-6.75, -10.875], size_m: [1.5, 2.25]}  # person at (-7, -12)
  - {center_m: [3.75, -9.75], size_m: [1.5, 3.0]}      # person at (4, -11)
  - {center_m: [-12.0, -4.875], size_m: [1.5, 2.25]}   # person at (-12, -6)
  - {center_m: [0.0, -6.0], size_m: [1.5, 3.0]}        # person at (0, -7)
sensor:   # the two models, stated apart: the detector is the same YOLO as on the GP map; the OG fuses with ch. 6's model
  measurement: detections
  type: objects   # the detector (YOLO) per object: recall from Fig. 3.13's fit (h_opt 10, sigma 10, h_sat 20: l. 868), rare person-sized false boxes (ipp_gym.sensors.ObjectDetector)
  detection_model: {p_max: 0.95, p_min: 0.1, h_opt_m: 10, sigma_m: 10, h_sat_m: 20}   # the per-cell model's draws (type per_cell, sensitivity runs): Fig. 3.14's fit
  classifier: {p_max: 0.95, p_min: 0.2, h_opt_m: 15, sigma_m: 20, h_sat_m: 25.5}   # the map's: ch. 6, thesis.txt l. 1580-1581; its printed "P_min = 0.8" is 1 - p_min (tmplanner_discrete grid_map.cpp computeFalseNegativeProbability: 1 - 0.8 g(h))
map:
  type: og
  prior_mean: 0.1
  obstacle_prior: 0.02
objective:
  type: entropy
