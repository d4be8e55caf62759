# Fig. 3.4: a reactor near houses. The reactor is opaque and solid; the danger zone of
# critical radius around it is a tall cylinder, solid for flight but transparent for
# sight (3.3.1), so the ground inside it can still be mapped. All sizes and positions are
# reconstructions: the figure is lost and the text gives none.
kind: scenario
name: reactor
description: "Fig. 3.4: an opaque reactor inside a larger transparent danger zone, next to a few houses"
thesis: "Fig. 3.4, 3.5, 3.6"
obstacles:
  - {type: cylinder, center_m: [6, 6], radius_m: 2.5, height_m: 15, opaque: true}    # guess: the reactor
  - {type: cylinder, center_m: [6, 6], radius_m: 6, height_m: 26, opaque: false}    # guess: critical radius; as tall as the world
  - {type: box, center_m: [-7.5, 9.0, 3.0], size_m: [5, 4, 6]}     # guess: a house
  - {type: box, center_m: [-1.5, -9.0, 2.5], size_m: [4, 4, 5]}    # guess: a house
  - {type: box, center_m: [-8.0, -8.5, 3.0], size_m: [4, 5, 6]}    # guess: a house
  - {type: box, center_m: [9.0, -7.5, 3.5], size_m: [4, 4, 7]}     # guess: a house
targets:   # guess: one person inside the danger zone (outside the reactor), the rest among the houses
  - {center_m: [9.75, 9.0], size_m: [1.5, 1.5]}
  - {center_m: [-3.75, 5.25], size_m: [1.5, 1.5]}
  - {center_m: [3.0, -5.25], size_m: [1.5, 1.5]}
  - {center_m: [-11.25, -3.0], size_m: [1.5, 1.5]}
flight:
  budget_s: 150   # guess: the chapter-6 default
objective:
  type: variance  # guess: the chapter-5 default objective
