# Figs. 6.16-6.17 with a camera that sees: the green_blobs field rendered in pybullet (green
# on white) and read by an OpenCV colour sensor: the reading of a cell is the fraction of its
# pixels that are green (HSV threshold), fused by the GP with the noise model 3.9,
# A = 0.05, B = 0.2. A cell is read only when at least pixel_consensus of its pixels land on
# visible ground (4.1). Needs the sim extra (pybullet, opencv-python-headless).
kind: scenario
name: green_blobs_camera
description: "Fig. 6.16 rendered: green blobs on white, an OpenCV colour sensor on a pybullet camera"
thesis: "Fig. 6.16, 6.17"
# Same field, targets and budget as green_blobs (no obstacles, as there).
flight:
  budget_s: 150   # guess: the figure's time axis is lost
random_targets: {count: 12, size_m: [0.75, 0.75], max_size_m: [4.5, 4.5]}   # guess: count and size range
sensor:
  type: camera
  measurement: gaussian
  noise: {a: 0.05, b: 0.2}
  pixel_consensus: 16   # guess: a quarter of a cell's pixels at 26 m (8 x 8 px per cell there)
  camera:
    resolution_px: [240, 320]   # guess: QVGA, its long side along the 60 deg angle (y)
    detector: {type: green}
map:
  type: gp
  prior_mean: 0.1   # guess: the chapter-6 prior
objective:
  type: variance
