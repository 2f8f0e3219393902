# Residual RL on the servo (at_suite/agents/residual.py): the arm's action is the servo's plus a
# correction the actor learns from the reward alone (SAC, no cloning term, nothing scripted in its
# loss). The correction starts at 0, so the run starts at the servo's success rate.
#   at-suite train --config configs/waypoint_rl_residual.yaml --out runs/waypoint_rl_residual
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
  learning_rate: 0.0003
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
  scale: 0.3              # the servo's rotation inputs are at most 0.2: a correction can reverse them
  initial_log_std: -1.0
critic_warmup_steps: 10000  # gradient steps: the critic fits the servo's values before the actor moves
total_steps: 100000
seed: 1
n_envs: 2
# best model chosen on the target distribution (45 deg cone), 100 episodes on seeds 10000-10099
eval:
  every_steps: 20000
  episodes: 100
  seed: 10000
  env_kwargs:
    orientation_cone: 0.7854
checkpoint_every_steps: 20000
her: false
