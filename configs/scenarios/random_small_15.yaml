# Figs. 6.2, 6.4: 15 random 4 m x 4 m obstacles, 13 m tall (the UAV can fly over them);
# new positions every episode (seeded). GP map, variance objective and metric, 300 s.
kind: scenario
name: random_small_15
description: "15 random 4 m x 4 m obstacles 13 m tall, 7 random people"
thesis: "Fig. 6.2b, 6.4"
flight:
  budget_s: 300
random_obstacles: {count: 15, footprint_m: [4, 4], height_m: 13}
random_targets: {count: 7, size_m: [1.5, 1.5]}   # guess: 7 people as in Figs. 5.5 and 5.10; the text does not say
map:
  type: gp
objective:
  type: variance
