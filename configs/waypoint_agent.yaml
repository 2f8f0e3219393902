# The shipped waypoint agent (at_suite/agents/shipped/README.md): this config's first 120k steps
# (--steps 120000), run v13: the servo clone at the waypoint null-space posture. Run whole, the agent
# acts after 150k steps and SAC fine-tunes it (v10's hand-over at bc_alpha 2.5 collapsed; docs/results.md).
#   at-suite train --config configs/waypoint_agent.yaml --out runs/waypoint_agent
# Multi-waypoint episodes on WaypointReach, orientation in the observation and the reward
# (Eq. 11 + orientation + coarse terms, below), robosuite-benchmark SAC, with the servo guiding every
# training step and the actor learning by cloning it (guide, below; evidence in docs/results.md).
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  # the full layout (absolute end-effector and target poses besides the errors): with the errors alone
  # ('relative') the rotation part of the policy learned far slower (docs/results.md)
  observation: full
  # Orientation goals up to 100 deg from the start (the door's horizontal approach asks for 90-110 deg,
  # the valve's quarter turn 118 deg, mostly about the vertical); held-out scoring on the env's default
  # 45 deg cone is separate (benchmarks/template_success.py).
  orientation_cone: 1.7453
  # workspace, position_tolerance (m), orientation_tolerance (rad): env defaults
# The paper's Eq. 11 position term sharpened for precision (templates ask for 1-2 cm at grasp points:
# with scale 10 the reward barely changes between 0.5 and 1.5 cm), orientation at the paper's gamma = 5,
# and coarse terms that keep a slope far from the goal (1 - tanh(30 e) is flat beyond ~10 cm,
# 1 - tanh(5 theta) beyond ~35 deg). Evidence in docs/results.md: scales 10 / 5 without a sharp
# position term plateaued at ~1.4 cm; a sharp orientation scale (10) lost orientation (36 deg).
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0   # as heavy as position: at 0.5 the rotation mapping was learned last, if at all
  orientation_coarse_weight: 0.5
  # 1 - tanh(2 theta) is flat beyond ~60 deg: for a 100 deg cone the coarse term needs a smaller scale
  orientation_coarse_scale: 1.0
  # each reached waypoint keeps paying max_reward per step: without it, reaching a waypoint lowers
  # the reward (the next target is farther) and the agent learns to hover outside the tolerance
  reached_credit: 1.0
algorithm: SAC
hyperparameters:
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 250000  # holds every transition: the guided ones stay for cloning
  learning_starts: 3300
  train_freq: 1       # per vector step (2 transitions with n_envs 2)
  gradient_steps: 2   # one gradient step per transition (the benchmark's train_freq 2 gives one per 2):
                      # within 300k steps sample efficiency, not wall time, is what limits the agent
  batch_size: 128
  tau: 0.005
  target_update_interval: 5
  ent_coef: auto_0.01  # held while the actor clones: the critic learns the clone's own return
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 250000
seed: 0
n_envs: 2
eval:
  every_steps: 20000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 20000
her: false
# The servo (plus noise 0.1) acts for the first 150k steps while the actor learns by cloning its
# actions (one cloning step per gradient step) and SAC's critic learns the tanh reward of the clone's
# behaviour (its entropy coefficient held at 0.01 meanwhile). Then the agent acts itself and its
# actor follows SAC's loss plus TD3+BC's cloning term (bc_alpha). The best held-out model is kept:
# in the shipped run, 120k (the clone); the hand-over collapsed the actor within 10k steps
# (docs/results.md, design runs).
# Pure SAC reached 0.3 of 3 waypoints in 300k steps (v8); the clone, 60% success after 20k
# (benchmarks/results/agent_v9_probes/).
guide:
  steps: 150000
  noise: 0.1
  bc_learning_rate: 0.001
  bc_alpha: 2.5
