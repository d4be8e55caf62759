# Issue 26: people_random_side with each person the block of cells the released code marks
# on this 0.75 m grid (1.5 m x 2.25 m or 1.5 m x 3 m: 6 or 8 cells, as people_one_side lists
# them; tmplanner_discrete grid_map.cpp addHumanToGroundTruth's truncating index loop),
# not the bare 0.75 m x 2 m strip snapped to 3 cells: a 3-cell person is half the released
# code's, and even a lawnmower at the detector's best height found 0.5 of 7 of them in 150 s
# (the yardstick, issue 26). The world of ipp_gym/SearchSafeRandomPeople-v2; people_random_side
# stays as it was for the -v0/-v1 ids and the shipped policies.
kind: scenario
name: people_random_side_v2
description: "Fig. 5.10's world, seven people (6 or 8 cells each) on a random half of the field, drawn per seed"
thesis: "Fig. 5.10 (people redrawn per seed: a reconstruction for the RL comparison)"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # as people_one_side
random_targets: {count: 7, size_m: [1.5, 2.25], max_size_m: [1.5, 3.0], half: random}
sensor:
  measurement: detections
  type: objects
  noise: {a: 1, b: 0.05}          # 3.9 with A = 1, B = 0.05 (thesis.txt l. 1580)
  miss_reading: 0.0470588235      # 12/255, tmplanner_continuous grid_map.cpp updateMapFromImage
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}   # eq. 5.8 (see people_one_side)
