# people_scattered with people who walk (issue 30): the thesis's future work, "search for
# spatio-temporal phenomena" (thesis.txt l. 2109-2111). Neither the thesis nor the released
# code moves a person or forgets a reading, so the walk and the map's time model are
# reconstructions, stated here and in docs/architecture.md ("People who move"):
# - the seven people of people_scattered start where they stand there and walk a correlated
#   random walk at 0.5 m/s, a slow walk (a normal one is about 1.4 m/s; the moving_people
#   experiment flies both), the heading diffusing 30 deg per square-root second, stepped
#   every 0.5 s; they turn away from the walls and the building (ipp_gym.motion);
# - the map forgets: time_constant_s = 2.4 s, the correlation time of the cells' occupancy
#   under this walk, measured (ipp_gym.motion.occupancy_correlation_time: the integral of the
#   autocorrelation, 10 seeds x 150 s; tests/test_moving.py re-measures it), so that the
#   map's e^(-t/tau) decorrelation matches the walk's. The moving_people experiment sets it per
#   speed by the same measurement (1.0 s at 1.4 m/s).
kind: scenario
name: people_scattered_moving
description: "people_scattered with the seven people walking at 0.5 m/s and a map that forgets (tau 2.4 s)"
thesis: "ch. 8, future work (spatio-temporal phenomena; reconstruction)"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # as people_one_side
target_motion: {model: random_walk, speed_mps: 0.5, turn_std_deg: 30, step_s: 0.5}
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
  time_constant_s: 2.4   # the walk's measured occupancy correlation time (see the header)
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}   # eq. 5.8: h_opt of Fig. 3.13 (10 m, l. 868) and the width of Fig. 5.9 and the released code (7 m); the released N(18, 7) is agent ipp_released_weight
