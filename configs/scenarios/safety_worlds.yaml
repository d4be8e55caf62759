# Issue 27, point 8: the safety experiment's random worlds. procedural_search's worlds (six
# buildings the UAV can overfly, 13 m, among four it cannot, 26 m: Figs. 6.2-6.5's random
# worlds) plus two danger zones and a random start, all drawn per seed; seven random people.
# A danger zone is "a central location and a critical radius ... a high cylindrical obstacle
# during the path planning, while the region is treated as transparent while mapping"
# (thesis 3.3.1, thesis.txt l. 606-607): a transparent cylinder as tall as the world. Their
# count and radii (2-4 m) are a reconstruction: the thesis's one danger zone is Fig. 3.4's
# reactor, whose size the text does not give. The start is drawn anywhere in the field and
# the flight band, at least 0.5 m beyond the UAV's radius from everything (above a low
# building too), a reconstruction: the thesis starts every flight at (-10, 0, 13). The
# detector, map and objective are procedural_search's.
kind: scenario
name: safety_worlds
description: "Random low and tall buildings, two random danger zones, a random start and seven random people"
thesis: "Figs. 6.2-6.5's random worlds with 3.3.1's danger zones (a reconstruction for the safety audit)"
flight:
  budget_s: 150
random_obstacles:
  - {count: 6, footprint_m: [4, 4], height_m: 13}   # the UAV can fly over these
  - {count: 4, footprint_m: [4, 4], height_m: 26}   # and not over these
random_danger_zones: {count: 2, radius_m: 2.0, max_radius_m: 4.0}   # as tall as the world (26 m)
random_start: {clearance_m: 0.5}
random_targets: {count: 7, size_m: [1.5, 2.25], max_size_m: [1.5, 3.0]}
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
