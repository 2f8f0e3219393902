"""Push under random actions and drift: a long random run never raises, and every step whose disc lies
outside the object space says so in ``info["disc_outside_object_space"]``, with the env usable after it."""

from __future__ import annotations

import numpy as np
import pytest

from at_suite.envs import OBS_KEY
from at_suite.envs.gymnasium_env import make_gymnasium_env
from at_suite.envs.manipulation.push import Push
from at_suite.tasks.push import START_OUTSIDE, encode_action, in_rect

SOAK_STEPS = 500
SOAK_SEED = 500


def _truly_outside(info: dict, object_space) -> bool:
    """Our own check: the disc's true centre (``info`` disc_x, disc_y) outside the object space."""
    return not bool(in_rect((info["disc_x"], info["disc_y"]), object_space))


@pytest.mark.slow
def test_random_soak_never_raises_and_reports_every_disc_outside_the_object_space():
    env = make_gymnasium_env("Push")
    try:
        inner = env.unwrapped.robosuite_env
        space = inner.geometry.object_space
        env.action_space.seed(SOAK_SEED)
        episode = 0
        obs, info = env.reset(seed=SOAK_SEED)
        assert info["disc_outside_object_space"] is _truly_outside(info, space) is False  # reset places it inside
        outside_at, executed, invalid = [], 0, 0
        for t in range(SOAK_STEPS):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert obs in env.observation_space and np.isfinite(reward)
            np.testing.assert_allclose((info["disc_x"], info["disc_y"]), inner.disc_position())
            outside = _truly_outside(info, space)
            assert info["disc_outside_object_space"] is outside, (t, info["disc_x"], info["disc_y"])
            if outside:
                outside_at.append(t)
            invalid += info["invalid_action"] is not None
            executed += info["invalid_action"] is None
            if terminated or truncated:
                episode += 1
                obs, info = env.reset(seed=SOAK_SEED + episode)
                assert info["disc_outside_object_space"] is _truly_outside(info, space) is False
        if outside_at and outside_at[-1] == SOAK_STEPS - 1 and not (terminated or truncated):
            env.step(env.action_space.sample())  # usable after the last report too
        assert executed > 0 and invalid > 0, (executed, invalid)  # both paths ran
        assert episode >= SOAK_STEPS // inner.horizon  # episodes ended and reset
    finally:
        env.close()


@pytest.fixture(scope="module")
def env():
    e = Push()
    yield e
    e.close()


def _place_disc(env: Push, xy) -> None:
    """Put the disc's centre at base-frame ``xy`` at its current height, at rest, without observing it."""
    q = env.sim.data.get_joint_qpos(env._disc_joint).copy()
    q[:3] = env.to_world(np.array([xy[0], xy[1], env.to_base(q[:3])[2]]))
    env.sim.data.set_joint_qpos(env._disc_joint, q)
    env.sim.data.set_joint_qvel(env._disc_joint, np.zeros(6))
    env.sim.forward()


def test_a_disc_pushed_out_of_the_object_space_is_reported_and_the_env_stays_usable(env):
    """The observed position lags the true one by 5 cm across the push (a stale camera estimate): the
    push along +x, planned from where the disc was seen, hits it off-centre and deflects it over the
    object space's +y border."""
    (_, _), (_, y_hi) = env.geometry.object_space
    env.reset(seed=0)
    seen = np.array([0.50, y_hi - 0.05])
    _place_disc(env, seen)
    env._observe()  # seen there (no noise by default) ...
    _place_disc(env, seen + [0.0, 0.05])  # ... but it is on the border
    obs, reward, done, info = env.step(encode_action(0.0, 0.12, env.geometry))
    assert info["invalid_action"] is None and info["push_completed"]  # a valid push, from the observation
    assert info["disc_y"] > y_hi + 0.01, info["disc_y"]
    assert info["disc_outside_object_space"] is True and env.disc_outside_object_space()
    np.testing.assert_allclose(obs[OBS_KEY][:2], env.disc_position())  # the next plan starts from there
    assert np.isfinite(reward) and not done

    # usable after it: the push back is not executed (its start point, behind the disc, is past the
    # workspace's border) and says why; a reset places the disc inside again
    obs, reward, done, info = env.step(encode_action(1.5 * np.pi, 0.06, env.geometry))  # along -y
    assert info["invalid_action"] == START_OUTSIDE and info["control_steps"] == 0
    assert info["disc_outside_object_space"] is True and np.isfinite(reward) and not done
    env.reset(seed=1)
    assert env.reset_info()["disc_outside_object_space"] is False
    obs, reward, done, info = env.step(encode_action(0.0, 0.02, env.geometry))
    assert info["invalid_action"] is None and info["control_steps"] > 0
