# SAC with the network, action and reward of configs/agents/ppo.yaml (see there): one target
# point per decision (legs >= 4 m), the RSE drop per step as the reward (scaled by 10, so
# that the learned entropy coefficient meets rewards of order 0.1-1; 10 off on contact).
# Off-policy with a replay buffer: one gradient step per vector step (2 env steps), which
# is ~6x the gradient steps of the PPO config per env step, for the same env budget.
# `ipp-gym train sac` writes out/train/sac/; the checkpoint below is what that run leaves.
kind: agent
name: sac
type: sac
description: "SAC, belief CNN + pose/budget MLP, one waypoint per decision, RSE-drop reward, people_one_side"
params:
  checkpoint: out/train/sac/best_model.zip
  deterministic: true
  train:
    env_id: ipp_gym/Search-v0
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
