# An RL agent seeded by the servo: the shipped clone's networks (actor and critic) start it, the servo
# (plus Gaussian noise 0.1) acts for the first 5k steps to fill a fresh replay buffer, and from then on
# the agent acts and its actor follows SAC's loss plus the TD3+BC term towards the servo's noise-free
# action at every stored state.
#   at-suite train --config configs/waypoint_rl_from_demos.yaml --out runs/waypoint_rl_from_demos
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  observation: full
  # the clone's training distribution (orientations up to 100 deg from the start, as the templates ask)
  orientation_cone: 1.7453
# the clone's reward (configs/waypoint_agent.yaml): its critic learned these values
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0
  orientation_coarse_weight: 0.5
  orientation_coarse_scale: 1.0
  reached_credit: 1.0
init_from: at_suite/agents/shipped/waypoint_clone/waypoint_agent.zip
algorithm: SAC
hyperparameters:
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 250000
  learning_starts: 3300
  train_freq: 1
  gradient_steps: 2
  batch_size: 128
  tau: 0.005
  target_update_interval: 5
  ent_coef: auto_0.01  # held at the clone's coefficient (the tuner never runs with cloning)
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 60000
seed: 1
n_envs: 2
# best model chosen on the target distribution (45 deg cone), 100 episodes on seeds 10000-10099
eval:
  every_steps: 20000
  episodes: 100
  seed: 10000
  env_kwargs:
    orientation_cone: 0.7854
checkpoint_every_steps: 10000
her: false
guide:
  steps: 5000
  noise: 0.1
  bc_learning_rate: 0.001
  bc_alpha: 0.25     # ten times TD3+BC's own pull towards the servo (experiments.md: the v11 probes)
  labels: guide
