# The first reconstruction of Fig. 5.10 (ipp-gym 0.1, before issue 12): the people guessed
# on the x > 0 half, the simulated detector drawn from chapter 6's inverse model (the map's
# own: a matched sensor), binary readings, the collision penalty of the worst sample x 1e4.
# Kept as a named variant because the shipped policies (models/) were trained on it and
# tests/data/digests.json's wave-1 numbers were taken on it; people_one_side is the
# thesis world as its released code has it.
kind: scenario
name: people_one_side_v1
description: "Fig. 5.10 as first reconstructed (guessed people, matched ch. 6 detector): the shipped policies' world"
thesis: "Fig. 5.10 (reconstruction)"
flight:
  budget_s: 150
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # guess: the Fig. 3.1 building ("an obstacle at the centre")
targets:   # guess: positions (the figure is lost); all 7 in the x > 0 half, 2 x 2 cells each
  - {center_m: [6.75, 9.75], size_m: [1.5, 1.5]}
  - {center_m: [11.25, 12.0], size_m: [1.5, 1.5]}
  - {center_m: [9.0, 4.5], size_m: [1.5, 1.5]}
  - {center_m: [12.75, 0.0], size_m: [1.5, 1.5]}
  - {center_m: [7.5, -4.5], size_m: [1.5, 1.5]}
  - {center_m: [11.25, -9.0], size_m: [1.5, 1.5]}
  - {center_m: [6.0, -12.0], size_m: [1.5, 1.5]}
sensor:
  type: per_cell           # the per-cell detector this world was first flown with (kept: the shipped policies' world)
  detection_model: null    # the detections drawn from the classifier (ch. 6) itself
  miss_reading: 0.0        # binary readings
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 18, width_m: 7}   # the released code's values (Fig. 5.9 uses 10 m, 7 m)
  penalty_aggregate: worst                    # the worst sample's penalty x penalty_weight (1e4)
