# Tiny run for tests and smoke checks: a few hundred steps, small nets, one env.
env: WaypointReach
env_kwargs:
  n_waypoints: 1
  horizon: 50
algorithm: SAC
hyperparameters:
  learning_starts: 100
  batch_size: 32
  buffer_size: 10000
  policy_kwargs:
    net_arch: [32, 32]
total_steps: 300
seed: 0
n_envs: 1
eval:
  every_steps: 200
  episodes: 2
  seed: 10000
checkpoint_every_steps: 200
