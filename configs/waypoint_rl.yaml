# A pure-RL waypoint agent: SAC with goal relabelling (hindsight experience replay) on WaypointReach,
# from the env's tanh reward alone (no servo actions, no cloning).
#   at-suite train --config configs/waypoint_rl.yaml --out runs/waypoint_rl
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  # goals are read from the full layout with rot6d targets (at_suite.envs.goal)
  orientation_repr: rot6d
  observation: full
  # orientation goals up to 100 deg from the start, so that one agent covers the templates (the door's
  # approach is 90-110 deg from the start orientation, the valve's quarter turn 118 deg)
  orientation_cone: 1.7453
# The waypoint agent's terms without the reached-waypoint credit: a relabelled goal's reward must be a
# function of the goals alone (each waypoint is its own goal episode instead, her.goal_episodes)
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0
  orientation_coarse_weight: 0.5
  orientation_coarse_scale: 1.0
  # the sequencer counts a waypoint reached only with the arm settled: pay for a still arm, or a policy
  # that dithers a few mm around the goal scores as well as one that stops there
  # (1 - tanh(20 speed)): 0.04 at the settle threshold (0.005 rad per step, 0.1 rad/s), 0.62 at 0.02 rad/s
  settle_weight: 1.0
  settle_scale: 20.0
  # times (1 - tanh(30 e_p)), the fine position term: stillness pays near the goal only (0.71 at 1 cm,
  # 0.46 at 2 cm, 0.09 at 5 cm), so an arm stalled a few cm away does not collect it
  settle_gate_scale: 30.0
  # 2 per step inside the reward's success region (its defaults: WaypointReach's tolerances, 2 cm, 5 deg,
  # gripper 1 cm, and the joint speed under 0.1 rad/s in place of the sequencer's joint motion per step):
  # an arm that dithers inside the tolerances (the dense terms pay it nearly their maximum) earns it
  # only by holding still
  success_bonus: 2.0
  # minus 1 x the mean squared arm action per step (the gripper's is not charged): a still arm costs
  # nothing, and an arm that reverses its action at every step around the goal pays in the step it acts
  action_weight: 1.0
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
  buffer_size: 300000  # holds every transition of the run
  learning_starts: 3300
  train_freq: 1        # per vector step (2 transitions with n_envs 2)
  gradient_steps: 2    # one gradient step per transition
  batch_size: 256
  tau: 0.005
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
