# Issue 28: the reference planner (ipp_gym.agents.lookahead; its module docstring states the
# design and its expected effect). Not from the thesis: a receding-horizon beam search over
# looks, valued by the detector's look quality, with a confirmation weight. Its parameters
# are the design's stated choices (choices 6, 7 and 9: the height ladder, the found weight and
# its confirm height, each fixed by a rule written before its development flights:
# agents/lookahead.py, docs/rules; choice 8, person_chance: called, choice 10, the two
# together, and choice 11, routes: true, did not meet theirs).
kind: agent
name: lookahead
type: lookahead
params: {depth: 3, beam: 4, confirm_weight: 4.0, max_leg_periods: 2.0, footprints: rectangle, height_step_m: 1.0,
         found_weight: 4.0, person_chance: mean, found_heights: confirm, routes: false}
