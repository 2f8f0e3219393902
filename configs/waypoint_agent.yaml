# The shipped waypoint agent (at_suite/agents/shipped/waypoint_agent.zip):
#   at-suite train --config configs/waypoint_agent.yaml --out runs/waypoint_agent
# Multi-waypoint episodes on WaypointReach, orientation in the observation and the reward
# (Eq. 11 + orientation + coarse terms, below), robosuite-benchmark SAC.
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  # workspace, orientation_cone (rad), position_tolerance (m), orientation_tolerance (rad): env defaults
# The paper's Eq. 11 terms sharpened for precision (templates ask for 1-2 cm and ~6 deg at grasp
# points: with scale 10 the reward barely changes between 0.5 and 1.5 cm), plus coarse terms that keep a
# slope far from the goal (1 - tanh(30 e) is flat beyond ~10 cm, 1 - tanh(10 theta) beyond ~17 deg).
# Evidence: docs/results.md (a first run with the default scales 10 / 5 plateaued at ~1.4 cm / 13 deg).
reward:
  position_scale: 30.0
  orientation_scale: 10.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_coarse_weight: 0.25
  orientation_coarse_scale: 1.0
algorithm: SAC
hyperparameters:
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 3300
  train_freq: 1       # per vector step: with n_envs 2, one gradient step per 2 transitions
  gradient_steps: 1
  batch_size: 128
  tau: 0.005
  target_update_interval: 5
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 300000
seed: 0
n_envs: 2
eval:
  every_steps: 20000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 20000
her: false
