# The non-adaptive planner of Fig. 6.10 / 6.13: variance reduction (5.2) as the objective.
kind: agent
name: ipp_variance
type: ipp
params:
  optimizer: cmaes
  objective: {type: variance}
