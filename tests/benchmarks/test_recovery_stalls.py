"""benchmarks/recovery_stalls.py: episodes finished from the servo's stalls."""

from __future__ import annotations

import json

import pytest


@pytest.mark.slow
def test_the_servo_from_its_stall_ends_as_its_whole_episode_does(load_benchmark, tmp_path, capsys):
    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs.gymnasium_env import make_gymnasium_env

    bench = load_benchmark("recovery_stalls")
    out = tmp_path / "stalls.json"
    kwargs = ["--env-kwarg", "n_waypoints=1", "--horizon", "60"]
    assert bench.main(["--policies", "servo", "--episodes", "4", "--seed", "7", "--margin", "0.5", "--steps", "3",
                       *kwargs, "--json", str(out)]) == 0
    record = json.loads(out.read_text())
    assert [s for s, _ in record["stalls"]] == [7, 8, 9, 10]  # joint 4 starts 0.44 rad from its limit
    env = make_gymnasium_env("WaypointReach", n_waypoints=1, horizon=60)
    servo, whole = ServoPolicy(env.observation_spec), []
    for seed in range(7, 11):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(servo.predict(obs)[0])
            done = terminated or truncated
        whole.append(bool(info["is_success"]))
    env.close()
    assert record["success"]["servo"] == whole
    again = tmp_path / "again.json"  # the saved stalls, with their search settings, and no new search
    assert bench.main(["--policies", "servo", "--stalls", str(out), "--json", str(again)]) == 0
    assert json.loads(again.read_text()) == record
    for clash in (["--seed", "7"], ["--episodes", "4"], ["--horizon", "40"], ["--env-kwarg", "n_waypoints=1"]):
        with pytest.raises(SystemExit) as e:  # a search setting beside --stalls would be ignored: refused instead
            bench.main(["--stalls", str(out), *clash])
        assert e.value.code == 2 and f"drop {clash[0]}" in capsys.readouterr().err


def test_saved_stalls_that_are_not_this_benchmarks_are_named(load_benchmark, tmp_path):
    bench = load_benchmark("recovery_stalls")
    path = tmp_path / "stalls.json"
    record = {"episodes": 4, "seed": 7, "margin": 0.5, "steps": 3, "env_kwargs": {}, "stalls": [[7, 12], [9, 30]],
              "sequence_done_at_stall": [1]}
    path.write_text(json.dumps(record))
    got = bench.read_stalls(path)
    assert [(s.seed, s.step, s.decided) for s in got["stalls"]] == [(7, 12, False), (9, 30, True)]
    path.write_text(json.dumps({k: v for k, v in record.items() if k != "margin"}))
    with pytest.raises(SystemExit, match="not a --json of this benchmark \\(field 'margin'\\)"):
        bench.read_stalls(path)
    path.write_text("{")
    with pytest.raises(SystemExit, match="cannot read it as JSON"):
        bench.read_stalls(path)


def test_a_push_is_added_for_its_steps_and_then_the_servo_acts_alone(load_benchmark):
    import numpy as np

    from at_suite.agents.servo import ServoPolicy
    from at_suite.envs.observation import waypoint_observation_spec

    bench = load_benchmark("recovery_stalls")
    spec = waypoint_observation_spec(7)
    servo = ServoPolicy(spec)
    obs = np.zeros(spec.size, dtype=np.float32)
    direction = np.array([1.0, 0, 0, 0, 0, 0])
    push = bench.PushThenServo(servo, direction, 0.5, 2)
    acts = [push.predict(obs)[0] for _ in range(3)]
    assert acts[0][0] == acts[1][0] == 0.5 and np.array_equal(acts[2], servo.action(obs).astype(np.float32))
