# The shipped learned policy (issue 6): PPO with a small CNN over the belief channels,
# trained on the first reconstruction of the default scenario (people_one_side_v1: guessed
# people, the ch. 6 model as the detector; GP map, 150 s, the thesis's 3 control points);
# the result is models/ppo_people_one_side.zip (how it was made and checked:
# models/README.md). It has not been retrained on people_one_side as issue 12 made it.
#
# Train:    ipp-gym train configs/agents/ppo.yaml      (writes out/train/ppo/)
# Evaluate: ipp-gym run rl_default                     (beside ipp, coverage, random)
#
# Observation: the env's (belief mean, uncertainty, obstacle mask as a 40x40x3 image; pose;
# remaining budget). The policy never sees the ground truth.
# Action: one target point per decision, flown as a straight leg (the env's 2 waypoints
# spread along it, as the random and coverage baselines fly), at least 4 m long
# (min_leg_m: a run without it learned a mean action pointing where the UAV already was,
# so the deterministic policy hovered in 0.1 s plans while the noisy training policy never
# did). The small initial spread (log_std_init -1: 0.37 of the half-range) keeps the
# training policy close to the deterministic one for the same reason.
# Reward: the drop of the map's RSE (6.1) per step, so an episode's return is
# RSE_0 - RSE_final, the benchmark's metric, less 1 on contact (which also ends the
# episode). The truth enters only through the reward, a privileged training signal no real
# flight has; and people_one_side's people do not move between seeds, so the policy can
# learn where they are. configs/agents/ppo_env.yaml trains on the env's own objective
# instead (5.1, the UCB acquisition view) and did not beat random sampling within the same
# budget (models/README.md). The spent budget is a terminal state (the budget is observed).
kind: agent
name: ppo
type: ppo
description: "PPO, belief CNN + pose/budget MLP, one waypoint per decision, RSE-drop reward, people_one_side"
params:
  checkpoint: models/ppo_people_one_side.zip
  deterministic: true
  train:
    env_id: ipp_gym/Search-v0
    scenario: people_one_side_v1    # the world it was trained on (issue 12 moved people_one_side's people)
    action: waypoint
    min_leg_m: 4.0
    reward: {kind: rse, scale: 1.0, collision_penalty: 1.0, budget_end: terminal}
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
