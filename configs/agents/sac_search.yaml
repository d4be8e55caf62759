# Issue 26, point 6: SAC with stable-baselines3's default hyperparameters (MultiInputPolicy,
# one env, every other argument SB3's default) on ipp_gym/SearchSafeProcedural-v1, for the
# steps this 2-core CPU machine allowed in the session (SB3's SAC takes one gradient step of
# 256 samples through two CNNs per env step: ~5-9 steps/s here beside other work, so 200k would take 6-11 h); the
# record models/sac_search_procedural_v1.json states the steps. Made by:
#   python -m ipp_gym.experiments.yardstick --train sac --ids ipp_gym/SearchSafeProcedural-v1 \
#       --steps 10000 --out out/sac_search_v1
kind: agent
name: sac_search
type: sac
description: "SAC, SB3 defaults, 10k steps on SearchSafeProcedural-v1 (search reward)"
params:
  checkpoint: models/sac_search_procedural_v1.zip
  deterministic: true
