# The seed paper's setting, learned from the reward alone: SAC with goal relabelling (hindsight experience
# replay) on single-waypoint WaypointReach episodes (one reach from the start pose, 100 steps, as the
# paper trained and as benchmarks/paper_setting.py scores) with the paper's Eq. 11 reward (position and
# gripper, orientation not rewarded, no reached-waypoint credit). The same agent runs the templates
# unchanged for the paper's table (benchmarks/template_success.py --reward paper).
#   at-suite train --config configs/waypoint_paper.yaml --out runs/waypoint_paper
env: WaypointReach
env_kwargs:
  n_waypoints: 1
  horizon: 100
  # goals are read from the full layout with rot6d targets (at_suite.envs.goal); orientation is in the
  # goal but neither rewarded nor checked for success
  orientation_repr: rot6d
  observation: full
  orientation_tolerance: null
# Eq. 11: (1 - tanh(10 e_p)) + 0.25 (1 - tanh(75 e_g)), the paper's scales
reward:
  position_scale: 10.0
  position_weight: 1.0
  gripper_scale: 75.0
  gripper_weight: 0.25
  orientation_weight: 0.0
  reached_credit: 0.0
algorithm: SAC
learning: rl
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
  goal_episodes: true
hyperparameters:
  gamma: 0.95          # goal episodes of tens of steps; a short horizon keeps the critic's targets small
  learning_rate: 0.001
  buffer_size: 100000  # holds every transition of the run
  learning_starts: 3300
  train_freq: 1        # per vector step (2 transitions with n_envs 2)
  gradient_steps: 2    # one gradient step per transition
  batch_size: 256
  tau: 0.005
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 100000
seed: 0
n_envs: 2
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 10000
