# Issue 26, point 5: PPO with stable-baselines3's default hyperparameters (MultiInputPolicy,
# one env, every other argument SB3's default), 200k steps on ipp_gym/SearchSafeProcedural-v0
# (the search reward; episodes seeded from 100000, training seeds), acting on the env's own
# action. Made by:
#   python -m ipp_gym.experiments.yardstick --train ppo --ids ipp_gym/SearchSafeProcedural-v0 \
#       --steps 200000 --out out/ppo_search
# and copied to models/ppo_search_procedural.zip (its record: models/ppo_search_procedural.json,
# models/README.md).
kind: agent
name: ppo_search
type: ppo
description: "PPO, SB3 defaults, 200k steps on SearchSafeProcedural-v0 (search reward)"
params:
  checkpoint: models/ppo_search_procedural.zip
  deterministic: true
