# procedural_search (the learnable ids' task: six low and four tall buildings and seven
# people drawn per seed) with the obstacles found in flight (issue 30, part 2; see
# random_tall_15_unknown and ipp_gym/perception.py): the UAV knows the field's bounds at
# take-off, a range sensor maps the buildings into a 0.5 m log-odds voxel map, and the policy
# sees the known map at its height in the observation's third channel (0 free, 128 unknown,
# 255 occupied) where the known world's obstacle mask would be.
kind: scenario
name: procedural_search_unknown
description: "procedural_search with the buildings unknown at take-off, mapped in flight by a range sensor"
thesis: "Figs. 6.2-6.5's random worlds; ch. 8, future work (a distance sensor; reconstruction)"
flight:
  budget_s: 150
random_obstacles:
  - {count: 6, footprint_m: [4, 4], height_m: 13}
  - {count: 4, footprint_m: [4, 4], height_m: 26}
random_targets: {count: 7, size_m: [1.5, 2.25], max_size_m: [1.5, 3.0]}
sensor:
  measurement: detections
  type: objects
  noise: {a: 1, b: 0.05}
  miss_reading: 0.0470588235
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}
perception:
  known: bounds
  voxel_m: 0.5
  range_sensor: {range_m: 15, resolution_deg: 2, rate_hz: 1, noise_std_m: 0.03}
