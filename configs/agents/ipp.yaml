# The thesis planner: greedy layered search, then CMA-ES on objective 5.1 with the
# scenario's objective (the adaptive UCB acquisition view on people_one_side).
# Step size 4 m, 10 offspring, 15 evaluations: the released code's libcmaes settings.
kind: agent
name: ipp
type: ipp
params:
  optimizer: cmaes
  sigma0_m: 4.0
  popsize: 10
  max_evals: 15
  layer_spacing_m: 6.0
  n_rand: 16
