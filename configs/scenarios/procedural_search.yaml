# Issue 26: the procedural search task of the learnable id ipp_gym/SearchSafeProcedural-v0.
# Every seed draws the buildings and the people: six low buildings the UAV can overfly
# (4 m x 4 m, 13 m tall, as Figs. 6.2 and 6.4's random_small worlds) among four it cannot
# (4 m x 4 m, 26 m: the flight band's ceiling, as Figs. 6.3 and 6.5's random_tall worlds),
# and seven people anywhere on the field clear of the buildings, each the block of cells the
# released code marks for a person on this 0.75 m grid: 1.5 m x 2.25 m or 1.5 m x 3 m, 6 or 8
# cells (tmplanner_discrete grid_map.cpp addHumanToGroundTruth's truncating index loop over a
# 0.75 m x 2 m strip; people_one_side lists the seven it marks). The
# counts (6 + 4 buildings, 7 people as in Fig. 5.10) are a reconstruction: the thesis's
# random worlds have 5 or 15 boxes of one height. Everything else is people_one_side's:
# the object-level detector, the GP map, the UCB acquisition for the thesis planner, 150 s.
kind: scenario
name: procedural_search
description: "Random low and tall buildings and seven random people, drawn per seed"
thesis: "Figs. 6.2-6.5's random worlds with Fig. 5.10's people (a reconstruction for learning)"
flight:
  budget_s: 150
random_obstacles:
  - {count: 6, footprint_m: [4, 4], height_m: 13}   # the UAV can fly over these (Figs. 6.2, 6.4)
  - {count: 4, footprint_m: [4, 4], height_m: 26}   # and not over these (Figs. 6.3, 6.5)
random_targets: {count: 7, size_m: [1.5, 2.25], max_size_m: [1.5, 3.0]}   # snapped to whole cells: 2 x 3 or 2 x 4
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
