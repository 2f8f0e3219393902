"""The Navigation robot: a small round differential-drive base of our own, as MJCF elements.

A cylindrical chassis on a free joint, two wheels on hinges driven by velocity actuators (one each side
of the chassis' centre, on the axle through it) and two frictionless ball casters (front and back), all
touching the floor through contacts: the base moves only by its wheels. A lidar site sits on top at the
chassis' centre. The robot's origin is its centre on the floor.

Geom groups: the robot's collision geoms are in group 0, its visual geoms in group 1 (no contacts); none
is in :data:`~at_suite.envs.navigation.arena.SENSED_GROUP`, so the lidar never sees the robot itself.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from ...checks import positive
from ...tasks.navigation import NavigationConfigError
from ...tasks.navigation import NavigationConfig

__all__ = ["DiffDriveBase", "ROBOT_PREFIX"]

ROBOT_PREFIX = "robot_"
"""Prefix of every name in the robot's MJCF (bodies, joints, geoms, sites, actuators)."""

_WHEEL_QUAT = f"{math.cos(math.pi / 4):.9f} {math.sin(math.pi / 4):.9f} 0 0"  # cylinder axis z -> y


def _f(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


@dataclass(frozen=True)
class DiffDriveBase:
    """Sizes, masses and motors of the differential-drive base (m, kg, N·m).

    Attributes:
        radius: the chassis' radius (its round footprint; the task's ``robot_radius``, whose default,
            :attr:`NavigationConfig.robot_radius <at_suite.tasks.navigation.NavigationConfig>`, is this
            field's).
        chassis_height: the chassis cylinder's height; its bottom is ``wheel_radius * 2/3`` above the
            floor.
        wheel_radius: the drive wheels' radius (collision spheres, drawn as cylinders).
        track: distance between the two wheels' centres (the axle length of the kinematics).
        caster_radius: the two ball casters' radius.
        caster_inset: the gap between each caster and the chassis' rim: the casters' centres are
            ``radius - caster_radius - caster_inset`` in front of and behind the centre.
        lidar_height: height of the lidar (the rays' origin) above the floor: above the chassis, below
            the walls and obstacles.
        chassis_mass, wheel_mass, caster_mass: masses (the chassis' centre of mass over the axle).
        motor_gain: the wheels' velocity actuators' gain ``kv`` (N·m per rad/s of speed error).
        motor_torque: the largest torque of a wheel motor (N·m): about the friction limit of a wheel,
            so a commanded change is reached within about 0.2 s without spinning the wheels.

    ``__post_init__`` checks every field (finite, > 0; the wheels inside the footprint, the lidar above
    the chassis) and raises :class:`~at_suite.tasks.navigation.NavigationConfigError`.
    """

    radius: float = NavigationConfig.robot_radius
    chassis_height: float = 0.12
    wheel_radius: float = 0.06
    track: float = 0.24
    caster_radius: float = 0.02
    caster_inset: float = 0.03
    lidar_height: float = 0.22
    chassis_mass: float = 6.0
    wheel_mass: float = 0.3
    caster_mass: float = 0.1
    motor_gain: float = 1.0
    motor_torque: float = 3.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            object.__setattr__(self, name, positive(name, getattr(self, name), NavigationConfigError))
        if self.track / 2.0 + self.wheel_radius > self.radius + 1e-9:
            raise NavigationConfigError(f"track must keep the wheels inside the footprint (track / 2 + wheel_radius "
                                        f"<= radius {self.radius:g} m), got {self.track!r}")
        if self.caster_radius * 2.0 + self.caster_inset >= self.radius:
            raise NavigationConfigError(f"caster_radius must be < (radius - caster_inset) / 2 "
                                        f"({(self.radius - self.caster_inset) / 2:g} m), got {self.caster_radius!r}")
        if self.lidar_height <= self.chassis_bottom + self.chassis_height:
            raise NavigationConfigError(f"lidar_height must be above the chassis "
                                        f"({self.chassis_bottom + self.chassis_height:g} m), got {self.lidar_height!r}")

    @property
    def chassis_bottom(self) -> float:
        """Height of the chassis' bottom above the floor."""
        return self.wheel_radius * 2.0 / 3.0

    # -- names ------------------------------------------------------------------------------------
    base_body = ROBOT_PREFIX + "base"
    lidar_site = ROBOT_PREFIX + "lidar"
    left_joint = ROBOT_PREFIX + "left_wheel"
    right_joint = ROBOT_PREFIX + "right_wheel"
    left_motor = ROBOT_PREFIX + "left_motor"
    right_motor = ROBOT_PREFIX + "right_motor"

    # -- MJCF -------------------------------------------------------------------------------------
    def body(self) -> ET.Element:
        """The robot's root body (free joint, chassis, casters, wheels, lidar) at the world origin."""
        p = ROBOT_PREFIX
        base = ET.Element("body", name=self.base_body, pos="0 0 0")
        ET.SubElement(base, "freejoint", name=p + "root")
        z = self.chassis_bottom + self.chassis_height / 2.0
        ET.SubElement(base, "geom", name=p + "chassis", type="cylinder", size=_f(self.radius, self.chassis_height / 2),
                      pos=_f(0, 0, z), mass=_f(self.chassis_mass), group="0", rgba="0.2 0.4 0.8 1")
        ET.SubElement(base, "geom", name=p + "chassis_visual", type="cylinder",
                      size=_f(self.radius, self.chassis_height / 2), pos=_f(0, 0, z), contype="0", conaffinity="0",
                      group="1", mass="0", rgba="0.2 0.4 0.8 1")
        top = self.chassis_bottom + self.chassis_height
        ET.SubElement(base, "geom", name=p + "heading_visual", type="box", size=_f(0.04, 0.02, 0.005),
                      pos=_f(self.radius - 0.05, 0, top + 0.005), contype="0", conaffinity="0", group="1",
                      mass="0", rgba="1 0.8 0.1 1")
        lidar_half = (self.lidar_height - top) / 2.0
        ET.SubElement(base, "geom", name=p + "lidar_visual", type="cylinder", size=_f(0.04, lidar_half),
                      pos=_f(0, 0, top + lidar_half), contype="0", conaffinity="0", group="1", mass="0",
                      rgba="0.1 0.1 0.1 1")
        ET.SubElement(base, "site", name=self.lidar_site, pos=_f(0, 0, self.lidar_height), size="0.01",
                      rgba="1 0 0 1", group="3")
        cx = self.radius - self.caster_radius - self.caster_inset
        for side, x in (("front", cx), ("back", -cx)):
            # frictionless: condim 1 and a priority over the floor's friction
            ET.SubElement(base, "geom", name=f"{p}caster_{side}", type="sphere", size=_f(self.caster_radius),
                          pos=_f(x, 0, self.caster_radius), mass=_f(self.caster_mass), condim="1", priority="1",
                          group="0", rgba="0.3 0.3 0.3 1")
        half = self.track / 2.0
        for side, joint, y in (("left", self.left_joint, half), ("right", self.right_joint, -half)):
            wheel = ET.SubElement(base, "body", name=f"{p}{side}_wheel_body", pos=_f(0, y, self.wheel_radius))
            ET.SubElement(wheel, "joint", name=joint, type="hinge", axis="0 1 0", armature="0.001", damping="0")
            ET.SubElement(wheel, "geom", name=f"{p}{side}_wheel", type="sphere", size=_f(self.wheel_radius),
                          mass=_f(self.wheel_mass), group="0", rgba="0.1 0.1 0.1 1")
            ET.SubElement(wheel, "geom", name=f"{p}{side}_wheel_visual", type="cylinder",
                          size=_f(self.wheel_radius, 0.015), quat=_WHEEL_QUAT, contype="0", conaffinity="0",
                          group="1", mass="0", rgba="0.1 0.1 0.1 1")
        return base

    def actuators(self) -> list[ET.Element]:
        """The two wheels' velocity actuators (left, right), torque-limited to ``motor_torque``."""
        return [ET.Element("velocity", name=name, joint=joint, kv=_f(self.motor_gain),
                           forcerange=_f(-self.motor_torque, self.motor_torque))
                for name, joint in ((self.left_motor, self.left_joint), (self.right_motor, self.right_joint))]
