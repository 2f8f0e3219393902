# configs/waypoint_rl.yaml's recipe from fresh weights with the door in training: four workers (not
# two; learning starts after 1000 steps of each), three run WaypointReach and one runs WaypointDoor (contact: holding and turning the handle, pulling the door),
# whose handle waypoints ask for the grip (docs/template-format.md). The success bonus pays inside each
# waypoint's own tolerances (reward.success_at_tolerance): WaypointReach's are configs/waypoint_rl.yaml's
# region (2 cm, 5 deg, gripper 1 cm), the door's its template's. Evaluation and best_model are
# WaypointReach's.
#   at-suite train --config configs/waypoint_rl_door_fresh.yaml --out runs/waypoint_rl_door_fresh
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  orientation_cone: 1.7453
mix_envs:
  # the door's 9 waypoints at its defaults (500 steps); its full rot6d observation is WaypointReach's
  - env: WaypointDoor
    env_kwargs:
      orientation_repr: rot6d
      observation: full
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0
  orientation_coarse_weight: 0.5
  orientation_coarse_scale: 1.0
  settle_weight: 1.0
  settle_scale: 20.0
  settle_gate_scale: 30.0
  success_bonus: 2.0
  success_at_tolerance: true
  action_weight: 1.0
  reached_credit: 0.0
algorithm: SAC
learning: rl
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
  goal_episodes: true
hyperparameters:
  gamma: 0.95
  learning_rate: 0.001
  buffer_size: 300000  # holds every transition of the run
  learning_starts: 4000
  train_freq: 1        # per vector step (4 transitions)
  gradient_steps: 4    # one gradient step per transition
  batch_size: 256
  tau: 0.005
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 300000
seed: 9
n_envs: 4
eval:
  every_steps: 20000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 20000
