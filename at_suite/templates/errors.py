"""Errors raised while loading, validating and using affordance templates.

Every problem is a :class:`TemplateError` with

* ``path``: where in the document the problem is, in dotted/bracket form
  (``actions.grasp_turn.waypoints[2].origin.quat``; ``""`` for the whole document),
* ``problem``: what is wrong, one line,
* ``source``: the file the template came from, or ``None``.

``str(error) == f"{path}: {problem}"`` (just ``problem`` when ``path`` is empty).
When validation finds several problems they are raised together as one
:class:`TemplateValidationError` whose ``errors`` lists them; its ``path``/``problem``
are the first problem's and its message has one line per problem.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from at_suite.errors import ATSuiteError

__all__ = [
    "ATSuiteError",
    "TemplateError",
    "TemplateValidationError",
    "UnknownNameError",
    "UnknownActionError",
    "UnknownObjectError",
    "format_path",
]


def format_path(parts: Iterable[str | int]) -> str:
    """``["actions", "grasp", "waypoints", 2, "quat"]`` -> ``"actions.grasp.waypoints[2].quat"``."""
    out = ""
    for part in parts:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            text = str(part)
            if text == "" or any(c in text for c in ".[]\"' \t\n"):
                out += "[" + _quote(text) + "]"
            else:
                out += ("." if out else "") + text
    return out


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


class TemplateError(ATSuiteError, ValueError):
    """A problem with an affordance template, located by ``path``."""

    def __init__(self, path: str = "", problem: str = "", source: str | None = None):
        self.path = str(path)
        self.problem = str(problem)
        self.source = None if source is None else str(source)
        super().__init__(self.path, self.problem)

    def __str__(self) -> str:
        return f"{self.path}: {self.problem}" if self.path else self.problem

    def __repr__(self) -> str:
        return f"{type(self).__name__}(path={self.path!r}, problem={self.problem!r}, source={self.source!r})"

    def __reduce__(self):
        return (type(self), (self.path, self.problem, self.source), self.__dict__.copy())

    def with_source(self, source: str | None) -> "TemplateError":
        """Set ``source`` (on this error and any it groups) and return self."""
        self.source = None if source is None else str(source)
        return self

    def lines(self) -> list[str]:
        """One ``path: problem`` line per problem."""
        return [str(self)]


class TemplateValidationError(TemplateError):
    """Several template problems at once; ``errors`` holds each as a :class:`TemplateError`."""

    def __init__(self, errors: Sequence[TemplateError], source: str | None = None):
        self.errors: list[TemplateError] = list(errors)
        if not self.errors:
            raise ValueError("TemplateValidationError needs at least one error")
        first = self.errors[0]
        if source is None:
            source = first.source
        super().__init__(first.path, first.problem, source)
        if source is not None:
            for e in self.errors:
                e.source = str(source)

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)

    def __reduce__(self):
        return (type(self), (self.errors, self.source), {})

    def with_source(self, source: str | None) -> "TemplateValidationError":
        super().with_source(source)
        for e in self.errors:
            e.with_source(source)
        return self

    def lines(self) -> list[str]:
        return [str(e) for e in self.errors]


class UnknownNameError(TemplateError, KeyError):
    """A name the template does not define; ``available`` holds the names it does.

    Subclasses say what kind of name (:attr:`kind`) and how the message lists the others
    (:attr:`listing`): ``unknown <kind> 'x' in template 't'; <listing>: a, b``.
    """

    kind = "name"
    listing = "available names"

    def __init__(self, name: str, available: Sequence[str] = (), template: str | None = None,
                 source: str | None = None):
        self.name = name
        self.available = tuple(available)
        self.template = template
        where = f" in template {template!r}" if template else ""
        names = ", ".join(self.available) if self.available else "(none)"
        super().__init__("", f"unknown {self.kind} {name!r}{where}; {self.listing}: {names}", source)

    def __reduce__(self):
        return (type(self), (self.name, self.available, self.template, self.source), {})


class UnknownActionError(UnknownNameError):
    """``template.action(name)`` with a name the template does not define."""

    kind = "action"
    listing = "available actions"


class UnknownObjectError(UnknownNameError):
    """``template.object_pose(name)`` with a name the template does not define."""

    kind = "object"
    listing = "objects"
