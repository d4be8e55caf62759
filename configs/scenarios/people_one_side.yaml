# Fig. 5.10: the benchmark world of chapters 5 and 6 (Figs. 6.1, 6.6, 6.7-6.11, 6.13-6.14).
# The default scenario. GP map, adaptive UCB acquisition objective, 150 s (Fig. 6.11).
kind: scenario
name: people_one_side
description: "Fig. 5.10: seven people on one side of the field, a central building"
thesis: "Fig. 5.10, 6.10, 6.11"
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
sensor:   # the two models, stated apart (ipp_gym.sensors): the truth side and the map's side
  measurement: detections
  type: objects   # the detector (YOLO) per object: recall from Fig. 3.13's fit (h_opt 10, sigma 10, h_sat 20: l. 868), rare person-sized false boxes (ipp_gym.sensors.ObjectDetector)
  detection_model: {p_max: 0.95, p_min: 0.1, h_opt_m: 10, sigma_m: 10, h_sat_m: 20}   # the per-cell model's draws (type per_cell, sensitivity runs): Fig. 3.14's fit
  noise: {a: 1, b: 0.05}          # what the GP fuses with: 3.9 with A = 1, B = 0.05 (thesis.txt l. 1580)
  miss_reading: 0.0470588235      # 12/255: a cell without a detection, tmplanner_continuous grid_map.cpp updateMapFromImage
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}   # eq. 5.8: h_opt of Fig. 3.13 (10 m, l. 868) and the width of Fig. 5.9 and the released code (7 m); the released N(18, 7) is agent ipp_released_weight
