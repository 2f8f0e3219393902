"""CoreMixin on an env with no arm (robosuite's MujocoEnv, as a Navigation task would use it): argument
checks, seeding, success latching, termination and truncation, the gymnasium adapter."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from robosuite.environments.base import REGISTERED_ENVS, MujocoEnv
from robosuite.models.arenas import EmptyArena
from robosuite.models.tasks import Task

from at_suite.envs import OBS_KEY, CoreMixin, EnvConfigError, ObservationSpec
from at_suite.envs.core import unregister
from at_suite.envs.gymnasium_env import GymnasiumEnv


class _NoArmProbe(CoreMixin, MujocoEnv):
    """An empty arena; the observation is a draw from ``self.rng`` at reset and the step count; the task
    succeeds at step ``success_step`` and fails from ``fail_step`` on (success must latch)."""

    DEFAULT_HORIZON = 10

    def __init__(self, *, success_step: int = 3, fail_step: int = 5, **kwargs):
        if success_step < 1:
            raise EnvConfigError(f"success_step: expected >= 1, got {success_step}")
        self.success_step, self.fail_step = success_step, fail_step
        super().__init__(has_offscreen_renderer=False, **kwargs)

    def _load_model(self) -> None:
        super()._load_model()
        self.model = Task(mujoco_arena=EmptyArena(), mujoco_robots=[], mujoco_objects=[])

    def _reset_internal(self) -> None:
        super()._reset_internal()
        self.draw = float(self.rng.uniform())

    @property
    def action_spec(self):
        return -np.ones(1), np.ones(1)

    def _pre_action(self, action, policy_step=False) -> None:
        pass

    @property
    def observation_spec_flat(self) -> ObservationSpec:
        return ObservationSpec((("progress", 1), ("gripper_error", 1)))

    def _get_observations(self, force_update: bool = False) -> OrderedDict:
        return OrderedDict({OBS_KEY: np.array([self.timestep / self.horizon, self.draw])})

    def _step_task(self, action):
        return float(self.timestep), {"step": self.timestep}

    def _check_success(self) -> bool:
        return self.success_step <= self.timestep < self.fail_step


unregister(_NoArmProbe)


def test_intermediate_classes_are_not_registered_with_robosuite():
    assert not {"_NoArmProbe", "ArmEnv", "WaypointEnv", "CoreMixin"} & set(REGISTERED_ENVS)


def test_check_arguments_runs_the_constructor_checks_only():
    _NoArmProbe.check_arguments({"success_step": 2, "horizon": 4, "control_freq": 10})
    with pytest.raises(EnvConfigError, match=r"^success_step\b"):
        _NoArmProbe.check_arguments({"success_step": 0})
    with pytest.raises(EnvConfigError, match=r"^robots: unknown argument of _NoArmProbe"):
        _NoArmProbe.check_arguments({"robots": "Panda"})  # MujocoEnv takes no robots
    with pytest.raises(EnvConfigError, match=r"^use_camera_obs\b"):
        _NoArmProbe.check_arguments({"use_camera_obs": True})


@pytest.mark.parametrize("terminate_on_success", [False, True])
def test_success_latches_and_the_horizon_only_truncates(terminate_on_success):
    env = _NoArmProbe(terminate_on_success=terminate_on_success)
    env.reset(seed=0)
    infos = []
    done = False
    while not done:
        _, reward, done, info = env.step(np.zeros(1))
        assert reward == info["step"]
        infos.append(info)
    assert [i["is_success"] for i in infos[:2]] == [False, False]
    if terminate_on_success:
        assert len(infos) == 3 and infos[-1]["terminated"] and not infos[-1]["truncated"]
    else:
        assert len(infos) == env.horizon
        assert all(i["is_success"] for i in infos[2:])  # latched past fail_step
        assert infos[-1]["truncated"] and not any(i["terminated"] for i in infos)
    env.close()


def test_reset_seed_reseeds_the_envs_generator_in_place():
    env = _NoArmProbe()
    rng = env.rng
    first = env.reset(seed=7)[OBS_KEY][1]
    env.reset()
    assert env.reset(seed=7)[OBS_KEY][1] == first and env.rng is rng
    env.close()


def test_gymnasium_adapter_on_an_env_without_an_arm():
    gym_env = GymnasiumEnv(_NoArmProbe())
    assert gym_env.env_name == "_NoArmProbe"
    check_env(gym_env, skip_render_check=True)
    obs, info = gym_env.reset(seed=1)
    assert info == {"is_success": False} and obs.dtype == np.float32
    gym_env.close()


def test_evaluate_runs_on_an_env_without_waypoints():
    from at_suite.agents.evaluation import evaluate

    class ZeroPolicy:
        def predict(self, obs, deterministic=True):
            return np.zeros(1, dtype=np.float32), None

    gym_env = GymnasiumEnv(_NoArmProbe(terminate_on_success=True))
    result = evaluate(gym_env, ZeroPolicy(), episodes=2, seed=0, policy_name="zero", progress=False)
    d = result.to_dict()
    assert (d["env"], d["template"], d["action"]) == ("_NoArmProbe", None, None)
    assert d["success_rate"] == 1.0 and [e["waypoint_labels"] for e in d["per_episode"]] == [[], []]
    assert all(e["n_waypoints"] == 0 and np.isnan(e["final_position_error"]) for e in d["per_episode"])
    gym_env.close()
