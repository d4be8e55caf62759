# Fig. 6.11 under two simulated detectors (docs/fidelity.md, "Why the verdicts moved"):
# the thesis world as its released code has it with the chapter-3 YOLO fit as the detector
# (people_one_side, the default), and the same world with a detector exactly as good as the
# map's chapter-6 model assumes (sensor.detection_model: null). Not a thesis figure: it
# measures how much of Fig. 6.11's verdict rests on the detector model. Nothing is tuned:
# both detectors are the thesis's own models.
kind: experiment
name: fig6_11_detector
description: "IPP vs coverage at 10 m vs random sampling under the ch. 3 YOLO fit and under the ch. 6 model"
scenarios:
  - people_one_side
  - {name: people_one_side, label: ch6_detector, overrides: {sensor: {detection_model: null}}}
agents: [ipp, coverage, random]
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: final,
     text: "the adaptive IPP planner quickly reduces the RSE of the map compared to other planners"}
quick: {trials: 4}
