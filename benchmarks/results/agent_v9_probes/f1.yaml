algorithm: SAC
checkpoint_every_steps: 10000
env: WaypointReach
env_kwargs:
  horizon: 300
  n_waypoints: 3
  observation: full
  orientation_cone: 1.7453
  orientation_repr: rot6d
eval:
  episodes: 10
  every_steps: 10000
  seed: 10000
guide:
  bc_learning_rate: 0.001
  noise: 0.1
  steps: 40000
her: false
hyperparameters:
  batch_size: 128
  buffer_size: 200000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 2
  learning_rate: 0.001
  learning_starts: 3300
  policy_kwargs:
    net_arch:
    - 256
    - 256
  target_update_interval: 5
  tau: 0.005
  train_freq: 1
n_envs: 2
reward:
  orientation_coarse_scale: 1.0
  orientation_coarse_weight: 0.5
  orientation_scale: 5.0
  orientation_weight: 1.0
  position_coarse_scale: 2.0
  position_coarse_weight: 0.5
  position_scale: 30.0
  reached_credit: 1.0
seed: 0
total_steps: 60000
