# The Fig. 5.10 world seen by a camera: people_one_side rendered in pybullet (people as
# orange-clad markers with dark heads on grass, the central building as a box) and read by an
# OpenCV detector (marker-colour HSV threshold + morphological opening): a cell reads 1 when
# at least min_fraction of its pixels show a marker. The GP fuses the binary readings with
# the noise model 3.9 as it fused YOLO's. Needs the sim extra (pybullet, opencv-python-headless).
kind: scenario
name: people_one_side_camera
description: "Fig. 5.10 rendered: people markers on grass, an OpenCV detector on a pybullet camera"
thesis: "Fig. 5.10, 4.1"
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
sensor:
  type: camera
  measurement: detections
  pixel_consensus: 16   # guess, as green_blobs_camera
  camera:
    resolution_px: [240, 320]
    detector: {type: people, min_fraction: 0.3}
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 10, width_m: 7}   # eq. 5.8: h_opt of Fig. 3.13 (10 m, l. 868) and the width of Fig. 5.9 and the released code (7 m); the released N(18, 7) is agent ipp_released_weight
