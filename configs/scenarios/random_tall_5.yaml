# Figs. 6.3, 6.5: 5 random 4 m x 4 m obstacles, 26 m tall, as the world (the UAV must fly
# between them); new positions every episode (seeded). GP map, variance objective and
# metric, 300 s.
kind: scenario
name: random_tall_5
description: "5 random 4 m x 4 m obstacles 26 m tall, 7 random people"
thesis: "Fig. 6.3a, 6.5"
flight:
  budget_s: 300
random_obstacles: {count: 5, footprint_m: [4, 4], height_m: 26}
random_targets: {count: 7, size_m: [1.5, 1.5]}   # guess: 7 people as in Figs. 5.5 and 5.10; the text does not say
map:
  type: gp
objective:
  type: variance
