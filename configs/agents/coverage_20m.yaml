# Coverage planner (thesis 6.5.2) at 20 m (Figs. 6.8b, 6.9): tracks 16.57 m apart; flies
# over 13 m obstacles.
kind: agent
name: coverage_20m
type: coverage
params: {altitude_m: 20}
