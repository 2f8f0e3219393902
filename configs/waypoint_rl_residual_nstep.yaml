# Residual RL on the servo (configs/waypoint_rl_residual_small.yaml) with 20-step returns: the critics'
# target sums the next 20 rewards before it bootstraps, so a correction's effect over those steps
# reaches them directly rather than through 20 bootstrapped values
# (benchmarks/residual_corrections.py --one-step measures how often they rank it right).
#   at-suite train --config configs/waypoint_rl_residual_nstep.yaml --out runs/waypoint_rl_residual_nstep
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  # orientations up to 100 deg from the start: the servo fails about a quarter of these episodes
  # (wrist and branch stalls), so the critic sees its failures often
  orientation_cone: 1.7453
# the clone's reward (configs/waypoint_agent.yaml)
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
  n_steps: 20             # n-step returns (stable-baselines3's NStepReplayBuffer)
  learning_rate: 0.0001
  buffer_size: 300000
  learning_starts: 3300   # uniform corrections (the servo plus up to +-scale) before the first update
  train_freq: 1
  gradient_steps: 2       # one gradient step per transition
  batch_size: 128
  tau: 0.005
  target_update_interval: 1
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]
residual:
  scale: 0.15             # at most 0.075 rad per step of rotation added to the servo's 0.1
  initial_log_std: -1.0
critic_warmup_steps: 30000  # gradient steps: the critic fits the servo's values before the actor moves
total_steps: 60000
seed: 1
n_envs: 2
# best model chosen on the target distribution (45 deg cone), 100 episodes on seeds 10000-10099
eval:
  every_steps: 10000
  episodes: 100
  seed: 10000
  env_kwargs:
    orientation_cone: 0.7854
checkpoint_every_steps: 10000
her: false
