# Fig. 5.10: the benchmark world of chapters 5 and 6 (Figs. 6.1, 6.6, 6.7-6.11, 6.13-6.14).
# The default scenario. GP map, adaptive UCB acquisition objective, 150 s (Fig. 6.11).
kind: scenario
name: people_one_side
description: "Fig. 5.10: seven people on one side of the field, a central building"
thesis: "Fig. 5.10, 6.10, 6.11"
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
map:
  type: gp
objective:
  type: acquisition
  acquisition: ucb
  kappa: 1.0
  sigma2_cutoff: 0.02
  height_weight: {center_m: 18, width_m: 7}   # the released code's values (Fig. 5.9 uses 10 m, 7 m)
