# The thesis planner with the released code's height weighting N(h; 18 m, 7 m)
# (tmplanner_continuous/src/grid_map.cpp, GridMap::predictMapUpdate) in place of eq. 5.8's
# definition (centre h_opt = 10 m of Fig. 3.13, the scenarios' default). Everything else
# as agent ipp (the released code's libcmaes settings).
kind: agent
name: ipp_released_weight
type: ipp
params:
  optimizer: cmaes
  sigma0_m: 4.0
  popsize: 10
  max_evals: 15
  layer_spacing_m: 6.0
  n_rand: 16
  objective:
    height_weight: {center_m: 18, width_m: 7}
