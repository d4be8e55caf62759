# Fig. 3.13: the detector's F1 score against height, the thesis's calibration protocol
# (l. 812-818) re-run on the simulated detector: 100 flights in the Fig. 3.1 world, a
# mannequin below the UAV, which takes off at 2 m directly above it and climbs to 26 m,
# capturing images; each image scored on the field's cells as the released code scores it
# (ipp_gym.experiments.calibration). The chapter-3 fit (l. 868: h_opt 10 m, sigma_1 10 m,
# h_sat 20 m) is overlaid. Two detectors: the scenario's default and, for comparison, the
# per-cell model (every cell drawn on its own, the chapter-6 runs' detector before the
# object-level one).
kind: calibration
name: fig3_13
description: "F1 of the simulated detector against height, the default detector vs the per-cell model"
thesis: "Fig. 3.13"
scenarios:
  - one_building
  - {name: one_building, label: per_cell, overrides: {sensor: {type: per_cell}}}
flights: 100
seed: 0
h_start_m: 2
h_end_m: 26
step_m: 0.5
# 2 x 3 cells of 0.75 m (the released code's 0.75 m x 2 m person strip as its cells mark it),
# on the cell lattice, clear of the 10 m x 4 m building at the centre
mannequin: {center_m: [8.25, 8.625], size_m: [1.5, 2.25]}
claims:
  peak_range_m: [8, 12]   # around the fit's h_opt of 10 m
quick: {flights: 10, step_m: 1.0}
