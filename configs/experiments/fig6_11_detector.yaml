# Fig. 6.11 under three simulated detectors (docs/fidelity.md, "The detector"): the
# object-level detector (people_one_side, the default since issue 25), the per-cell model
# drawn from the chapter-3 fit that was the default before it (per_cell), and a per-cell
# detector exactly as good as the map's chapter-6 model assumes (per_cell_ch6:
# sensor.detection_model null). Not a thesis figure: it measures how much of Fig. 6.11's
# verdict rests on the detector model. Nothing is tuned: every detector is argued from the
# thesis's own models.
kind: experiment
name: fig6_11_detector
description: "IPP vs coverage at 10 m vs random sampling under the object-level, the per-cell ch. 3 and the ch. 6 detector"
scenarios:
  - people_one_side
  - {name: people_one_side, label: per_cell, overrides: {sensor: {type: per_cell}}}
  - {name: people_one_side, label: per_cell_ch6, overrides: {sensor: {type: per_cell, detection_model: null}}}
agents: [ipp, coverage, random]
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: final,
     text: "the adaptive IPP planner quickly reduces the RSE of the map compared to other planners"}
quick: {trials: 4}
