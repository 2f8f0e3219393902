# configs/waypoint_rl_refine.yaml (fine-tuning the shipped pure-RL base model, `shipped/waypoint_rl/`, on WaypointReach alone) at a
# tenth of its learning rate, 10k gradient steps.
#   at-suite train --config configs/waypoint_rl_refine_lr1e5.yaml --out runs/refine_lr1e5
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
  settle_weight: 1.0
  settle_scale: 20.0
  settle_gate_scale: 30.0
  success_bonus: 2.0
  success_at_tolerance: true
  action_weight: 1.0
  reached_credit: 0.0
algorithm: SAC
learning: rl
init_from: at_suite/agents/shipped/waypoint_rl/waypoint_rl_agent.zip
exploration:
  warmup: policy
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
  goal_episodes: true
hyperparameters:
  gamma: 0.95
  learning_rate: 0.00001
  buffer_size: 300000
  learning_starts: 20000
  train_freq: 1
  gradient_steps: 4      # one gradient step per transition (4 workers)
  batch_size: 256
  tau: 0.005
  # the loaded agent's entropy coefficient (the median of its run's logged values); sb3's default
  # start, 1.0, would drive the loaded actor to random actions
  ent_coef: auto_0.012
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 30000
seed: 7
n_envs: 4
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 10000
