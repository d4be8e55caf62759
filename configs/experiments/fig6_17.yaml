# Fig. 6.17: the colour sensor of Section 6.5.4 on the green-blob field of Fig. 6.16, seen
# by the rendering camera (green_blobs_camera: pybullet scene, OpenCV fraction of green
# pixels per cell, pixel consensus 4.1), GP map, noise model 3.9 with A = 0.05, B = 0.2,
# variance reduction as the objective and the variance (trace) as the metric. "100 flight
# trials each were performed with the IPP planner, coverage planner and random sampling";
# the coverage altitude is not given: 10 m, its best in Fig. 6.9. Needs the sim extra.
kind: experiment
name: fig6_17
description: "IPP (CMA-ES, variance reduction) vs coverage at 10 m vs random sampling, camera colour sensor on green blobs"
thesis: "Fig. 6.17"
scenarios: [green_blobs_camera]
agents: [ipp, coverage, random]
trials: 100
budget_s: 150
metrics: [trace, rse]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: trace, at: auc,
     text: "the IPP planner reduces the variance of the field faster than both other planners"}
  - {better: ipp, than: [coverage_10m, random], metric: trace, at: final}
quick: {trials: 4}
