"""Flat observation layouts: 'full' and 'relative' hold the same components, in the declared order."""

from __future__ import annotations

import numpy as np
import pytest

import at_suite  # noqa: F401
from at_suite.envs import BallValve, WaypointReach


@pytest.mark.parametrize("layout", ["full", "relative"])
def test_flat_observation_is_the_declared_components_in_order(layout):
    env = WaypointReach(observation=layout, n_waypoints=2)
    obs = env.reset(seed=3)
    spec = env.observation_spec_flat
    np.testing.assert_array_equal(obs["at-state"], np.concatenate([obs[name] for name, _ in spec.components]))
    assert obs["at-state"].shape == (spec.size,)


def test_relative_layout_leaves_out_absolute_poses():
    names = [n for n, _ in WaypointReach(observation="relative").observation_spec_flat.components]
    assert names == ["joint_pos", "joint_vel", "gripper_qpos", "target_gripper", "pos_error", "rot_error",
                     "gripper_error", "progress"]
    full = [n for n, _ in WaypointReach().observation_spec_flat.components]
    assert set(names) < set(full) and {"eef_pos", "target_pos", "eef_rot6d", "target_rot6d"} <= set(full) - set(names)


def test_moving_the_target_changes_only_the_error_components():
    """A target 5 cm away along x: the relative observation changes in pos_error alone."""
    import dataclasses

    from at_suite.sequencer import WaypointSequencer

    env = BallValve(observation="relative")
    env.reset(seed=0)
    spec = env.observation_spec_flat.slices()
    before = env._get_observations()["at-state"]
    moved = [dataclasses.replace(env.targets[0], position=env.targets[0].position + np.array([0.05, 0.0, 0.0])),
             *env.targets[1:]]
    env.sequencer = WaypointSequencer(moved)
    after = env._get_observations()["at-state"]
    changed = {name for name, sl in spec.items() if not np.allclose(before[sl], after[sl])}
    assert changed == {"pos_error"}
    np.testing.assert_allclose(after[spec["pos_error"]] - before[spec["pos_error"]], [0.5, 0.0, 0.0], atol=1e-9)


def test_a_spec_carries_the_bounds_of_its_own_components():
    from at_suite.envs import EnvConfigError, ObservationSpec

    spec = ObservationSpec((("lidar", 3), ("progress", 1)), bounds_of={"lidar": (0.0, 10.0)})
    low, high = spec.bounds()
    assert low.tolist() == [0.0, 0.0, 0.0, 0.0] and high.tolist() == [10.0, 10.0, 10.0, 1.0]
    assert spec == ObservationSpec((("lidar", 3), ("progress", 1)), bounds_of={"lidar": (-1.0, 1.0)})
    with pytest.raises(EnvConfigError, match=r"^bounds_of: no bounds for the observation component\(s\) lidar$"):
        ObservationSpec((("lidar", 3),))
