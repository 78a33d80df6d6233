"""A stand-in for move_base (not packaged here): drive to a goal pose with move_base's
imprecision (thesis 7.3.3: 5-10 cm and < 5 deg from the approach point).

With a planner (``path_planner.PathPlanner``, built by ``make_planner``) the driver plans at its
first step, from the robot's pose, the path round the stations' bodies inside the walls; without
one, or where the straight line is clear, the path is that line. It follows the path's waypoints
one after another: it turns in place toward the next, drives to it with a P controller on the
heading, and at the last one turns to the goal yaw. At the last waypoint it aims at the goal plus
a random offset (``perturbed_goal``) and stops within the xy and yaw tolerances, so arrivals
scatter around the goal like the real planner's. No path: the goal aborts (``aborted``,
``message``), as move_base's "no valid plan".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Iterable, List, NamedTuple, Optional

import numpy as np

from ..core.config import non_negative, positive
from ..core.geometry import Pose2D, wrap_angle
from ..core.room import Room
from ..core.station import Station
from .path_planner import NoPath, PathPlanner


@dataclass
class NavigationParams:
    """Goal-driving parameters (SI units; degrees where named; config/simulation.yaml
    ``fake_move_base/navigation``, written from here)."""

    max_linear_speed: float = 0.4       # m/s, cruise speed
    min_linear_speed: float = 0.05      # m/s, slowest forward speed while driving
    max_angular_speed: float = 0.8      # rad/s, turning speed limit
    min_angular_speed: float = 0.15     # rad/s, slowest turn while turning in place (weak motors: a
                                        #   slower one does not break the wheels away; the thesis'
                                        #   search turn, 0.15 rad/s, does on Leela)
    linear_gain: float = 1.0            # 1/s, v = gain * distance (before limits)
    angular_gain: float = 2.0           # 1/s, w = gain * heading error (before limits)
    turn_in_place_angle: float = 0.5    # rad, heading error above which the robot turns in place
    xy_tolerance: float = 0.03          # m, position tolerance at the aim point (the perturbed goal)
    yaw_tolerance: float = 0.035        # rad, heading tolerance at the aim point (the perturbed goal)
    # Aim offset like move_base's imprecision (thesis 7.3.3: 5-10 cm, < 5 deg).
    position_sigma: float = 0.04        # m, sigma of the aim offset per axis
    yaw_sigma_deg: float = 2.0          # deg, sigma of the aim offset in yaw
    # amcl's error, held for a run of the lockstep world (verification.runner): the map around the
    # goal's station is off by this much (the ROS simulation localises perfectly and does not use
    # it). Near a station amcl is good to a few cm and a degree or two.
    localisation_sigma: float = 0.04    # m, sigma per axis
    localisation_yaw_sigma_deg: float = 2.0  # deg
    clearance: float = 0.05             # m, kept between the robot's turning circle (the URDF
                                        #   footprint's farthest corner) and the stations' bodies
                                        #   and the walls, planning round them


NAVIGATION_CHECKS = {
    "max_linear_speed": positive, "min_linear_speed": positive, "max_angular_speed": positive,
    "min_angular_speed": positive, "linear_gain": positive, "angular_gain": positive,
    "turn_in_place_angle": positive, "xy_tolerance": positive, "yaw_tolerance": positive,
    "position_sigma": non_negative, "yaw_sigma_deg": non_negative, "clearance": non_negative,
    "localisation_sigma": non_negative, "localisation_yaw_sigma_deg": non_negative,
}


class Phase(IntEnum):
    TURN_TO_GOAL = 0
    DRIVE = 1
    TURN_TO_YAW = 2
    DONE = 3
    ABORTED = 4     # no path to the goal


class Command(NamedTuple):
    v: float        # m/s
    w: float        # rad/s
    phase: Phase    # the phase for the next call
    done: bool      # the goal is reached


def perturbed_goal(goal: Pose2D, params: NavigationParams, rng: np.random.Generator) -> Pose2D:
    """Where the stand-in actually aims: ``goal`` plus a gaussian offset."""
    return Pose2D(goal.x + rng.normal(0.0, params.position_sigma) * (params.position_sigma > 0),
                  goal.y + rng.normal(0.0, params.position_sigma) * (params.position_sigma > 0),
                  wrap_angle(goal.yaw + math.radians(rng.normal(0.0, params.yaw_sigma_deg))
                             * (params.yaw_sigma_deg > 0)))


def _turn(error: float, p: NavigationParams) -> float:
    w = p.angular_gain * error
    w = max(-p.max_angular_speed, min(p.max_angular_speed, w))
    if abs(w) < p.min_angular_speed:
        w = math.copysign(p.min_angular_speed, error)
    return w


def drive_command(pose: Pose2D, goal: Pose2D, phase: Phase, params: NavigationParams) -> Command:
    """One control step: velocity toward ``goal`` from ``pose`` (both map_T_base) in ``phase``."""
    p = params
    distance = pose.distance_to(goal.x, goal.y)
    if phase in (Phase.TURN_TO_GOAL, Phase.DRIVE) and distance <= p.xy_tolerance:
        phase = Phase.TURN_TO_YAW
    if phase == Phase.TURN_TO_GOAL:
        error = wrap_angle(pose.bearing_to(goal.x, goal.y) - pose.yaw)
        if abs(error) <= p.yaw_tolerance:
            phase = Phase.DRIVE
        else:
            return Command(0.0, _turn(error, p), phase, False)
    if phase == Phase.DRIVE:
        error = wrap_angle(pose.bearing_to(goal.x, goal.y) - pose.yaw)
        if abs(error) > p.turn_in_place_angle:   # overshot or pushed off: turn again
            return Command(0.0, _turn(error, p), Phase.TURN_TO_GOAL, False)
        v = max(p.min_linear_speed, min(p.max_linear_speed, p.linear_gain * distance))
        w = max(-p.max_angular_speed, min(p.max_angular_speed, p.angular_gain * error))
        return Command(v, w, phase, False)
    if phase == Phase.TURN_TO_YAW:
        error = wrap_angle(goal.yaw - pose.yaw)
        if abs(error) <= p.yaw_tolerance:
            return Command(0.0, 0.0, Phase.DONE, True)
        return Command(0.0, _turn(error, p), phase, False)
    return Command(0.0, 0.0, Phase.DONE, True)


def make_planner(stations: Iterable[Station], room: Optional[Room], params: NavigationParams,
                 robot_radius: Optional[float] = None) -> PathPlanner:
    """The stand-in's planner among ``stations`` in ``room``: keeping ``robot_radius`` (m; default
    the package URDF's turning radius) plus ``params.clearance`` off the bodies and walls."""
    if robot_radius is None:
        from ..core.robot_model import default_turn_radius
        robot_radius = default_turn_radius()
    return PathPlanner(stations, room, robot_radius + params.clearance)


class GoalDriver:
    """Drives one goal: holds the aim point, the path and the phase between control steps.

    ``planner`` (None: a straight line) plans the path at the first ``step``; ``waypoints`` are
    then the points driven to in turn (the last one the aim)."""

    def __init__(self, goal: Pose2D, params: NavigationParams,
                 rng: Optional[np.random.Generator] = None, planner: Optional[PathPlanner] = None):
        self.goal = goal
        self.params = params
        self.aim = perturbed_goal(goal, params, rng) if rng is not None else goal
        self.planner = planner
        self.phase = Phase.TURN_TO_GOAL
        self.waypoints: Optional[List[Pose2D]] = None
        self.index = 0                   # of the waypoint driven to
        self.message = ""                # why the goal aborted

    def plan(self, start: Pose2D) -> None:
        """Plan the path from ``start`` (map_T_base); on no path the goal aborts."""
        if self.planner is None:
            self.waypoints = [self.aim]
            return
        try:
            points = self.planner.plan((start.x, start.y), (self.goal.x, self.goal.y))
        except NoPath as error:
            self.waypoints, self.phase, self.message = [], Phase.ABORTED, str(error)
            return
        # Each corner passed, headed along its leg; the goal itself becomes the aim.
        self.waypoints = [Pose2D(x, y, math.atan2(y1 - y, x1 - x))
                          for (x, y), (x1, y1) in zip(points[:-1], points[1:])] + [self.aim]

    def step(self, pose: Pose2D) -> Command:
        if self.waypoints is None:
            self.plan(pose)
        if self.phase == Phase.ABORTED:
            return Command(0.0, 0.0, Phase.ABORTED, False)
        last = len(self.waypoints) - 1
        while self.index < last and self.phase in (Phase.TURN_TO_GOAL, Phase.DRIVE):
            corner = self.waypoints[self.index]
            if pose.distance_to(corner.x, corner.y) > self.params.xy_tolerance:
                break
            self.index += 1                  # at a corner: turn toward the next waypoint
            self.phase = Phase.TURN_TO_GOAL
        command = drive_command(pose, self.waypoints[self.index], self.phase, self.params)
        self.phase = command.phase
        return command

    @property
    def done(self) -> bool:
        """The goal is reached."""
        return self.phase == Phase.DONE

    @property
    def aborted(self) -> bool:
        """No path to the goal (``message`` says why)."""
        return self.phase == Phase.ABORTED
