"""Arm control: a fast path replicating robosuite's OSC_POSE with less per-substep overhead
(:class:`FastArmControl`), and the null-space posture solver (:class:`PostureSolver`)."""

from at_suite.controllers.fast_osc import (
    FastArmControl,
    FastControlUnsupported,
    install_fast_control,
    supports_fast_control,
    unsupported_reason,
)
from at_suite.controllers.posture import PostureSolver

__all__ = [
    "FastArmControl",
    "FastControlUnsupported",
    "PostureSolver",
    "install_fast_control",
    "supports_fast_control",
    "unsupported_reason",
]
