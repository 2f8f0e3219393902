# Recovery RL on the servo: the servo acts until it stalls at a joint limit, then the learned policy
# acts to the episode's end (at_suite/agents/recovery.py). Every training episode starts at one of the
# servo's stalls on the target distribution (45 deg cone); the learner is the shipped pure-RL agent
# (`--model rl`) fine-tuned there with SAC and goal relabelling on the reward that agent was trained on.
#   at-suite train --config configs/waypoint_rl_recovery.yaml --out runs/waypoint_rl_recovery
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  orientation_cone: 0.7854
recovery:
  episodes: 1200          # servo episodes searched for stalls (training seeds)
  margin: 0.01            # rad from a joint limit
  steps: 10               # consecutive steps at a limit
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
learning: rl-recovery
init_from: at_suite/agents/shipped/waypoint_rl_interpolated/waypoint_rl_interpolated_agent.zip
exploration:
  warmup: policy          # the loaded actor acts before learning_starts
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
  goal_episodes: true
hyperparameters:
  gamma: 0.95
  learning_rate: 0.00005
  buffer_size: 300000
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 2       # one gradient step per transition (2 workers)
  batch_size: 256
  tau: 0.005
  ent_coef: auto_0.012    # the loaded agent's entropy coefficient (as configs/waypoint_rl_door_budget.yaml)
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 60000
seed: 3
n_envs: 2
# the whole agent (servo, then the learned policy from a stall) on the target distribution
eval:
  every_steps: 10000
  episodes: 100
  seed: 10000
checkpoint_every_steps: 10000
