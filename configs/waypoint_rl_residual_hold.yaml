# Residual RL on the servo (configs/waypoint_rl_residual_small.yaml) with each correction held for 5
# env steps (residual.hold): a decision's effect on the reward is about 5 times one step's, which is
# below what the critics resolve (docs/experiments.md, "Why: the critics cannot resolve one step's
# correction"). Every count below is in decisions (5 env steps each): 12 000 decisions are 60 000 env
# steps. The budget, the gradient steps per env step (1) and the actor's start (at 33.3k env steps) are
# the single-step run's.
#   at-suite train --config configs/waypoint_rl_residual_hold.yaml --out runs/waypoint_rl_residual_hold_matched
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
  gamma: 0.951            # 0.99 per env step over a decision's 5 steps
  learning_rate: 0.0001
  buffer_size: 300000
  learning_starts: 660    # uniform corrections (the servo plus up to +-scale) before the first update
  train_freq: 1
  gradient_steps: 10      # five gradient steps per decision: one per env step
  batch_size: 128
  tau: 0.005
  target_update_interval: 1
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]
residual:
  scale: 0.15             # at most 0.075 rad per step of rotation added to the servo's 0.1
  initial_log_std: -1.0
  hold: 5
critic_warmup_steps: 30000  # gradient steps (6000 decisions): the critic fits the servo's values before the actor moves
total_steps: 12000
seed: 1
n_envs: 2
# best model chosen on the target distribution (45 deg cone), 100 episodes on seeds 10000-10099
eval:
  every_steps: 4000
  episodes: 100
  seed: 10000
  env_kwargs:
    orientation_cone: 0.7854
checkpoint_every_steps: 2000
her: false
