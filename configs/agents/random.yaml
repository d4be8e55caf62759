# Random sampling (thesis 6.5.1, Alg. 7): fly straight to a uniformly drawn point of the
# flyable volume that the UAV can reach without contact.
kind: agent
name: random
type: random
params: {min_leg_m: 2.0, max_draws: 2048}
