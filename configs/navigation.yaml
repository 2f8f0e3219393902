# TD3 on Navigation: a differential-drive robot drives to a goal among box obstacles from 20 lidar
# ranges, the goal in polar coordinates and its previous command (24-D), with the two exploration
# features of the TD3 navigation recipe (decaying action noise, random actions held near obstacles).
#   at-suite train --config configs/navigation.yaml --out runs/navigation
env: Navigation
# the arena, obstacles, lidar, speed limits and episode length (500 steps): the env's defaults
# (at_suite.tasks.navigation.NavigationConfig)
env_kwargs: {}
algorithm: TD3
hyperparameters:
  gamma: 0.99                # a horizon of ~100 steps (10 s, up to 10 m at full speed): the goal's +100
                             # and a collision's -100 are seen from well before they happen
  learning_rate: 0.001       # actor and critic (Adam)
  buffer_size: 500000        # holds every transition of the run
  learning_starts: 2000      # uniformly random actions first, then the actor's plus the decaying noise
  batch_size: 100
  train_freq: 2              # one gradient step per 2 transitions: a gradient step costs far more
  gradient_steps: 1          # than a step of the env, so updates set the run's wall time
  tau: 0.005                 # target networks' soft-update rate
  policy_delay: 2            # actor and target updates every 2nd critic update
  target_policy_noise: 0.2   # target policy smoothing: noise on the target action ...
  target_noise_clip: 0.5     # ... clipped to +-0.5
  # actor and critic hidden layers (the recipe's are 800-600: a gradient step there costs several times more)
  policy_kwargs:
    net_arch:
      pi: [256, 256]
      qf: [256, 256]
total_steps: 500000
seed: 0
n_envs: 1                    # the env steps in the trainer's process: a worker's messages would cost more than its step
eval:
  every_steps: 10000         # average return, success, collision and timeout rate on held-out seeds
  episodes: 20
  seed: 10000
checkpoint_every_steps: 25000
exploration:
  # Gaussian noise on the actor's action (normalised [-1, 1] units), its standard deviation falling
  # linearly from start to end over decay_steps training steps, then staying at end
  noise:
    start: 1.0
    end: 0.1
    decay_steps: 150000
  # with this probability per step, while the nearest of the 12 middle (front) rays reads below
  # distance (m), hold one random turn-on-the-spot action for 8 to 15 steps
  random_near_obstacle:
    probability: 0.15
    distance: 0.6
    hold_steps: [8, 15]
    front_rays: 12
    rotate_only: true
