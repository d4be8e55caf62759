# Coverage planner (thesis 6.5.2) at its best altitude, 10 m (Fig. 6.9): a lawnmower with
# the track spacing of the footprint (2 h tan(22.5 deg) = 8.28 m for FoV 45 x 60 deg),
# routed around the obstacles it cannot fly over. The planner of Fig. 6.11.
# One pass, start = end = (-10, 0, h) (thesis.txt l. 1753-1755: "The start and end
# locations of the UAV are set to be (-10m,0m,h)"; l. 1768-1769: no repeated looks; the
# released code: coverage_goals.yaml goal_pose = start_pose, tmplanner.cpp createNewPlan
# never repeats the path). After the pass it flies back to (-10, 0, 10) and lands: the episode
# ends there (land: true, a reconstruction). passes: null restores the previous back-and-forth.
kind: agent
name: coverage_10m
type: coverage
params: {altitude_m: 10, passes: 1, return_to_start: true}
