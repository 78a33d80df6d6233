"""Guidance variants of thesis 7.3.3: where the robot should head, given its pose in the station.

All poses are in the station frame (see station.py): x along the face normal, the robot docked at
``mating_pose`` facing the station (heading pi). A guidance law returns an ``Aim``: the heading
the robot should have now, the path curvature to follow (arcs), and how far it still has to go;
control.py turns it into velocities.

- 1: straight at the centre marker (works only when starting on the station normal).
- 2a: to a target point T on the normal at ``target_distance``, then as 1 (the thesis' choice).
- 2b: as 2a with T as far from the station as still lets the camera keep the centre marker.
- 3a: an arc to T, tangent to the normal at T, so no turn in place is needed there; then as 1.
- 3b: as 3a with T as far as possible.
- graceful (not the thesis'): Park and Kuipers' smooth control law ("A Smooth Control Law for
  Graceful Motion of Differential Wheeled Mobile Robots in 2D Environment", ICRA 2011; the law
  of Nav2's graceful controller and opennav_docking) to a point on the normal
  ``final_distance`` before the mating point, arriving along the normal; then as 1.
Thesis results on the real robot: 1 only on the normal; 2a robust; 2b unstable; 3a < 50 %; 3b ~25 %.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional, Tuple

from .errors import ConfigError
from .geometry import Pose2D, wrap_angle


class Aim(NamedTuple):
    heading_error: float      # desired heading - current heading, rad, wrapped
    distance: float           # m still to drive to the mating point (along the path)
    phase: str                # which leg of the variant is active (the core's diagnostics show it)
    curvature: float = 0.0    # 1/m, signed (+ left), of the path to follow now (arcs)
    speed: Optional[float] = None  # m/s to drive at now (None: the cruise speed)


def _aim_at(robot: Pose2D, x: float, y: float, distance: float, phase: str) -> Aim:
    return Aim(wrap_angle(robot.bearing_to(x, y) - robot.yaw), distance, phase)


def _final_leg(robot: Pose2D, mating: Pose2D, lookahead: float = 0.0) -> Aim:
    """Straight at the centre marker (``lookahead`` 0, the thesis' final leg), or at the point of
    the normal ``lookahead`` m nearer the face than the robot: the robot then steers onto the
    normal within about that distance and arrives along it, instead of along its line of sight
    to the marker, which arrives turned by the lateral offset left over the mating distance."""
    x = 0.0 if lookahead <= 0.0 else max(0.0, robot.x - lookahead)
    return _aim_at(robot, x, 0.0, max(0.0, robot.x - mating.x), "centre_marker")


def _angle_between(a: float, b: float) -> float:
    return abs(wrap_angle(a - b))


def arc_to_target(robot: Pose2D, target_x: float) -> Tuple[float, float, float]:
    """The circle through the robot's position, tangent to the normal at T = (target_x, 0).

    Returns (heading at the robot along the arc toward T, signed curvature 1/m, arc length m).
    Travelling the arc ends at T heading toward the station (heading pi). On the normal the arc
    degenerates to the straight line.
    """
    dx, py = robot.x - target_x, robot.y
    chord = math.hypot(dx, py)
    if abs(py) < 1e-6 or chord < 1e-9:
        return math.atan2(-py, -dx), 0.0, chord
    # Centre (target_x, cy): |P - C| = |cy| gives dx^2 + py^2 - 2 py cy = 0.
    cy = (dx * dx + py * py) / (2.0 * py)
    sense = -1.0 if cy > 0 else 1.0     # turning sense (+1 ccw) that arrives at T heading -x
    rx, ry = robot.x - target_x, py - cy  # radius vector C -> P
    heading = math.atan2(sense * rx, -sense * ry)   # sense * perp(r), perp(v) = (-v_y, v_x)
    radius = abs(cy)
    # Swept angle from P to T along the travel direction.
    start = math.atan2(ry, rx)
    end = math.atan2(-cy, 0.0)
    swept = (end - start) * sense % (2.0 * math.pi)
    return heading, sense / radius, radius * swept


class StraightAtCentreMarker:
    """Variant 1: drive straight at the centre marker."""

    name = "1"

    def reset(self) -> None:
        pass

    def aim(self, robot: Pose2D, mating: Pose2D) -> Aim:
        return _final_leg(robot, mating)


class TargetPoint:
    """Variants 2a, 2b, 3a, 3b: reach a target T on the normal (straight or on an arc), then the
    final leg straight at the centre marker.

    ``target_distance`` is T's distance from the face for 2a/3a and the nearest T allowed for
    2b/3b, which place T once per approach, as far out as keeps the centre marker within
    ``view_angle`` of the initial driving direction (the camera sees about +-30 deg). The final
    leg starts for good within ``target_tolerance`` of T or once the robot is nearer the face
    than T.
    """

    def __init__(self, name: str, target_distance: float, target_tolerance: float,
                 view_angle: float = 0.4):
        self.name = name
        self.arc = name in ("3a", "3b")
        self.farthest = name in ("2b", "3b")
        self.target_distance = target_distance
        self.target_tolerance = target_tolerance
        self.view_angle = view_angle
        self.reset()

    def reset(self) -> None:
        self._final = False
        self._target: Optional[float] = None

    def _heading_to(self, robot: Pose2D, target_x: float) -> float:
        if self.arc:
            return arc_to_target(robot, target_x)[0]
        return robot.bearing_to(target_x, 0.0)

    def place_target(self, robot: Pose2D) -> float:
        """T's distance from the face for this approach (see the class docstring)."""
        if not self.farthest:
            return self.target_distance
        lo, hi = self.target_distance, robot.x - self.target_tolerance
        if hi <= lo:
            return lo
        centre_bearing = robot.bearing_to(0.0, 0.0)

        def visible(t: float) -> bool:
            return _angle_between(self._heading_to(robot, t), centre_bearing) <= self.view_angle

        if visible(hi):
            return hi
        if not visible(lo):
            return lo
        for _ in range(40):   # the angle grows as T moves out toward the robot: bisect
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if visible(mid) else (lo, mid)
        return lo

    def aim(self, robot: Pose2D, mating: Pose2D) -> Aim:
        if self._target is None:
            self._target = self.place_target(robot)
        t = self._target
        if not self._final and (robot.distance_to(t, 0.0) <= self.target_tolerance or robot.x <= t):
            self._final = True
        if self._final:
            return _final_leg(robot, mating)
        if self.arc:
            heading, curvature, length = arc_to_target(robot, t)
            return Aim(wrap_angle(heading - robot.yaw), length + (t - mating.x), "arc_to_target", curvature)
        remaining = robot.distance_to(t, 0.0) + (t - mating.x)
        return _aim_at(robot, t, 0.0, remaining, "target_point")


@dataclass(frozen=True)
class GracefulParams:
    """Gains of the smooth control law (opennav_docking's defaults) and where it hands over."""

    k_phi: float = 3.0            # 1, weight of the target's orientation in the reference heading
    k_delta: float = 2.0          # 1, gain of the heading toward the reference heading
    beta: float = 0.4             # 1, how fast the speed falls with the curvature ...
    lam: float = 2.0              # 1, ... and how sharply: v = v_max / (1 + beta |k|^lambda)
    final_distance: float = 0.20  # m before the mating point: the staging point on the normal ...
    handover_distance: float = 0.16  # m, ... this near which the final leg starts
    cruise_speed: float = 0.10    # m/s, the approach's top speed (DockingParams'), ...
    min_speed: float = 0.03       # m/s, ... its slowest (unless the turn rate needs less) ...
    max_angular_speed: float = 0.5  # rad/s, ... and turn rate: slower where the path curves more
    final_lookahead: float = 0.0  # m, the final leg aims this far ahead on the normal (0: at the marker)


def graceful_curvature(robot: Pose2D, target: Pose2D, k_phi: float, k_delta: float) -> Tuple[float, float]:
    """(curvature 1/m, signed + left; distance m) of the smooth control law from ``robot`` to
    ``target`` (one frame), in egocentric polar coordinates: ``r`` the distance, ``phi`` the
    target's heading and ``delta`` the robot's, both from the line of sight robot -> target.
    The robot turns its heading toward ``atan(-k_phi phi)`` off the line of sight (a path that
    arrives with the target's heading), at rate ``k_delta``."""
    dx, dy = target.x - robot.x, target.y - robot.y
    r = math.hypot(dx, dy)
    if r < 1e-9:
        return 0.0, 0.0
    line_of_sight = math.atan2(dy, dx)
    phi = wrap_angle(target.yaw - line_of_sight)
    delta = wrap_angle(robot.yaw - line_of_sight)
    turn = k_delta * (delta - math.atan(-k_phi * phi))
    feedback = (1.0 + k_phi / (1.0 + (k_phi * phi) ** 2)) * math.sin(delta)
    return -(turn + feedback) / r, r


HANDOVER_HEADING = 0.35   # rad: the final leg starts only this near facing the station


class Graceful:
    """The smooth control law to a staging point ``final_distance`` before the mating point on
    the normal, arriving facing the station; then, for good (as in 2a), the final leg straight at
    the centre marker: once within ``handover_distance`` of the staging point (or past it, within
    that of the normal) and within HANDOVER_HEADING of facing the station.

    The law's curvature grows as 1/distance near its target, so that noise in the station
    estimate would swerve the robot there: the handover comes first, a few centimetres out. A
    robot nearer the face than the staging point, off the normal, curves out and back first.
    """

    name = "graceful"

    def __init__(self, params: GracefulParams):
        self.p = params
        self.reset()

    def reset(self) -> None:
        self._final = False

    def aim(self, robot: Pose2D, mating: Pose2D) -> Aim:
        p = self.p
        staging = Pose2D(mating.x + p.final_distance, 0.0, math.pi)
        if not self._final and _angle_between(robot.yaw, math.pi) <= HANDOVER_HEADING and (
                robot.distance_to(staging.x, 0.0) <= p.handover_distance
                or (robot.x <= staging.x and abs(robot.y) <= p.handover_distance)):
            self._final = True
        if self._final:
            return _final_leg(robot, mating, p.final_lookahead)
        curvature, r = graceful_curvature(robot, staging, p.k_phi, p.k_delta)
        # v = cruise / (1 + beta |k|^lambda), never below min_speed unless the turn rate needs it.
        speed = max(min(p.min_speed, p.cruise_speed), p.cruise_speed / (1.0 + p.beta * abs(curvature) ** p.lam))
        if abs(curvature) * speed > p.max_angular_speed:
            speed = p.max_angular_speed / abs(curvature)     # slower still: keep to the curve
        return Aim(0.0, r + p.final_distance, "graceful", curvature, speed)


VARIANTS = ("1", "2a", "2b", "3a", "3b", "graceful")


def make_guidance(variant: str, target_distance: float, target_tolerance: float,
                  view_angle: float = 0.4, graceful: GracefulParams = GracefulParams()):
    """The guidance law named ``variant`` (one of VARIANTS)."""
    variant = str(variant)
    if variant == "1":
        return StraightAtCentreMarker()
    if variant == "graceful":
        return Graceful(graceful)
    if variant in VARIANTS:
        return TargetPoint(variant, target_distance, target_tolerance, view_angle)
    raise ConfigError("guidance", f"must be one of {list(VARIANTS)}, got {variant!r}")


def distance_to_mating(robot: Pose2D, mating: Pose2D) -> float:
    """Distance (m) along the normal from the robot's base_link to its position at contact."""
    return robot.x - mating.x
