# Fig. 5.5: 7 scattered people; the obstacle is as tall as the world, so the UAV can only
# fly around it. GP map, variance reduction (Fig. 5.4), 130 s.
kind: scenario
name: scattered_people
description: "Fig. 5.5: seven scattered people around a central building as tall as the world"
thesis: "Fig. 5.4, 5.5, 5.6, 5.7"
flight:
  budget_s: 130
obstacles:
  - {type: box, center_m: [0, 0, 13], size_m: [10, 4, 26]}   # guess: the Fig. 3.1 building; 26 m is the world height
targets:   # guess: positions (the figure is lost); 7 people, 2 x 2 cells each
  - {center_m: [-11.25, 10.5], size_m: [1.5, 1.5]}
  - {center_m: [-6.0, -9.75], size_m: [1.5, 1.5]}
  - {center_m: [3.0, 8.25], size_m: [1.5, 1.5]}
  - {center_m: [9.75, 11.25], size_m: [1.5, 1.5]}
  - {center_m: [11.25, -3.0], size_m: [1.5, 1.5]}
  - {center_m: [6.0, -11.25], size_m: [1.5, 1.5]}
  - {center_m: [-12.0, -4.5], size_m: [1.5, 1.5]}
map:
  type: gp
objective:
  type: variance
