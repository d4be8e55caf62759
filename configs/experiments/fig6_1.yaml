# Fig. 6.1: the hard collision penalty (3.7) against the logistic one (3.8), variance
# reduction as the objective, "100 flight trials and lasting 250s" on the Fig. 5.10 world
# (thesis.txt l. 1596-1615). Metric: the GP's uncertainty (trace of the covariance),
# "plotted against run time": time_axis run (the UAV hovers while it plans, its camera on,
# as the released code logs and budgets its runs), so the thesis's computational argument
# can show. Penalties summed over 4 Hz samples, 25 each, as the released code does
# (objective.penalty_aggregate: released, the default). The thesis: "CMAES is capable of
# solving the IPP problem computationally faster by using a hard constraint"; "Both penalty
# functions successfully planned collision free paths"; "the uncertainty for hard
# constraint drops faster"; "the average standard deviation of the 100 variance vs run-time
# plots for hard constraint is 18.864, compared to 24.473 for logistic".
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
time_axis: run
metrics: [trace, rse, plan_s]
claims:
  - {better: ipp_hard, than: ipp_logistic, metric: plan_s, at: mean,
     text: "the CMAES is capable of solving the IPP problem computationally faster by using a hard constraint"}
  - {equals: ipp_hard, value: 0, metric: collisions,
     text: "Both penalty functions successfully planned collision free paths"}
  - {equals: ipp_logistic, value: 0, metric: collisions,
     text: "Both penalty functions successfully planned collision free paths"}
  - {better: ipp_hard, than: ipp_logistic, metric: trace, at: auc,
     text: "the uncertainty for hard constraint drops faster than that of the logistic constraint"}
  - {lower_band_std: ipp_hard, than: ipp_logistic, metric: trace,
     text: "the average standard deviation of the 100 variance vs run-time plots for hard constraint is 18.864, compared to 24.473 for logistic constraint"}
quick: {trials: 4, budget_s: 100}
