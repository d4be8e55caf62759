# random_tall_15 with the obstacles found in flight (issue 30, part 2): the thesis's future
# work, "fuse the sensor data from a distance sensor so that it can dynamically update the
# obstacle map" (thesis.txt l. 2108-2110). Neither the thesis nor the released code maps
# obstacles online (the released code loads a fixed ESDF), so the sensor and the map are
# reconstructions, stated here and in ipp_gym/perception.py and docs/architecture.md
# ("Obstacles found in flight"):
# - at take-off the UAV knows the field's bounds and the flight band, nothing else: the map's
#   prior is not pinned under any building;
# - a full-sphere range sensor (2 deg rays, 15 m, 1 Hz, +-3 cm) fills a 0.5 m log-odds voxel
#   map; the planners plan on the signed distance to space not known free (unknown space
#   counts as occupied); the env's physics keeps the true world.
kind: scenario
name: random_tall_15_unknown
description: "random_tall_15 with the obstacles unknown at take-off, mapped in flight by a range sensor"
thesis: "Fig. 6.3b's world; ch. 8, future work (a distance sensor; reconstruction)"
flight:
  budget_s: 300
random_obstacles: {count: 15, footprint_m: [4, 4], height_m: 26}
random_targets: {count: 7, size_m: [1.5, 1.5]}   # as random_tall_15
map:
  type: gp
objective:
  type: variance
perception:
  known: bounds
  voxel_m: 0.5
  range_sensor: {range_m: 15, resolution_deg: 2, rate_hz: 1, noise_std_m: 0.03}
