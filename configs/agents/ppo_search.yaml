# Issue 26, point 5: PPO with stable-baselines3's default hyperparameters (MultiInputPolicy,
# one env, every other argument SB3's default), 200k steps on ipp_gym/SearchSafeProcedural-v1
# (the search reward; a contact ends the episode; x, y of an action a move from the UAV;
# episodes seeded from 100000, training seeds), acting on the env's own action (the
# checkpoint records its relative frame: flown in an absolute-frame env, the agent converts).
# Made by:
#   python -m ipp_gym.experiments.yardstick --train ppo --ids ipp_gym/SearchSafeProcedural-v1 \
#       --steps 200000 --out out/ppo_search_v1
# and shipped as models/ppo_search_procedural_v1.zip by scripts/ppo_search_record.py (its
# record: models/ppo_search_procedural_v1.json, models/README.md).
kind: agent
name: ppo_search
type: ppo
description: "PPO, SB3 defaults, 200k steps on SearchSafeProcedural-v1 (search reward)"
params:
  checkpoint: models/ppo_search_procedural_v1.zip
  deterministic: true
