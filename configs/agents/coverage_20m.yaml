# Coverage planner (thesis 6.5.2) at 20 m (Figs. 6.8b, 6.9): tracks 16.57 m apart; flies
# over 13 m obstacles.
# One pass, start = end = (-10, 0, h) (thesis.txt l. 1753-1755; l. 1768-1769: "Multiple
# measurements at same location ... which a coverage planner lacks"; the released code:
# coverage_goals.yaml goal_pose = start_pose, tmplanner.cpp createNewPlan never repeats the
# path). After the pass it flies back to (-10, 0, 20) and lands (land: true): the episode ends.
# passes: null restores the previous back-and-forth until the budget ends.
kind: agent
name: coverage_20m
type: coverage
params: {altitude_m: 20, passes: 1, return_to_start: true}
