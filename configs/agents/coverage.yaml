# Coverage planner (thesis 6.5.2) at its best altitude, 10 m (Fig. 6.9): a lawnmower with
# the track spacing of the footprint (2 h tan(22.5 deg) = 8.28 m for FoV 45 x 60 deg),
# routed around the obstacles it cannot fly over. The planner of Fig. 6.11.
kind: agent
name: coverage_10m
type: coverage
params: {altitude_m: 10}
