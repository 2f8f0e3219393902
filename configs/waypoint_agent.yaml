# The recipe of the shipped waypoint clone (`clone`; at_suite/agents/shipped/waypoint_clone/, whose
# config.json is this file parsed): 120k steps on WaypointReach with the scripted servo acting for every
# step and the actor learning by cloning it.
#   at-suite train --config configs/waypoint_agent.yaml --out runs/waypoint_agent
env: WaypointReach
env_kwargs:
  n_waypoints: 3
  horizon: 300
  orientation_repr: rot6d
  # the full layout: absolute end-effector and target poses besides the errors
  observation: full
  # orientation goals up to 100 deg from the start (the door's approach is 90-110 deg from it, the
  # valve's quarter turn 118 deg); benchmarks/template_success.py scores the env's default 45 deg cone
  orientation_cone: 1.7453
  # workspace, tolerances and nullspace_posture ('waypoint'): the env's defaults
# The paper's Eq. 11 terms with a sharper position scale (templates ask for 1-2 cm at grasp points) and
# an orientation term, plus coarse terms that keep a slope far from the goal (1 - tanh(30 e) is flat
# beyond ~10 cm, 1 - tanh(5 theta) beyond ~35 deg, 1 - tanh(2 theta) beyond ~60 deg).
reward:
  position_scale: 30.0
  position_coarse_weight: 0.5
  position_coarse_scale: 2.0
  orientation_scale: 5.0
  orientation_weight: 1.0
  orientation_coarse_weight: 0.5
  orientation_coarse_scale: 1.0
  # each reached waypoint keeps paying max_reward per step, so advancing never lowers the reward
  reached_credit: 1.0
algorithm: SAC
hyperparameters:
  gamma: 0.99
  learning_rate: 0.001
  buffer_size: 250000  # holds every transition: cloning reads all the guided ones
  learning_starts: 3300
  train_freq: 1        # per vector step (2 transitions with n_envs 2)
  gradient_steps: 2    # one gradient step per transition
  batch_size: 128
  tau: 0.005
  target_update_interval: 5
  ent_coef: auto_0.01  # the tuner is held while the actor clones: the coefficient stays 0.01
  policy_kwargs:
    net_arch: [256, 256]
total_steps: 120000
seed: 0
n_envs: 2
eval:
  every_steps: 20000
  episodes: 20
  seed: 10000
checkpoint_every_steps: 20000
her: false
# The servo (plus Gaussian noise 0.1) acts while num_timesteps < guide.steps, which is longer than
# the run: it acts for every step. The actor learns only by cloning the stored actions (one cloning
# step per gradient step); SAC's critic learns the tanh reward of that behaviour. bc_alpha and the
# other hand-over settings (GuideConfig) never apply in a run this long.
guide:
  steps: 150000
  noise: 0.1
  bc_learning_rate: 0.001
