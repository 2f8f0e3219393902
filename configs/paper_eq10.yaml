# Seed-paper reward study: Eq. 10, ((1 - tanh(75 e_g)) + (1 - tanh(20 e_p))) / 2.
env: WaypointReach
env_kwargs:
  n_waypoints: 1
  horizon: 100
  orientation_repr: rot6d
  orientation_tolerance: null   # the paper's rewards leave orientation out: success on position + gripper
algorithm: SAC
hyperparameters:
  learning_starts: 3300
  batch_size: 128
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 50000
seed: 0
n_envs: 2
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 25000
reward:
  position_weight: 0.5
  position_scale: 20.0
  gripper_weight: 0.5
  gripper_scale: 75.0
  orientation_weight: 0.0
  reached_credit: 0.0           # the paper's reward as written (one waypoint: no credit term)
