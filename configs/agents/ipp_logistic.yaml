# Fig. 6.1: the same planner with the logistic collision penalty (3.8) instead of the hard one (3.7).
kind: agent
name: ipp_logistic
type: ipp
params:
  optimizer: cmaes
  objective: {type: variance, penalty: logistic}
