# The thesis planner as its released code ran it on an occupancy grid (Figs. 6.12, 6.15):
# the discrete planner's settings in tmplanner_discrete/parameters/tmplanner.yaml:
# cmaes_step_size 4.5, cmaes_offsprings 15, cmaes_maximum_fevals 15,
# lattice_height_increment 1 (m between the greedy search's planes), lattice_min_height_points 16.
# The objective is the scenario's (entropy reduction on people_one_side_og).
kind: agent
name: ipp_og
type: ipp
params:
  optimizer: cmaes
  sigma0_m: 4.5
  popsize: 15
  max_evals: 15
  layer_spacing_m: 1.0
  n_rand: 16
