# Figs. 6.16-6.17: a colour sensor measuring the amount of green; green blobs on a white
# field, Gaussian noise model 3.9 with A = 0.05, B = 0.2, variance objective and metric.
kind: scenario
name: green_blobs
description: "Fig. 6.16: green blobs of various sizes on a white field, a continuous colour sensor"
thesis: "Fig. 6.16, 6.17"
# No obstacles, as specified for this scenario. Note: the thesis says "the obstacles and the
# environment boundaries are the same as that of previous sections" (algae "surrounding a
# building"); add the people_one_side building here to follow the text instead.
flight:
  budget_s: 150   # guess: the figure's time axis is lost
random_targets: {count: 12, size_m: [0.75, 0.75], max_size_m: [4.5, 4.5]}   # guess: count and size range
sensor:
  measurement: gaussian
  noise: {a: 0.05, b: 0.2}
map:
  type: gp
  prior_mean: 0.1   # guess: the chapter-6 prior
objective:
  type: variance
