"""Root of the at_suite exception hierarchy."""

from __future__ import annotations

__all__ = ["ATSuiteError", "ConfigError"]


class ATSuiteError(Exception):
    """Base class of every error at_suite raises on purpose."""


class ConfigError(ATSuiteError, ValueError):
    """An invalid argument or configuration value; the message starts with its name (``"name: what is wrong"``)."""

    @property
    def field(self) -> str:
        """The name the message starts with (the whole message when it has no ``name:``)."""
        return str(self).partition(":")[0]

    @property
    def detail(self) -> str:
        """The message after its name, to re-root it under another (a CLI option, say)."""
        head, sep, rest = str(self).partition(":")
        return rest.strip() if sep else head
