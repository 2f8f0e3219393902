"""The step refuses a bad action (non-finite, wrong size) before it touches the simulation, and the
episode goes on: with robosuite's controller or the fast path, directly or through the gymnasium adapter."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.agents import ServoPolicy
from at_suite.envs import OBS_KEY, ActionError, WaypointReach
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.errors import ATSuiteError


def _state(env) -> tuple:
    """Everything a step changes: the physics state, the step count and time, the sequencer's place."""
    return (env.sim.get_state().flatten().copy(), env.timestep, env.cur_time, env.sequencer.index,
            env.sequencer.reached, env.done)


def test_action_error_is_a_value_error_of_the_hierarchy():
    assert issubclass(ActionError, ATSuiteError) and issubclass(ActionError, ValueError)


@pytest.mark.parametrize("fast_control", [True, False])
@pytest.mark.parametrize("bad,message", [
    ({3: np.nan}, r"action: non-finite value at index 3 \(nan\); the step was not taken"),
    ({0: np.inf, 6: -np.inf}, r"action: non-finite value at indices 0, 6 \(inf, -inf\); the step was not taken"),
], ids=["nan", "infs"])
def test_non_finite_action_is_refused_before_the_simulation(fast_control, bad, message):
    env = WaypointReach(n_waypoints=1, fast_control=fast_control)
    env.reset(seed=0)
    env.step(np.full(7, 0.1))
    before = _state(env)
    action = np.zeros(7)
    for i, v in bad.items():
        action[i] = v
    with pytest.raises(ActionError, match=rf"^{message}$"):
        env.step(action)
    after = _state(env)
    assert np.array_equal(before[0], after[0]) and before[1:] == after[1:]
    env.step(np.zeros(7))  # the episode goes on
    assert env.timestep == before[1] + 1


@pytest.mark.parametrize("action,message", [
    (np.zeros(6), r"action: expected 7 values, got shape \(6,\)"),
    (np.zeros((1, 7)), r"action: expected 7 values, got shape \(1, 7\)"),
    (["a"] * 7, r"action: expected 7 numbers, got \['a', 'a', 'a', 'a', 'a', 'a', 'a'\]"),
], ids=["short", "2d", "strings"])
def test_action_of_the_wrong_size_is_refused_before_the_simulation(action, message):
    env = WaypointReach(n_waypoints=1)
    env.reset(seed=0)
    before = _state(env)
    with pytest.raises(ActionError, match=rf"^{message}$"):
        env.step(action)
    after = _state(env)
    assert np.array_equal(before[0], after[0]) and before[1:] == after[1:]


def test_gymnasium_adapter_refuses_a_non_finite_action():
    env = make_gymnasium_env("WaypointReach", n_waypoints=1)
    obs, _ = env.reset(seed=0)
    action = np.zeros(7, dtype=np.float32)
    action[1] = np.nan
    with pytest.raises(ActionError, match=r"^action: non-finite value at index 1 \(nan\)"):
        env.step(action)
    assert env.robosuite_env.timestep == 0
    obs2, *_ = env.step(np.zeros(7, dtype=np.float32))
    assert np.all(np.isfinite(obs2))


def _servo_episode(nan_steps: frozenset[int]) -> tuple[list[np.ndarray], dict, int]:
    """A servo episode of WaypointReach (seed 0); before each step in ``nan_steps`` a NaN action is
    tried (and refused). The observations, the last info and the number of refusals."""
    env = WaypointReach(n_waypoints=3, horizon=300, terminate_on_success=True)
    obs = env.reset(seed=0)
    policy = ServoPolicy(env.observation_spec_flat)
    observations, refused, info = [obs[OBS_KEY].copy()], 0, {}
    for step in range(env.horizon):
        if step in nan_steps:
            bad = policy.action(obs[OBS_KEY])
            bad[step % 7] = np.nan
            with pytest.raises(ActionError):
                env.step(bad)
            refused += 1
        obs, _, done, info = env.step(policy.action(obs[OBS_KEY]))
        observations.append(obs[OBS_KEY].copy())
        if done:
            break
    return observations, info, refused


@pytest.mark.slow
def test_servo_episode_with_nan_actions_reaches_every_waypoint_untouched():
    clean, clean_info, _ = _servo_episode(frozenset())
    spoiled, info, refused = _servo_episode(frozenset({5, 40, 41, 90}))
    assert refused == 4
    assert info["waypoints_reached"] == info["n_waypoints"] == 3 and info["is_success"]
    assert clean_info["waypoints_reached"] == 3
    # the refused actions left nothing behind: the same observations, bit for bit
    assert len(spoiled) == len(clean) and all(np.array_equal(a, b) for a, b in zip(clean, spoiled))
