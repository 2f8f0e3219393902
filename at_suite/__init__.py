"""at_suite: affordance templates executed by a robot arm in robosuite.

``import at_suite`` registers the environments with robosuite (``robosuite.make("BallValve", ...)``)
and with gymnasium (``gymnasium.make("at_suite/BallValve-v0")``).
"""

from __future__ import annotations

import logging as _logging

__version__ = "0.1.0"

# robosuite logs set-up advice at import (private macro file, optional robot models, mink IK) that
# does not apply to at_suite: keep it out of our users' consoles.
_logging.disable(_logging.WARNING)
try:
    import robosuite as _robosuite  # noqa: F401
finally:
    _logging.disable(_logging.NOTSET)
# robosuite also logs every controller-config load at INFO; keep its warnings and errors
_logging.getLogger("robosuite_logs").setLevel(_logging.WARNING)

from .errors import ATSuiteError  # noqa: E402
from .envs import ENVS, gym_id, register_gymnasium  # noqa: E402

register_gymnasium()

__all__ = ["ENVS", "ATSuiteError", "gym_id", "__version__"]
