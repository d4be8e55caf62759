# Fig. 3.1: the Gazebo world of chapter 3. Sections not given take the chapter-6 defaults
# (30 m x 30 m field, 0.75 m cells, heights 2-26 m, start (-10, 0, 13), 5 m/s, 3 m/s^2).
kind: scenario
name: one_building
description: "Fig. 3.1: a 30 m x 30 m world with one 10 m x 4 m x 26 m building at the centre, 2 people"
thesis: "Fig. 3.1, 3.2, 3.3"
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # guess: long side along x
targets:   # guess: the figure is lost; centres on cell corners so each covers 2 x 2 cells
  - {center_m: [6.75, 8.25], size_m: [1.5, 1.5]}
  - {center_m: [-8.25, -9.0], size_m: [1.5, 1.5]}
flight:
  budget_s: 150   # guess: chapter 3 flies no budget; the chapter-6 default
objective:
  type: variance
