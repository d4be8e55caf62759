# The shared-parameter team policy (issue 7): one PPO network flies every UAV of the
# multi-UAV env, trained through SuperSuit (each UAV one of SB3's envs) on people_one_side
# with 2 UAVs, warm-started from the single-UAV policy (models/ppo_people_one_side.zip:
# every weight copied, the new nearest-teammate inputs starting at zero, so training starts
# from the single-UAV policy on each UAV). Observation per UAV: the shared belief, its pose,
# the budget and its nearest teammate's offset (so the same network flies 1, 2 or 4 UAVs).
# Reward: the team map's RSE drop for every UAV, less 1 for a UAV in contact (which ends
# the team's training episode). Shield (ipp_gym.agents.rl_team.shielded_action, in training and
# in the harness): a leg that would touch a building or come within twice the radius of a
# teammate's planned flight is turned (±30..180°) or halved; without it the warm-started
# policy sent both UAVs to the same point and they collided at the first step, every time.
# How it was made: models/README.md.
#
# Train:    ipp-gym train configs/agents/ppo_team.yaml     (writes out/train/ppo_team/)
kind: agent
name: ppo_team
type: ppo_team
description: "Shared-parameter PPO (SuperSuit + SB3) for UAV teams, warm-started from the single-UAV policy"
params:
  checkpoint: models/ppo_team_people_one_side.zip
  deterministic: true
  train:
    scenario: people_one_side_v1    # the world it was trained on (issue 12 moved people_one_side's people)
    n_uavs: 2
    start_spacing_m: 3.0
    init_from: models/ppo_people_one_side.zip
    min_leg_m: 4.0
    reward: {kind: rse, scale: 1.0, collision_penalty: 1.0, budget_end: terminal}
    n_envs: 2
    vec_env: subproc
    total_timesteps: 8192
    seed: 0
    train_seed_start: 100000
    eval_seeds: [1000, 1001, 1002]
    eval_freq: 2048
    checkpoint_freq: 2048
    learning_rate: 0.0001
    gamma: 0.99
    n_steps: 128
    batch_size: 64
    n_epochs: 5
    gae_lambda: 0.95
    ent_coef: 0.0
    policy:
      cnn_channels: [16, 32, 32]
      cnn_features: 128
      vector_features: 32
      net_arch: [128, 128]
      log_std_init: -1.0
