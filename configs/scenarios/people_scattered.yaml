# The Fig. 5.10 world with its people scattered over the field: the thesis's corollary of
# Fig. 6.10, "if the victims are uniformly scattered in the environment, an adaptive planner
# performs like a non-adaptive planner" (thesis.txt l. 1804-1806). No figure shows it; the
# positions are the released code's "Scattered Humans" block of the Gazebo world
# (tmplanner_tools/sim/worlds/tags_discrete.world, commented out there), each person the
# 0.75 m x 2 m strip of tmplanner_discrete/src/grid_map.cpp addHumanToGroundTruth.
kind: scenario
name: people_scattered
description: "Fig. 5.10's world with the seven people scattered (the released world's Scattered Humans)"
thesis: "Fig. 6.10 (corollary)"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # as people_one_side
targets:   # the cells the released code's index loop marks for each person
  - {center_m: [8.25, 13.125], size_m: [1.5, 2.25]}   # person at (8, 12)
  - {center_m: [-6, -9], size_m: [1.5, 3]}   # person at (-6, -10)
  - {center_m: [12, 1.125], size_m: [1.5, 2.25]}   # person at (12, 0)
  - {center_m: [-6.75, 13.125], size_m: [1.5, 2.25]}   # person at (-7, 12)
  - {center_m: [3.75, -9.75], size_m: [1.5, 3]}   # person at (4, -11)
  - {center_m: [-12, -4.875], size_m: [1.5, 2.25]}   # person at (-12, -6)
  - {center_m: [0, 8.25], size_m: [1.5, 3]}   # person at (0, 7)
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
