# configs/waypoint_rl_mix.yaml at 1 cm, from that run's last model: the success region and WaypointReach's position
# tolerance 1 cm (the door's tightest tolerance is 1.2 cm; the agent stops just inside the success region)
#   at-suite train --config configs/waypoint_rl_mix_tight.yaml --out runs/waypoint_rl_mix_tight
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  orientation_cone: 1.7453
  position_tolerance: 0.01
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
  success_position: 0.01
  action_weight: 1.0
  reached_credit: 0.0
algorithm: SAC
learning: rl
# the actor, critics and their target copies of configs/waypoint_rl_mix.yaml's run, its last model; a
# fresh buffer (the runs' lineage and lengths: docs/experiments.md)
init_from: runs/waypoint_rl_mix/final_model.zip
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
  goal_episodes: true
hyperparameters:
  gamma: 0.95
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 2
  batch_size: 256
  tau: 0.005
  # the entropy coefficient starts near the loaded model's own (docs/experiments.md), not at sb3's 1.0,
  # which would drive the loaded actor to random actions
  ent_coef: auto_0.0126
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 100000
seed: 2
n_envs: 2
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 10000
