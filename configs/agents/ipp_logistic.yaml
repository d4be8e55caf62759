# Fig. 6.1: the same planner with the logistic collision penalty (3.8) instead of the hard one (3.7).
# The objective's default penalty_aggregate "released" sums the per-sample penalty over the plan's
# samples at 4 Hz (penalty_rate_hz), 25 each (penalty_sample_weight), as tmPlanner::optimizeControlPoses
# and tmPlanner::obstacleCost do in tmplanner_continuous/src/tmplanner.cpp (there the logistic's linear
# part applies inside the obstacle only, dist <= 0); penalty_aggregate "worst" takes the worst sample's
# 3.8 value with k2 = penalty_weight (1e4) instead.
kind: agent
name: ipp_logistic
type: ipp
params:
  optimizer: cmaes
  objective: {type: variance, penalty: logistic}
