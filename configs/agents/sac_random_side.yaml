# Issue 13, point 6: SAC beside configs/agents/ppo_random_side.yaml (see there: the same
# env, network, action and seeds). The RSE drop is scaled by 10 (so that the learned
# entropy coefficient meets rewards of order 0.1-1), 10 off per contact; one gradient step
# per vector step (2 env steps), ~6x the gradient steps of the PPO config per env step.
#
# Train:    ipp-gym train configs/agents/sac_random_side.yaml   (writes out/train/sac_random_side/)
# Ship:     cp out/train/sac_random_side/best_model.zip models/sac_people_random_side.zip
kind: agent
name: sac_random_side
type: sac
description: "SAC trained on people redrawn per seed (people_random_side)"
params:
  checkpoint: models/sac_people_random_side.zip
  deterministic: true
  train:
    env_id: ipp_gym/SearchSafeRandomPeople-v0
    action: waypoint
    min_leg_m: 4.0
    reward: {kind: rse, scale: 10.0, collision_penalty: 10.0, budget_end: terminal}
    n_envs: 2
    vec_env: subproc
    total_timesteps: 16384
    seed: 0
    train_seed_start: 100000
    eval_seeds: [1000, 1001, 1002, 1003, 1004]
    eval_freq: 4096
    checkpoint_freq: 4096
    learning_rate: 0.0003
    gamma: 0.99
    batch_size: 128
    buffer_size: 20000
    learning_starts: 1000
    train_freq: 1
    gradient_steps: 1
    ent_coef: auto
    policy:
      cnn_channels: [16, 32, 32]
      cnn_features: 128
      vector_features: 32
      net_arch: [128, 128]
