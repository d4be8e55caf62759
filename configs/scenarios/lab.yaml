# Chapter 7: the real flight in a 3.4 m x 3.4 m x 2 m lab, one cuboid, four A4 prints of
# people on the floor, OG map, entropy objective, YOLO model of eqs. 7.1-7.2.
kind: scenario
name: lab
description: "Ch. 7: the 3.4 m x 3.4 m x 2 m lab with one 0.5 x 0.7 x 1.3 m cuboid and four A4 images of people"
thesis: "Ch. 7, Fig. 7.2, 7.5-7.8, eqs. 7.1-7.2"
field:
  x_m: [-1.7, 1.7]   # guess: centred at the origin (the text gives only the size)
  y_m: [-1.7, 1.7]
  resolution_m: 0.2  # guess; 3.4 / 0.2 = 17 cells per side
flight:
  # Band: 0.5 m = the UAV radius above the floor; 1.8 m (guess) stays under the 2 m room.
  # The forward-model rule p_max g(h) > 0.5 > 1 - 0.7 g(h) holds for h < 1.21 m, and only
  # heights below h_sat_m = 1.0 m are checked (above it both inverse models are 0.5), so the
  # band validates; the planner finds no information above 1 m (Fig. 7.6).
  min_height_m: 0.5
  max_height_m: 1.8
  ceiling_m: 2.0     # the lab's height
  uav_radius_m: 0.5  # "at least 0.5 m away from the closest obstacle or boundary"
  start_m: [-1.1, -1.1, 1.0]   # guess: 0.6 m from the walls, > 2 m from the cuboid
  speed_mps: 0.2
  accel_mps2: 0.5
  control_points: 3  # guess: the chapter-6 default
  budget_s: 150
obstacles:
  - {type: box, center_m: [0.57, 1.15, 0.65], size_m: [0.5, 0.7, 1.3]}   # orientation (0.5 along x) is a guess
targets:   # guess: positions (A4 sheets, 0.21 m x 0.297 m); the top right corner is left inaccessible
  - {center_m: [-1.0, 0.9], size_m: [0.21, 0.297]}
  - {center_m: [1.1, -1.0], size_m: [0.21, 0.297]}
  - {center_m: [-0.2, -0.5], size_m: [0.21, 0.297]}
  - {center_m: [1.2, 0.2], size_m: [0.21, 0.297]}
sensor:
  fov_deg: [45, 60]    # guess: the Chameleon 3's lens is not given
  frequency_hz: 1.0
  measurement: detections
  # eqs. 7.1-7.2: 7.2 prints the factor 0.7 = 1 - p_min, so p_min = 0.3
  classifier: {p_max: 0.95, p_min: 0.3, h_opt_m: 0.6, sigma_m: 0.75, h_sat_m: 1.0}
  # 7.1-7.2 are the fit of the lab's own detector (YOLO2 Tiny flown vertically above a human
  # image, thesis.txt l. 1991): the object-level detector's F1 curve has the same h_opt,
  # sigma and h_sat; the ramp and the localisation error are chapter 6's scaled by the lab's
  # h_sat (1 m against 20 m): reconstructions. False boxes: A4-sized (the median target).
  type: objects
  objects: {h_opt_m: 0.6, sigma_m: 0.75, h_sat_m: 1.0, saturation_ramp_m: 0.05, localisation_std_m: 0.0075}
  detection_model: null   # the per-cell model's draws (type per_cell) from the classifier itself
map:
  type: og
  prior_mean: 0.1      # guess: the chapter-6 prior
  obstacle_prior: 0.02
objective:
  type: entropy
  height_weight: null  # 5.8's weighting (18 m, 7 m) belongs to the 26 m world and the acquisition objective
