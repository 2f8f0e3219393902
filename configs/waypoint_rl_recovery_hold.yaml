# Recovery RL with a held residual: the servo acts alone until it stalls at a joint limit, then, until the
# stalled waypoint is reached, the servo plus a correction that SAC learns from the reward alone
# (at_suite/agents/recovery.py, residual.py).
# Every training episode starts at one of the servo's stalls on the target distribution (45 deg cone);
# the correction starts at 0, so the agent starts as the servo.
#   at-suite train --config configs/waypoint_rl_recovery_hold.yaml --out runs/waypoint_rl_recovery_hold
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
  until: waypoint         # the correction acts until the stalled waypoint is reached; each training episode ends there
residual:
  scale: 1.0              # the correction can move every input across its whole range
  initial_log_std: -1.0
  hold: 30                # one decision per 30 env steps: a push held long enough to leave the limit
# the clone's reward (configs/waypoint_agent.yaml): a reached waypoint earns its credit at every later step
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
  gamma: 0.9              # per decision (30 env steps)
  learning_rate: 0.0003
  buffer_size: 300000
  learning_starts: 500    # decisions with uniform corrections before the first update
  train_freq: 1
  gradient_steps: 10      # 5 gradient steps per decision (2 workers)
  batch_size: 256
  tau: 0.005
  target_update_interval: 1
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]
critic_warmup_steps: 2000  # gradient steps: the critic fits the servo's values from the stalls before the actor moves
total_steps: 8000        # decisions (up to 240k env steps)
seed: 4
n_envs: 2
# the whole agent (the servo, then the servo plus the correction from a stall) on the target distribution
eval:
  every_steps: 2000
  episodes: 100
  seed: 10000
checkpoint_every_steps: 2000
