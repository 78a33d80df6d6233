"""Velocity commands: the heading P controller of thesis 7.3.4 and the speed/acceleration limits.

Thesis: constant forward speed, angular velocity from a P controller on the heading error (the
motor board's own loop supplies the integral part). Added here: turn in place when the heading
error is large, slow down for the last centimetres, and per-axis acceleration limits that never
mix linear and angular quantities.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional


class Twist2D(NamedTuple):
    linear: float = 0.0   # m/s, + forward
    angular: float = 0.0  # rad/s, + counter-clockwise


STOP = Twist2D(0.0, 0.0)


def clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


@dataclass
class HeadingControllerParams:
    cruise_speed: float = 0.10           # m/s, forward speed of the approach
    min_speed: float = 0.03              # m/s, slowest forward speed (weak motors stall below)
    slowdown_distance: float = 0.25      # m, start slowing down this far from the goal
    heading_gain: float = 1.5            # 1/s, P gain: angular speed per rad of heading error
    max_angular_speed: float = 0.5       # rad/s
    turn_in_place_error: float = 0.35    # rad, above this heading error turn without driving ...
    min_turn_rate: float = 0.0           # rad/s, ... at least this fast (weak motors: a slower turn
                                         #   in place asks the wheels for less than their breakaway)


def heading_control(heading_error: float, distance: float, params: HeadingControllerParams,
                    speed: Optional[float] = None, curvature: float = 0.0) -> Twist2D:
    """Forward speed and turn rate for a heading error (rad) and a distance to go (m).

    ``speed`` overrides the cruise speed (mating uses its own). The forward speed tapers linearly
    to ``min_speed`` inside ``slowdown_distance`` and is zero while the error exceeds
    ``turn_in_place_error``. ``curvature`` (1/m) of an arc to follow adds its feed-forward turn
    rate ``v * curvature`` to the P term.
    """
    cruise = params.cruise_speed if speed is None else speed
    if abs(heading_error) > params.turn_in_place_error:
        rate = max(params.heading_gain * abs(heading_error), params.min_turn_rate)
        return Twist2D(0.0, math.copysign(min(rate, params.max_angular_speed), heading_error))
    taper = min(1.0, max(0.0, distance) / params.slowdown_distance) if params.slowdown_distance > 0 else 1.0
    linear = max(min(params.min_speed, cruise), cruise * taper)
    angular = clamp(params.heading_gain * heading_error + linear * curvature, params.max_angular_speed)
    return Twist2D(linear, angular)


class VelocityLimiter:
    """Speed and acceleration limits applied to each axis on its own.

    ``limit(command, dt)`` returns the command the robot can follow from the previous output;
    ``stop()`` is the emergency path: zero at once, no ramp.
    """

    def __init__(self, max_linear_speed: float, max_angular_speed: float,
                 max_linear_accel: float, max_angular_accel: float):
        self.max_linear_speed = max_linear_speed
        self.max_angular_speed = max_angular_speed
        self.max_linear_accel = max_linear_accel
        self.max_angular_accel = max_angular_accel
        self.last = STOP

    def limit(self, command: Twist2D, dt: float) -> Twist2D:
        if not (math.isfinite(command.linear) and math.isfinite(command.angular)):
            return self.stop()
        dt = max(0.0, dt)
        v = clamp(command.linear, self.max_linear_speed)
        w = clamp(command.angular, self.max_angular_speed)
        v = self.last.linear + clamp(v - self.last.linear, self.max_linear_accel * dt)
        w = self.last.angular + clamp(w - self.last.angular, self.max_angular_accel * dt)
        # A ramp that ends at zero ends at exactly zero, not at float dust such as 5e-16.
        self.last = Twist2D(0.0 if abs(v) < 1e-12 else v, 0.0 if abs(w) < 1e-12 else w)
        return self.last

    def stop(self) -> Twist2D:
        self.last = STOP
        return STOP


def wheel_speeds(command: Twist2D, separation: float):
    """(left, right) m/s of a differential drive's wheels for ``command`` (wheels ``separation`` m apart)."""
    half = 0.5 * separation * command.angular
    return command.linear - half, command.linear + half


def floor_wheel_speeds(command: Twist2D, min_wheel: float, separation: float,
                       max_linear: float = math.inf, max_angular: float = math.inf) -> Twist2D:
    """``command`` with no wheel asked for a speed between zero and ``min_wheel`` (m/s): weak
    motors do not start below their breakaway, so such a command would stand still (or turn on
    one wheel only). A wheel below the floor is rounded to the nearer of the two: nearer the
    floor, both wheels are scaled up until it reaches it (the same path, a little faster: arcs,
    slow turns in place, the crawl) unless that breaks ``max_linear`` / ``max_angular``; nearer
    zero (or then), it is stopped (a ramp down ends in zero, a tight arc pivots on that wheel)
    and the other wheel is rounded the same way. ``min_wheel`` 0 turns the floor off."""
    if min_wheel <= 0.0:
        return command
    left, right = wheel_speeds(command, separation)
    small = [abs(u) for u in (left, right) if 0.0 < abs(u) < min_wheel]
    if not small:
        return command
    slowest = min(small)
    if slowest >= 0.5 * min_wheel:
        k = min_wheel / slowest
        scaled = Twist2D(command.linear * k, command.angular * k)
        if abs(scaled.linear) <= max_linear + 1e-12 and abs(scaled.angular) <= max_angular + 1e-12:
            return scaled

    def rounded(u: float) -> float:
        if abs(u) >= min_wheel or u == 0.0:
            return u
        return math.copysign(min_wheel, u) if abs(u) >= 0.5 * min_wheel else 0.0
    if abs(left) <= abs(right):
        left, right = 0.0, rounded(right)
    else:
        left, right = rounded(left), 0.0
    return Twist2D(0.5 * (left + right), (right - left) / separation)
