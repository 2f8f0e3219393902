# Stage 1 of the SequentialReach curriculum (PPO, as the original): find the three targets by touch and
# visit them green -> red -> blue -> green ... with no obstacles on the table. Stage 2
# (configs/sequential_reach_stage2.yaml) continues from this run's best model with the obstacles in.
#   at-suite train --config configs/sequential_reach_stage1.yaml --out runs/sequential_reach_stage1
env: SequentialReach
env_kwargs:
  robots: Panda
  obstacles: false           # stage 1: targets only
  # the joint targets' ranges (rad; the action's [0, 1] per joint is scaled to them): a box of the Panda's
  # joint space whose hand poses lie in front of the arm, over the table (about one random action in 8
  # puts the hand within 17 cm of the table top over the target region; with the full joint limits, the
  # env's default, one in 100). The robot's start pose lies inside.
  joint_ranges:
    - [-1.0, 1.0]
    - [-0.2, 1.2]
    - [-0.6, 0.6]
    - [-2.8, -1.2]
    - [-0.6, 0.6]
    - [1.4, 3.4]
    - [-0.2, 1.6]
  # the rest are the env's defaults: random placement every reset, 250 control steps (12.5 s at 20 Hz),
  # joint positions and hand position observed (no distance sensors), the original's reward constants
algorithm: PPO
hyperparameters:
  gamma: 0.99
  learning_rate: 0.0003
  n_steps: 1024              # per env: 2048 transitions (about 8 episodes) per update with n_envs 2
  batch_size: 256
  n_epochs: 10
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 600000          # the original's training length
seed: 0
n_envs: 2
eval:
  every_steps: 20000         # cycles, obstacle contacts and success on held-out layouts; the best model is kept
  episodes: 20
  seed: 10000
checkpoint_every_steps: 50000
