"""at_suite: affordance templates executed by a robot arm in robosuite.

``import at_suite`` registers the environments with robosuite (``robosuite.make("BallValve", ...)``)
and with gymnasium (``gymnasium.make("at_suite/BallValve-v0")``).
"""

from __future__ import annotations

import logging as _logging

__version__ = "0.1.0"

# robosuite logs set-up advice (private macro file, optional robot models) at import: not ours to show.
_logging.getLogger("robosuite_logs").setLevel(_logging.ERROR)

from .errors import ATSuiteError  # noqa: E402
from .envs import ENVS, gym_id, register_gymnasium  # noqa: E402

register_gymnasium()

__all__ = ["ENVS", "ATSuiteError", "gym_id", "__version__"]
