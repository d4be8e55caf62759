# Issue 26, point 5, first try: PPO with stable-baselines3's default hyperparameters
# (MultiInputPolicy, one env, every other argument SB3's default), 200k steps on
# ipp_gym/SearchSafeProcedural-v0 (contacts cut the leg, absolute waypoints). It did not learn
# to search (its x mean left the action box: models/README.md); kept, with its record
# models/ppo_search_procedural.json, as the evidence for SearchSafeProcedural-v1. Made by:
#   python -m ipp_gym.experiments.yardstick --train ppo --ids ipp_gym/SearchSafeProcedural-v0 \
#       --steps 200000 --out out/ppo_search
kind: agent
name: ppo_search_v0
type: ppo
description: "PPO, SB3 defaults, 200k steps on SearchSafeProcedural-v0 (search reward; did not learn to search)"
params:
  checkpoint: models/ppo_search_procedural.zip
  deterministic: true
