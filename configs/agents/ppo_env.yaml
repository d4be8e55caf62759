# PPO trained on the env's own objective (5.1) rather than the RSE drop of the shipped
# configs/agents/ppo.yaml; everything else as there. Not shipped: its run (stopped at 12288
# of 20480 steps) reached a held-out final RSE of 5.00 at 8192 steps, short of random
# sampling (models/README.md). `ipp-gym train ppo_env` writes out/train/ppo_env/.
#
# Action: one target point per decision, flown as a straight leg (the env's 2 waypoints
# spread along it, as the random and coverage baselines fly), so the policy picks where to
# look next and how high, not the curve. Legs are at least 4 m (min_leg_m): a first run
# without that learned a mean action that points where the UAV already is, so the
# deterministic policy hovered in 0.1 s plans (~530 decisions an episode) while the noisy
# training policy never did. The smaller initial spread (log_std_init -1, 0.37 of the
# half-range) keeps the training policy close to the deterministic one for the same reason.
# Reward: the env's own objective 5.1 (the UCB acquisition view of people_one_side, no
# ground truth), with two settings changed for learning:
#   per_second: false   5.1 divides each plan's value by its flight time; summed over an
#                       episode those rates reward many short hops, not information. Without
#                       the division the return is the information gathered in the budget.
#   penalty_weight: 50  (with penalty_aggregate: worst, the worst sample times k2) k2 = 1e4 (the planner's "no information pays for a collision") would
#                       dwarf the information (~10 a shot) and swamp the value function; 50
#                       is a few shots' worth, and a contact also ends the episode, losing
#                       the rest of the budget's information.
# scale 0.02 brings a step's reward to ~0.1-1. The spent budget is a terminal state (the
# remaining budget is observed).
kind: agent
name: ppo_env
type: ppo
description: "PPO as ppo.yaml, trained on the env objective 5.1 (UCB acquisition, no division by time)"
params:
  checkpoint: out/train/ppo_env/best_model.zip
  deterministic: true
  train:
    env_id: ipp_gym/Search-v0
    overrides: {objective: {per_second: false, penalty_aggregate: worst, penalty_weight: 50}}
    action: waypoint
    min_leg_m: 4.0
    reward: {kind: env, scale: 0.02, budget_end: terminal}
    n_envs: 2
    vec_env: subproc
    total_timesteps: 20480
    seed: 0
    train_seed_start: 100000
    eval_seeds: [1000, 1001, 1002, 1003, 1004, 1005]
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
