# The seed paper's reward study: the run every reward variant shares. benchmarks/paper_reward_study.py
# defines the variants (VARIANTS: a reward and the tolerances that count as success) and trains this
# config once per variant:
#   python benchmarks/paper_reward_study.py [--steps N] [--variants eq10 eq11 ...]
# Alone, this file trains the env's default reward.
env: WaypointReach
env_kwargs:
  n_waypoints: 1
  horizon: 100
  orientation_repr: rot6d
algorithm: SAC
hyperparameters:
  learning_starts: 3300
  batch_size: 128
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 50000
seed: 0
n_envs: 2
eval:
  every_steps: 10000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 25000
