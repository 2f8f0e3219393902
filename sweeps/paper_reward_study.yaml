# The seed paper's reward study (benchmarks/paper_reward_study.py's VARIANTS) x 3 seeds as Ray Tune
# trials: configs/paper_reward_study.yaml with each variant's reward and the tolerances that count as
# success (the paper's rewards are written for one waypoint: no reached-waypoint credit; 10 m:
# position never blocks success).
#   at-suite sweep sweeps/paper_reward_study.yaml --out runs/sweeps/paper_reward_study [--address auto]
train:
  config: ../configs/paper_reward_study.yaml
  seeds: [0, 1, 2]
  num_cpus: 2   # each trial steps n_envs: 2 env workers
  trials:
    - name: eq10
      overrides:
        reward: {position_scale: 20.0, position_weight: 0.5, gripper_scale: 75.0, gripper_weight: 0.5,
                 orientation_scale: 5.0, orientation_weight: 0.0, reached_credit: 0.0}
        env_kwargs: {orientation_tolerance: null}
    - name: eq11
      overrides:
        reward: {position_scale: 10.0, position_weight: 1.0, gripper_scale: 75.0, gripper_weight: 0.25,
                 orientation_scale: 5.0, orientation_weight: 0.0, reached_credit: 0.0}
        env_kwargs: {orientation_tolerance: null}
    - name: gripper_only
      overrides:
        reward: {position_scale: 10.0, position_weight: 0.0, gripper_scale: 75.0, gripper_weight: 1.0,
                 orientation_scale: 5.0, orientation_weight: 0.0, reached_credit: 0.0}
        env_kwargs: {position_tolerance: 10.0, orientation_tolerance: null}
    - name: position_only
      overrides:
        reward: {position_scale: 20.0, position_weight: 1.0, gripper_scale: 75.0, gripper_weight: 0.0,
                 orientation_scale: 5.0, orientation_weight: 0.0, reached_credit: 0.0}
        env_kwargs: {orientation_tolerance: null, gripper_tolerance: null}
    - name: orientation_only
      overrides:
        reward: {position_scale: 10.0, position_weight: 0.0, gripper_scale: 75.0, gripper_weight: 0.0,
                 orientation_scale: 5.0, orientation_weight: 1.0, reached_credit: 0.0}
        env_kwargs: {position_tolerance: 10.0, gripper_tolerance: null}
