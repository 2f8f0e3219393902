"""Pure task logic of the ported tasks: geometry, validity, rewards and resets, with no simulator.

:mod:`at_suite.tasks.push` holds the Push task (a disc pushed to a target by a (θ, l) push
primitive); the robosuite environment builds on it.
"""

from __future__ import annotations

from .push import (
    DISC_END_OUTSIDE,
    START_OUTSIDE,
    PushActionError,
    PushConfigError,
    PushGeometry,
    PushPlan,
    PushSamplingError,
    decode_action,
    disc_end_point,
    encode_action,
    in_rect,
    invalid_reason,
    optimal_action,
    plan_push,
    push_points,
    push_reward,
    reached,
    sample_disc,
)

__all__ = [
    "DISC_END_OUTSIDE",
    "START_OUTSIDE",
    "PushActionError",
    "PushConfigError",
    "PushGeometry",
    "PushPlan",
    "PushSamplingError",
    "decode_action",
    "disc_end_point",
    "encode_action",
    "in_rect",
    "invalid_reason",
    "optimal_action",
    "plan_push",
    "push_points",
    "push_reward",
    "reached",
    "sample_disc",
]
