# Issue 13, point 6: the fair chapter-2 comparison. PPO with the recipe of
# configs/agents/ppo.yaml (the same network, one target point per decision flown straight,
# legs >= 4 m, the RSE drop as the reward) trained on the learnable id whose people are
# redrawn for every seed (ipp_gym/SearchSafeRandomPeople-v0: configs/scenarios/
# people_random_side.yaml; a contact cuts the leg and costs collision_penalty, the episode
# goes on), so the policy cannot learn where the people stand, only how to look for them.
# Training episodes use seeds >= 100000, model selection 1000-1004, the harness's test
# experiment (rl_random_side) seeds 0-19: three disjoint sets, so every test world is new.
#
# Train:    ipp-gym train configs/agents/ppo_random_side.yaml   (writes out/train/ppo_random_side/)
# Ship:     cp out/train/ppo_random_side/best_model.zip models/ppo_people_random_side.zip
# Evaluate: ipp-gym run rl_random_side
kind: agent
name: ppo_random_side
type: ppo
description: "PPO (ppo.yaml's recipe) trained on people redrawn per seed (people_random_side)"
params:
  checkpoint: models/ppo_people_random_side.zip
  deterministic: true
  train:
    env_id: ipp_gym/SearchSafeRandomPeople-v0
    action: waypoint
    min_leg_m: 4.0
    reward: {kind: rse, scale: 1.0, collision_penalty: 1.0, budget_end: terminal}
    n_envs: 2
    vec_env: subproc
    total_timesteps: 32768
    seed: 0
    train_seed_start: 100000
    eval_seeds: [1000, 1001, 1002, 1003, 1004]
    eval_freq: 4096
    checkpoint_freq: 4096
    learning_rate: 0.0003
    gamma: 0.99
    n_steps: 256
    batch_size: 64
    n_epochs: 10
    gae_lambda: 0.95
    ent_coef: 0.0
    policy:
      cnn_channels: [16, 32, 32]
      cnn_features: 128
      vector_features: 32
      net_arch: [128, 128]
      log_std_init: -1.0
