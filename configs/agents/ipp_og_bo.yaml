# BO on the occupancy grid (Fig. 6.15): the same greedy start as ipp_og (its released-code
# lattice, 1 m between planes) and "the hyperparameters of both optimizers ... kept the
# same as in the previous simulations" (thesis.txt l. 1891): 15 evaluations, 5 of them
# initial samples, as ipp_bo.
kind: agent
name: ipp_og_bo
type: ipp
params:
  optimizer: bo
  max_evals: 15
  bo_init_points: 5
  layer_spacing_m: 1.0
  n_rand: 16
