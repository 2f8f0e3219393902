# Stage 2 of the SequentialReach curriculum (PPO): the two obstacles are placed on the table and training
# continues from the stage-1 model (configs/sequential_reach_stage1.yaml), whose policy weights initialise
# this run; the observation and action are the same in both stages.
#   at-suite train --config configs/sequential_reach_stage1.yaml --out runs/sequential_reach_stage1
#   at-suite train --config configs/sequential_reach_stage2.yaml --out runs/sequential_reach_stage2
env: SequentialReach
env_kwargs:
  robots: Panda
  obstacles: true            # stage 2: the targets and the two yellow obstacles
  positions: default         # the same fixed scene as stage 1
  action_range: [-1.0, 1.0]  # the same actions as stage 1
init_from: runs/sequential_reach_stage1/best_model.zip
algorithm: PPO
hyperparameters:
  gamma: 0.99
  learning_rate: 0.0003
  n_steps: 1024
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
total_steps: 1200000
seed: 1
n_envs: 2
eval:
  every_steps: 20000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 50000
