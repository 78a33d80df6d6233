"""Guidance variants of thesis 7.3.3: where the robot should head, given its pose in the station.

All poses are in the station frame (see station.py): x along the face normal, the robot docked at
``mating_pose`` facing the station (heading pi). A guidance law returns an ``Aim``: the heading
the robot should have now and how far it still has to go; control.py turns it into velocities.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .errors import ConfigError
from .geometry import Pose2D, wrap_angle


class Aim(NamedTuple):
    heading_error: float      # desired heading - current heading, rad, wrapped
    distance: float           # m still to drive to the mating point (along the path)
    phase: str                # which leg of the variant is active, for logs and feedback


def _aim_at(robot: Pose2D, x: float, y: float, distance: float, phase: str) -> Aim:
    return Aim(wrap_angle(robot.bearing_to(x, y) - robot.yaw), distance, phase)


class StraightAtCentreMarker:
    """Variant 1: drive straight at the centre marker (only works from the station normal)."""

    name = "1"

    def reset(self) -> None:
        pass

    def aim(self, robot: Pose2D, mating: Pose2D) -> Aim:
        return _aim_at(robot, 0.0, 0.0, max(0.0, robot.x - mating.x), "centre_marker")


class TargetPointThenCentre:
    """Variant 2a (the thesis' choice): drive to target T on the normal, then as variant 1.

    T is ``target_distance`` from the face. The robot switches for good to the final leg when it
    is within ``target_tolerance`` of T or nearer the face than T is.
    """

    name = "2a"

    def __init__(self, target_distance: float, target_tolerance: float):
        self.target_distance = target_distance
        self.target_tolerance = target_tolerance
        self._final = False

    def reset(self) -> None:
        self._final = False

    def aim(self, robot: Pose2D, mating: Pose2D) -> Aim:
        if not self._final and (robot.distance_to(self.target_distance, 0.0) <= self.target_tolerance
                                or robot.x <= self.target_distance):
            self._final = True
        if self._final:
            return _aim_at(robot, 0.0, 0.0, max(0.0, robot.x - mating.x), "centre_marker")
        remaining = robot.distance_to(self.target_distance, 0.0) + (self.target_distance - mating.x)
        return _aim_at(robot, self.target_distance, 0.0, remaining, "target_point")


VARIANTS = ("1", "2a")


def make_guidance(variant: str, target_distance: float, target_tolerance: float):
    """The guidance law named ``variant`` (see VARIANTS)."""
    variant = str(variant)
    if variant == "1":
        return StraightAtCentreMarker()
    if variant == "2a":
        return TargetPointThenCentre(target_distance, target_tolerance)
    raise ConfigError("guidance", f"must be one of {list(VARIANTS)}, got {variant!r}")


def distance_to_mating(robot: Pose2D, mating: Pose2D) -> float:
    """Distance (m) along the normal from the robot's base_link to its position at contact."""
    return robot.x - mating.x


def angle_off_normal(robot: Pose2D) -> float:
    """Angle (rad) between the station normal and the ray from the station to the robot."""
    return math.atan2(robot.y, robot.x)
