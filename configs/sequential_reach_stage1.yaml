# Stage 1 of the SequentialReach curriculum (PPO, as the original): find the three targets by touch and
# visit them green -> red -> blue -> green ... with no obstacles on the table. Stage 2
# (configs/sequential_reach_stage2.yaml) continues from this run's best model with the obstacles in.
#   at-suite train --config configs/sequential_reach_stage1.yaml --out runs/sequential_reach_stage1
env: SequentialReach
env_kwargs:
  robots: Panda
  obstacles: false           # stage 1: targets only
  # the original's fixed scene (DEFAULT_POSITIONS), never observed: the policy sees joints and hand
  # position only, so it can learn where the objects are only if they stay put. With random placement
  # (positions: null) a policy without memory or the privileged distance sensors cannot know where to go.
  positions: default
  # actions in [-1, 1], mapped onto each joint's range: a zero action (a new policy's mean) is the middle
  # of the ranges, the hand over the targets; with [0, 1] it would be every range's low end, behind the base
  action_range: [-1.0, 1.0]
  # the rest are the env's defaults (kept the same in stage 2, whose model starts from this one's weights):
  # 250 control steps (12.5 s at 20 Hz), the joint targets' ranges of
  # WORKSPACE_JOINT_RANGES (the hand in front of the arm over the table), joint positions and hand
  # position observed (no distance sensors), the original's reward constants
algorithm: PPO
hyperparameters:
  gamma: 0.99
  learning_rate: 0.0003
  n_steps: 1024              # per env: 2048 transitions (about 8 episodes) per update with n_envs 2
  batch_size: 256
  n_epochs: 10
  ent_coef: 0.0
  # state-dependent exploration (gSDE): noise that is a function of the state, redrawn every 4 steps, so
  # the hand explores along smooth paths; independent noise per step makes it jitter on a target's surface
  # and touch it again and again (each re-touch -70), and the policy learns to keep off the targets
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -2.0
total_steps: 600000          # the original's training length
seed: 0
n_envs: 2
eval:
  every_steps: 20000         # cycles, obstacle contacts and success on held-out layouts; the best model is kept
  episodes: 20
  seed: 10000
checkpoint_every_steps: 50000
