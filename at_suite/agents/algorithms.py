"""The learning algorithms a training config may name, and their stable-baselines3 classes."""

from __future__ import annotations

from ..errors import ConfigError

__all__ = ["ALGORITHMS", "OFF_POLICY", "algorithm_name", "algorithm_class"]

ALGORITHMS = ("SAC", "TD3", "PPO", "TRPO")
"""Algorithm names, upper case (configs and model metadata may use any case)."""

OFF_POLICY = ("SAC", "TD3")
"""The algorithms that learn from a replay buffer."""


def algorithm_name(name: object) -> str:
    """The canonical (upper-case) name of an algorithm; :class:`~at_suite.errors.ConfigError` if unknown."""
    if not isinstance(name, str) or name.upper() not in ALGORITHMS:
        raise ConfigError(f"algorithm: unknown {name!r}; choose one of {', '.join(ALGORITHMS)}")
    return name.upper()


def algorithm_class(name: str) -> type:
    """The stable-baselines3 (or sb3-contrib) class of an algorithm name, any case.

    Raises :class:`~at_suite.errors.ConfigError` (``algorithm: ...``) for an unknown name, or for TRPO
    without sb3-contrib installed.
    """
    key = algorithm_name(name)
    if key == "TRPO":
        try:
            from sb3_contrib import TRPO
        except ImportError:
            raise ConfigError("algorithm: TRPO needs sb3-contrib (pip install 'at_suite[trpo]')") from None
        return TRPO
    import stable_baselines3

    return getattr(stable_baselines3, key)
