# A check of residual RL's pipeline (configs/waypoint_rl_residual_small.yaml) on a one-step problem:
# with gamma 0 each critic learns the next reward alone, so the best correction is the one that
# moves the arm towards the current waypoint fastest. A correction that opposes the servo here would
# point at the pipeline (the env wrapper, the stored actions, the critic), not at the long horizon.
#   at-suite train --config configs/waypoint_rl_residual_bandit.yaml --out runs/waypoint_rl_residual_bandit
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  orientation_cone: 1.7453
# the clone's reward (configs/waypoint_agent.yaml)
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0
  orientation_coarse_weight: 0.5
  orientation_coarse_scale: 1.0
  reached_credit: 1.0
algorithm: SAC
hyperparameters:
  gamma: 0.0              # one-step: the critic's target is the step's reward
  learning_rate: 0.0001
  buffer_size: 300000
  learning_starts: 3300
  train_freq: 1
  gradient_steps: 2       # one gradient step per transition
  batch_size: 128
  tau: 0.005
  target_update_interval: 1
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]
residual:
  scale: 0.15
  initial_log_std: -1.0
critic_warmup_steps: 5000
total_steps: 20000
seed: 1
n_envs: 2
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
  env_kwargs:
    orientation_cone: 0.7854
checkpoint_every_steps: 10000
her: false
