# Issue 13, point 6: the Fig. 5.10 world with its people drawn afresh for every seed, so a
# learned policy cannot memorise where they stand. Everything but the people is
# people_one_side's (the released code's building, the YOLO detector fit, the GP map).
# Seven people as in Fig. 5.10 / tmplanner_discrete grid_map.cpp; each a 0.75 m x 2 m
# strip (addHumanToGroundTruth), snapped to whole cells (0.75 m x 2.25 m here). "On one
# side" as in Fig. 5.10, but which half of the field (x < 0, x > 0, y < 0, y > 0) and where
# in it are drawn from the seed: a reconstruction (the thesis and its code fix one layout).
kind: scenario
name: people_random_side
description: "Fig. 5.10's world, seven people on a random half of the field, drawn per seed"
thesis: "Fig. 5.10 (people redrawn per seed: a reconstruction for the RL comparison)"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # as people_one_side
random_targets: {count: 7, size_m: [0.75, 2.0], half: random}
sensor:
  measurement: detections
  type: objects   # the detector (YOLO) per object: recall from Fig. 3.13's fit (h_opt 10, sigma 10, h_sat 20: l. 868), rare person-sized false boxes (ipp_gym.sensors.ObjectDetector)
  detection_model: {p_max: 0.95, p_min: 0.1, h_opt_m: 10, sigma_m: 10, h_sat_m: 20}   # the per-cell model's draws (type per_cell, sensitivity runs): Fig. 3.14's fit
  noise: {a: 1, b: 0.05}
  miss_reading: 0.0470588235
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}   # eq. 5.8: h_opt of Fig. 3.13 (10 m, l. 868) and the width of Fig. 5.9 and the released code (7 m); the released N(18, 7) is agent ipp_released_weight
