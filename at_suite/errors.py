"""Root of the at_suite exception hierarchy."""

from __future__ import annotations

__all__ = ["ATSuiteError"]


class ATSuiteError(Exception):
    """Base class of every error at_suite raises on purpose."""
