# Every shipped template action (benchmarks/template_success.py's TASKS) x {servo, the shipped agent, clone, rl}
# x 100 seeds: the success table of docs/results.md.
#   at-suite sweep sweeps/templates.yaml --out runs/sweeps/templates [--address auto]
# Each cell is the same as `at-suite evaluate --env ENV [--template T --action A] --model POLICY
# --seed 100 --episodes 100`; 25 episodes per Ray task.
evaluate:
  seeds: {start: 100, episodes: 100}
  chunk: 25
  num_cpus: 1
  max_retries: 2
  cells:
    # the agent's training task itself: WaypointReach on its defaults (3 random waypoints)
    - {env: WaypointReach, env_kwargs: {n_waypoints: 3}, policy: [servo, agent, clone, rl]}
    - {template: ball_valve, action: [push_turn, grasp_turn], policy: [servo, agent, clone, rl]}
    - {template: door, action: unlock_and_open, policy: [servo, agent, clone, rl]}
