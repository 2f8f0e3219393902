"""A template action in an arm env: the template chosen for the env, and the operator's placement
error applied when the action is resolved at its anchor body (shared by every task that runs one)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ... import geometry as geo
from ...templates import AffordanceTemplate, load
from ..arguments import EnvConfigError, check_non_negative

__all__ = ["load_template_action", "AnchorError", "object_bodies", "object_body_names", "check_anchor",
           "check_placement_noise", "sample_placement_error", "BodyBindingError", "BodyPoseError", "check_bodies",
           "check_body_tolerance", "body_pose_error", "DEFAULT_BODY_TOLERANCE"]

DEFAULT_BODY_TOLERANCE = (0.01, float(np.deg2rad(3.0)))
"""How far (position m, angle rad) a bound body's pose at reset may be from its object's frame: 1 cm, 3 deg."""


def load_template_action(env_name: str, template: str | Path | Mapping | AffordanceTemplate | None,
                         action: str | None) -> tuple[AffordanceTemplate | None, str | None]:
    """The loaded template and the name of its chosen action (default: its first); ``(None, action)``
    without a template. :class:`EnvConfigError` when the template is written for another env; the
    loader's errors for a bad template or action."""
    if template is None:
        return None, action
    loaded = load(template)
    if loaded.env != env_name:
        raise EnvConfigError(f"template: '{loaded.name}' is written for env '{loaded.env}', not '{env_name}'")
    return loaded, loaded.action(action if action is not None else loaded.action_names[0]).name


class AnchorError(EnvConfigError):
    """A template's anchor is not a body of the env's scene; names the anchor (:attr:`anchor`), the
    template and the env, and lists the task objects' bodies (:attr:`bodies`)."""

    def __init__(self, anchor: str, template: str, env_name: str, bodies: tuple[str, ...]) -> None:
        self.anchor, self.template, self.env_name, self.bodies = anchor, template, env_name, tuple(bodies)
        super().__init__(f"template: anchor {anchor!r} of template '{template}' is not a body of {env_name}; "
                         f"its objects' bodies: {', '.join(self.bodies) or '(none)'}")

    def __reduce__(self):
        return (type(self), (self.anchor, self.template, self.env_name, self.bodies))


def object_bodies(model: Any) -> tuple[str, ...]:
    """Names of the bodies of the task's objects (``model.mujoco_objects``: each object's root body and
    the bodies below it, in document order): the bodies a template is meant to anchor to. The robot's,
    the table's and the arena's bodies are not among them."""
    return tuple(name for obj in model.mujoco_objects for name in object_body_names(obj))


def object_body_names(obj: Any) -> tuple[str, ...]:
    """Names of one robosuite object's bodies: its root body first, then the bodies below it."""
    return tuple(b.get("name") for b in obj.get_obj().iter("body") if b.get("name"))


def check_anchor(template: AffordanceTemplate | None, model: Any, env_name: str) -> None:
    """:class:`AnchorError` unless the template's anchor is a body of ``model`` (robosuite's task model;
    called when the model is built, before the simulation), listing the task objects' bodies
    (:func:`object_bodies`)."""
    if template is None:
        return
    if template.anchor in {b.get("name") for b in model.worldbody.iter("body")}:
        return
    raise AnchorError(template.anchor, template.name, env_name, object_bodies(model))


def check_placement_noise(placement_noise: Any) -> tuple[float, float]:
    """``(position m, yaw rad)`` standard deviations, finite and >= 0, else :class:`EnvConfigError`."""
    expected = f"placement_noise: expected finite (position m >= 0, yaw rad >= 0), got {placement_noise!r}"
    try:
        pos_sigma, yaw_sigma = placement_noise
        return check_non_negative("placement_noise", pos_sigma), check_non_negative("placement_noise", yaw_sigma)
    except (TypeError, ValueError):  # not a pair, or an EnvConfigError (a ValueError) on either value
        raise EnvConfigError(expected) from None


def sample_placement_error(rng: np.random.Generator, placement_noise: tuple[float, float]) -> np.ndarray:
    """An operator's error in placing a template's root: a 4x4 pose, x/y shift and yaw drawn from ``rng``
    (the identity, and no draw, when the noise is zero)."""
    pos_sigma, yaw_sigma = placement_noise
    if pos_sigma == 0 and yaw_sigma == 0:
        return np.eye(4)
    dxy = rng.normal(0.0, pos_sigma, size=2)
    yaw = rng.normal(0.0, yaw_sigma)
    return geo.make_pose([dxy[0], dxy[1], 0.0], geo.rpy_to_quat([0.0, 0.0, yaw]))


class BodyBindingError(EnvConfigError):
    """A template object is bound to a body that is not in the env's scene; names the object
    (:attr:`object_name`), the body (:attr:`body`), the template and the env, and lists the task objects'
    bodies (:attr:`bodies`)."""

    def __init__(self, object_name: str, body: str, template: str, env_name: str, bodies: tuple[str, ...]) -> None:
        self.object_name, self.body, self.template, self.env_name = object_name, body, template, env_name
        self.bodies = tuple(bodies)
        super().__init__(f"template: object {object_name!r} of template '{template}' is bound to body {body!r}, "
                         f"not a body of {env_name}; its objects' bodies: {', '.join(self.bodies) or '(none)'}")

    def __reduce__(self):
        return (type(self), (self.object_name, self.body, self.template, self.env_name, self.bodies))


class BodyPoseError(EnvConfigError):
    """A bound body's pose at reset disagrees with its object's frame in the template's frame tree (both
    relative to the anchor) beyond the tolerance; names the object and the body, with the distance (m) and
    angle (rad) between them."""

    def __init__(self, object_name: str, body: str, template: str, distance: float, angle: float,
                 tolerance: tuple[float, float]) -> None:
        self.object_name, self.body, self.template = object_name, body, template
        self.distance, self.angle, self.tolerance = float(distance), float(angle), tuple(tolerance)
        super().__init__(
            f"template: object {object_name!r} of template '{template}' and its body {body!r} disagree at reset: "
            f"the body is {100 * self.distance:.1f} cm and {np.rad2deg(self.angle):.1f} deg from the object's "
            f"frame (tolerance {100 * self.tolerance[0]:g} cm, {np.rad2deg(self.tolerance[1]):g} deg); "
            "fix the object's origin or its body")

    def __reduce__(self):
        return (type(self), (self.object_name, self.body, self.template, self.distance, self.angle, self.tolerance))


def check_bodies(template: AffordanceTemplate | None, model: Any, env_name: str) -> None:
    """:class:`BodyBindingError` for the first template object bound to a body that is not a body of
    ``model`` (robosuite's task model; called when the model is built)."""
    if template is None or not template.bound_objects:
        return
    names = {b.get("name") for b in model.worldbody.iter("body")}
    for obj in template.bound_objects:
        if obj.body not in names:
            raise BodyBindingError(obj.name, obj.body, template.name, env_name, object_bodies(model))


def check_body_tolerance(body_tolerance: Any) -> tuple[float, float]:
    """``(position m, angle rad)``, finite and >= 0, else :class:`EnvConfigError`."""
    expected = f"body_tolerance: expected finite (position m >= 0, angle rad >= 0), got {body_tolerance!r}"
    try:
        position, angle = body_tolerance
        return check_non_negative("body_tolerance", position), check_non_negative("body_tolerance", angle)
    except (TypeError, ValueError):
        raise EnvConfigError(expected) from None


def body_pose_error(root_T_object: np.ndarray, anchor_T_body: np.ndarray) -> tuple[float, float]:
    """Distance (m) and angle (rad) between an object's frame and its body's, both relative to the anchor."""
    distance = float(np.linalg.norm(anchor_T_body[:3, 3] - root_T_object[:3, 3]))
    return distance, float(geo.angle_between(root_T_object[:3, :3], anchor_T_body[:3, :3]))
