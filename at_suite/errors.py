"""Root of the at_suite exception hierarchy."""

from __future__ import annotations

__all__ = ["ATSuiteError", "ConfigError"]


class ATSuiteError(Exception):
    """Base class of every error at_suite raises on purpose."""


class ConfigError(ATSuiteError, ValueError):
    """An invalid argument or configuration value; the message starts with its name."""
