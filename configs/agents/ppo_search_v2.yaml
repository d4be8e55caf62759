# Issue 29, point 3: the million-step run. PPO with stable-baselines3's default
# hyperparameters (MultiInputPolicy; every other argument SB3's default) in 2 SubprocVecEnv
# workers, 1,003,520 steps (245 rollouts of 2 x 2,048) on ipp_gym/SearchSafeProcedural-v2
# (the search reward on the learning map; a contact ends the episode; x, y of an action a
# move from the UAV; episodes on training seeds from 100000), in two sittings resumed from a
# checkpoint (ipp_gym.agents.long_run). Made by:
#   python -m ipp_gym.experiments.yardstick --train ppo --ids ipp_gym/SearchSafeProcedural-v2 \
#       --steps 1000000 --envs 2 --out out/ppo_v2_1m --segment-s 6300     # then --resume
# and shipped as models/ppo_search_procedural_v2_1m.zip by scripts/ppo_search_record.py (its
# record: models/ppo_search_procedural_v2_1m.json; its curve: models/training/
# ppo_search_procedural_v2_1m/curve.csv, models/README.md).
kind: agent
name: ppo_search_v2
type: ppo
description: "PPO, SB3 defaults, 1M steps on SearchSafeProcedural-v2 (search reward, learning map)"
params:
  checkpoint: models/ppo_search_procedural_v2_1m.zip
  deterministic: true
