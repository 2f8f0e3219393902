"""Sweeps on Ray: evaluation cells as Ray tasks and training trials as Ray Tune trials (``at-suite sweep``).

:mod:`.spec` parses a sweep spec (YAML) into frozen dataclasses; :mod:`.cells` runs its evaluation cells
(one Ray task per cell or seed chunk) and writes each cell's record under the output directory;
:mod:`.report` merges the records into ``sweep.json`` and ``sweep.md``; :mod:`.trials` runs its training
trials with Ray Tune, each calling :func:`at_suite.agents.training.train`.

Ray is an optional extra (``pip install at_suite[distributed]``): nothing outside this package imports
it, and this package imports it only when a sweep runs (:func:`require_ray`), so parsing a spec and
reading a sweep directory need no Ray.
"""

from __future__ import annotations

from ..errors import ATSuiteError

__all__ = ["RayMissingError", "require_ray", "INSTALL_HINT"]

INSTALL_HINT = "pip install 'at_suite[distributed]'"
"""How to install what sweeps need."""


class RayMissingError(ATSuiteError, ImportError):
    """Ray (or Ray Tune) is not installed."""


def require_ray(tune: bool = False):
    """The ``ray`` module (with ``tune``: ``ray.tune``), or :class:`RayMissingError` saying how to install it."""
    try:
        import ray

        if tune:
            from ray import tune as ray_tune

            return ray_tune
    except ImportError as e:
        raise RayMissingError(f"sweeps need Ray ({e}); install it with {INSTALL_HINT}") from None
    return ray
