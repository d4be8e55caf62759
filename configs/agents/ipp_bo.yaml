# The Bayesian-optimisation variant (6.5.3): the same greedy start and objective, the
# waypoints optimised by BO (bayesian-optimization: a GP surrogate with UCB) with the same
# number of evaluations as CMA-ES. With the acquisition objective this is "BO-BO".
kind: agent
name: ipp_bo
type: ipp
params:
  optimizer: bo
  max_evals: 15
  bo_init_points: 5
