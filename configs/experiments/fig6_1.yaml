# Fig. 6.1: the hard collision penalty (3.7) against the logistic one (3.8), variance
# reduction as the objective, "100 flight trials and lasting 250s" on the Fig. 5.10 world.
# Metric: the GP's uncertainty (trace of the covariance). The thesis: "the uncertainty for
# hard constraint drops faster", and the average standard deviation is 18.864 (hard)
# against 24.473 (logistic).
kind: experiment
name: fig6_1
description: "IPP with the hard vs the logistic collision penalty, variance objective"
thesis: "Fig. 6.1"
scenarios: [people_one_side]
agents:
  - {config: ipp_variance, name: ipp_hard, params: {objective: {type: variance, penalty: hard}}}
  - ipp_logistic
trials: 100
budget_s: 250
metrics: [trace, rse]
claims:
  - {better: ipp_hard, than: ipp_logistic, metric: trace, at: auc,
     text: "the uncertainty for hard constraint drops faster than that of the logistic constraint"}
  - {lower_std: ipp_hard, than: ipp_logistic, metric: trace, at: auc,
     text: "the mean and standard deviation of the hard constraint penalty function are lower"}
quick: {trials: 4, budget_s: 100}
