"""Differential-drive kinematics and the motor model of Leela (SPEC 1, thesis 5.1).

Like the real motor board, the model keeps executing the last velocity command until a new one
arrives. The motors follow the command with a first-order lag, within speed and acceleration
limits. Optional gaussian noise on the executed velocity stands for wheel slip: the encoders (and
so the odometry) see the motor velocity, the ground truth moves with the executed one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..config import non_negative, positive
from ..geometry import Pose2D, is_finite, wrap_angle


@dataclass
class MotorParams:
    """Motor model parameters (SI units; config/simulation.yaml ``leela_simulator/motor``, written
    from here)."""

    time_constant: float = 0.15             # s, first-order lag of the executed v and w (0 = none)
    max_linear_speed: float = 0.6           # m/s, |v| limit
    max_angular_speed: float = 2.0          # rad/s, |w| limit
    max_linear_acceleration: float = 1.0    # m/s^2, |dv/dt| limit
    max_angular_acceleration: float = 4.0   # rad/s^2, |dw/dt| limit
    # Slip noise on the executed velocity (the ground truth); odometry does not see it, and
    # map->odom absorbs the drift (perfect localization). A robot standing still does not drift.
    linear_noise: float = 0.02              # 1, sigma of the executed v as a fraction of |v|
    angular_noise: float = 0.02             # 1, sigma of the executed w as a fraction of |w|
    angular_noise_per_speed: float = 0.02   # rad/s per m/s, extra sigma of w while driving


MOTOR_CHECKS = {
    "time_constant": non_negative,
    "max_linear_speed": positive,
    "max_angular_speed": positive,
    "max_linear_acceleration": positive,
    "max_angular_acceleration": positive,
    "linear_noise": non_negative,
    "angular_noise": non_negative,
    "angular_noise_per_speed": non_negative,
}


def integrate(pose: Pose2D, v: float, w: float, dt: float) -> Pose2D:
    """Pose after driving at constant ``v`` (m/s) and ``w`` (rad/s) for ``dt`` (s): an exact arc."""
    if abs(w) < 1e-9:
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        return Pose2D(pose.x + v * dt * c, pose.y + v * dt * s, pose.yaw)
    yaw1 = pose.yaw + w * dt
    r = v / w
    return Pose2D(pose.x + r * (math.sin(yaw1) - math.sin(pose.yaw)),
                  pose.y - r * (math.cos(yaw1) - math.cos(pose.yaw)),
                  wrap_angle(yaw1))


def _clamp(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class DiffDrive:
    """The motors: last command, current motor velocity, one ``step`` per physics tick."""

    def __init__(self, params: MotorParams, rng: Optional[np.random.Generator] = None):
        self.params = params
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.command: Tuple[float, float] = (0.0, 0.0)
        self.v = 0.0
        self.w = 0.0

    def set_command(self, v: float, w: float) -> None:
        """Store a new command (m/s, rad/s); it is executed until the next one. Raises ValueError
        on a non-finite value (the previous command stays)."""
        if not is_finite(v, w):
            raise ValueError(f"velocity command must be finite, got v={v!r}, w={w!r}")
        self.command = (float(v), float(w))

    def stop(self) -> None:
        """Forget the command and stand still at once (used by a teleport)."""
        self.command = (0.0, 0.0)
        self.v = self.w = 0.0

    def stall(self, v: float) -> None:
        """The body was blocked: the wheels turned only as far as it moved (``v``, m/s)."""
        self.v = v

    def _follow(self, current: float, target: float, max_speed: float, max_accel: float,
                dt: float) -> float:
        target = _clamp(target, max_speed)
        tau = self.params.time_constant
        alpha = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau)
        change = _clamp((target - current) * alpha, max_accel * dt)
        return current + change

    def step(self, dt: float) -> Tuple[float, float, float, float]:
        """Advance the motors by ``dt`` (s). Returns (v, w) of the motors (what the encoders see)
        and (v, w) executed by the body (motors plus slip noise)."""
        p = self.params
        if self.v != self.command[0] or self.w != self.command[1]:
            self.v = self._follow(self.v, self.command[0], p.max_linear_speed,
                                  p.max_linear_acceleration, dt)
            self.w = self._follow(self.w, self.command[1], p.max_angular_speed,
                                  p.max_angular_acceleration, dt)
        sigma_v = p.linear_noise * abs(self.v)
        sigma_w = p.angular_noise * abs(self.w) + p.angular_noise_per_speed * abs(self.v)
        v_exec = self.v + (self.rng.normal(0.0, sigma_v) if sigma_v > 0.0 else 0.0)
        w_exec = self.w + (self.rng.normal(0.0, sigma_w) if sigma_w > 0.0 else 0.0)
        return self.v, self.w, v_exec, w_exec
