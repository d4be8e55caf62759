# Fig. 5.2: GP map, uncertainty reduction, CMA-ES, a 130 s flight from (-10, 0, 13).
kind: scenario
name: two_buildings
description: "Fig. 5.2: two 26 m buildings with a gap between them, a few people (one in the gap)"
thesis: "Fig. 5.2, 5.3"
flight:
  budget_s: 130
obstacles:   # guess: sizes and positions; the text gives only "two buildings" with a gap, 26 m tall
  - {type: box, center_m: [0, 6, 13], size_m: [8, 6, 26]}
  - {type: box, center_m: [0, -6, 13], size_m: [8, 6, 26]}
targets:     # guess: positions and count ("victims in between them", so one in the gap)
  - {center_m: [0.0, 0.0], size_m: [1.5, 1.5]}
  - {center_m: [9.75, 9.75], size_m: [1.5, 1.5]}
  - {center_m: [-9.0, -11.25], size_m: [1.5, 1.5]}
  - {center_m: [10.5, -6.0], size_m: [1.5, 1.5]}
map:
  type: gp
objective:
  type: variance
