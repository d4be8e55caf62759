# Greedy next-best-view: the layered search alone (Alg. 5, 6).
kind: agent
name: greedy
type: greedy
params: {}
