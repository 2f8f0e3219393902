# The recipe of the shipped Push agent (at_suite/agents/shipped/push/, whose config.json is this file
# parsed): SAC on Push (UR5e, the fixed goal at the object space's centre, no observation noise). The
# actor learns from the env's reward alone (-distance / max_distance per push): no guide, no cloning.
#   at-suite train --config configs/push.yaml --out runs/push_agent
env: Push
env_kwargs:
  robots: UR5e
  # the push vector (dx, dy) / max_push_distance in [-1, 1]^2 instead of (angle, length): the same
  # pushes, continuous in the direction, so the optimal push is a linear function of the observation
  action_repr: vector
algorithm: SAC
hyperparameters:
  # an episode is a few pushes and every push pays its own distance: a short horizon is enough
  gamma: 0.9
  learning_rate: 0.001
  buffer_size: 100000
  learning_starts: 400     # uniform random pushes first
  batch_size: 256
  train_freq: 1            # per vector step (2 pushes with n_envs 2)
  gradient_steps: 4        # two gradient steps per push: a push's simulation costs far more than an update
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 8000
seed: 0
n_envs: 2
eval:
  every_steps: 1000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 1000
