"""Stock robosuite envs as the benchmarks compare against them (no rendering, OSC_POSE default, 20 Hz)."""

from __future__ import annotations

from typing import Any


def make_stock_env(name: str, robot: str, seed: int = 0, **kwargs: Any):
    """A robosuite env with the settings every at_suite benchmark uses for its baseline."""
    import robosuite

    return robosuite.make(name, robots=robot, has_renderer=False, has_offscreen_renderer=False,
                          use_camera_obs=False, control_freq=20, hard_reset=False, seed=seed, **kwargs)
