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
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # as people_one_side
targets:   # as people_one_side
  - {center_m: [6.75, 9.75], size_m: [1.5, 1.5]}
  - {center_m: [11.25, 12.0], size_m: [1.5, 1.5]}
  - {center_m: [9.0, 4.5], size_m: [1.5, 1.5]}
  - {center_m: [12.75, 0.0], size_m: [1.5, 1.5]}
  - {center_m: [7.5, -4.5], size_m: [1.5, 1.5]}
  - {center_m: [11.25, -9.0], size_m: [1.5, 1.5]}
  - {center_m: [6.0, -12.0], size_m: [1.5, 1.5]}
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
  height_weight: {center_m: 18, width_m: 7}
