env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  orientation_cone: 1.7453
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
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 250000
  learning_starts: 3300
  train_freq: 1
  gradient_steps: 2
  batch_size: 128
  tau: 0.005
  target_update_interval: 5
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch:
    - 256
    - 256
total_steps: 152000
seed: 0
n_envs: 1
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 10000
her: false
guide:
  steps: 122000
  noise: 0.1
  bc_learning_rate: 0.001
  bc_alpha: 2.5
  labels: guide
  after: rl
  actor_learning_rate: 0.0001
