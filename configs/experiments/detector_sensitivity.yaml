# Sensitivity, not tuning (issue 25): every choice of the object-level detector that the
# thesis does not fix, one at a time, against the verdicts of Figs. 6.9 and 6.11 at 25
# seeds. The default (docs/fidelity.md, "The detector") was argued from the thesis's
# evidence and the calibration experiment (fig3_13) before these verdicts were seen; this
# table shows what each choice does to them. Not a thesis figure.
kind: experiment
name: detector_sensitivity
description: "Figs. 6.9 and 6.11 under each detector choice the thesis leaves open"
scenarios:
  - {name: people_one_side, label: default}
  - {name: people_one_side, label: false_boxes_0, overrides: {sensor: {objects: {false_boxes_per_image: 0.0}}}}
  - {name: people_one_side, label: false_boxes_0.5, overrides: {sensor: {objects: {false_boxes_per_image: 0.5}}}}
  - {name: people_one_side, label: recall_equal_f1, overrides: {sensor: {objects: {recall_from_f1: equal}}}}
  - {name: people_one_side, label: f1_peak_0.8, overrides: {sensor: {objects: {f1_peak: 0.8}}}}
  - {name: people_one_side, label: localisation_0, overrides: {sensor: {objects: {localisation_std_m: 0.0}}}}
  - {name: people_one_side, label: hard_cut, overrides: {sensor: {objects: {saturation_ramp_m: 0.0}}}}
  - {name: people_one_side, label: weight_18m, overrides: {objective: {height_weight: {center_m: 18, width_m: 7}}}}
  - {name: people_one_side, label: per_cell, overrides: {sensor: {type: per_cell}}}
agents:
  - ipp
  - coverage                                                   # coverage_10m
  - {config: coverage, name: coverage_15m, params: {altitude_m: 15}}
  - coverage_20m
  - random
trials: 25
budget_s: 150
metrics: [rse, targets_found]
claims:
  # Fig. 6.9
  - {better: coverage_10m, than: [coverage_15m, coverage_20m], metric: rse, at: final,
     text: "as altitude increases, the performance of the coverage planner decreases"}
  - {better: coverage_15m, than: coverage_20m, metric: rse, at: final}
  # Fig. 6.11
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: auc,
     text: "the adaptive IPP planner quickly reduces the RSE of the map compared to other planners"}
  - {better: ipp, than: [coverage_10m, random], metric: rse, at: final}
quick: {trials: 2}
