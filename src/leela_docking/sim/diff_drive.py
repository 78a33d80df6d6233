"""Differential-drive kinematics and the motor model of Leela (SPEC 1, thesis 5.1).

Like the real motor board, the model keeps executing the last velocity command until a new one
arrives. Leela's motors are weak, imprecise at very low speed (thesis), and the model executes a
command (v, w) the way the board and its two wheels do:

1. the command becomes two wheel speeds, vl = v - w b/2 and vr = v + w b/2 (b:
   ``wheel_separation``);
2. the board quantises each to a multiple of ``command_resolution``;
3. each wheel runs a little faster or slower than commanded, by its own gain error, drawn once
   per run (``gain_asymmetry``): a straight command drives a slight arc;
4. friction: a standing wheel starts only when commanded at least ``breakaway_ratio`` x
   ``deadband`` (static friction), a turning one stops when commanded slower than ``deadband``
   (kinetic friction). A wheel counts as standing while its motor speed is below
   ``STANDING_SPEED``;
5. the wheels' speeds become the target (v, w) again, which the motors follow with a first-order
   lag, within speed and acceleration limits.

Optional gaussian noise on the executed velocity stands for wheel slip: the encoders (and so the
odometry) see the motor velocity, the ground truth moves with the executed one. With
``deadband``, ``gain_asymmetry`` and ``command_resolution`` all 0 the motors follow the command
itself, exactly: steps 1-5 collapse to step 5.

Steps 1-4 are worked out once per command (and per draw of the gains), for each of the four
cases "left / right wheel turns or not", so a physics step only picks its case: a fraction of a
microsecond more than the bare lag.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from ..core.config import all_of, at_least, finite, in_range, non_negative, positive, run_checks
from ..core.errors import ConfigError
from ..core.geometry import Pose2D, is_finite, wrap_angle

# m/s, a wheel whose motor speed (from the lagged v and w) is below this stands: static friction
# holds it. 0.1 mm/s, well below any deadband worth modelling; the lag brings a wheel stopped by
# its deadband from 1 cm/s to this in about 0.7 s (time_constant 0.15 s).
STANDING_SPEED = 1e-4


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
    # Weak motors, imprecise at very low speed (thesis): the default is a weak robot, not a
    # perfect one. deadband, gain_asymmetry and command_resolution all 0 give motors that execute
    # any command exactly, however small.
    wheel_separation: float = 0.24          # m between the two drive wheels: not measured; Leela's
                                            #   body is 0.28 m wide, so 0.24 is a fair estimate
    deadband: float = 0.012                 # m/s per wheel, kinetic friction: a turning wheel
                                            #   commanded slower than this stops (0 = none). The
                                            #   thesis' search turn in place at 0.15 rad/s works on
                                            #   Leela; it asks each wheel for 0.15 x 0.12 = 0.018
                                            #   m/s, so Leela's breakaway is below that: 0.012 x
                                            #   breakaway_ratio 1.3 = 0.0156 m/s, which a slower
                                            #   search (0.10 rad/s: 0.012 m/s) does not start
    breakaway_ratio: float = 1.3            # 1 (>= 1), static friction: a STANDING wheel starts only
                                            #   when commanded at least breakaway_ratio x deadband;
                                            #   an estimate: static friction 30 % above kinetic
    gain_asymmetry: float = 0.02            # 1, sigma of each wheel's gain error e, drawn once per
                                            #   run from its seed: the wheel turns at (1 + e) x its
                                            #   command, so a straight command drives an arc. An
                                            #   estimate: two motors and wheels of one type differ
                                            #   by a few %
    command_resolution: float = 0.002       # m/s per wheel, the motor board quantises each wheel's
                                            #   command to the nearest multiple of this (0 = exact).
                                            #   An estimate (the board's step is not documented),
                                            #   small against the deadband
    odometry_turn_error: float = 0.0        # 1, odometry counts each turn (1 + this) times what the
                                            #   body turned: a wheel separation measured that
                                            #   fraction off (0 = exact; amcl corrects the drift on
                                            #   the robot, the camera mount calibration estimates it)


MOTOR_CHECKS = {
    "time_constant": non_negative,
    "max_linear_speed": positive,
    "max_angular_speed": positive,
    "max_linear_acceleration": positive,
    "max_angular_acceleration": positive,
    "linear_noise": non_negative,
    "angular_noise": non_negative,
    "angular_noise_per_speed": non_negative,
    "wheel_separation": all_of(finite, positive),
    "deadband": all_of(finite, non_negative),
    "odometry_turn_error": in_range(-0.2, 0.2),
    "breakaway_ratio": all_of(finite, at_least(1.0, "(static friction is at least the kinetic one)")),
    "gain_asymmetry": all_of(finite, non_negative),
    "command_resolution": all_of(finite, non_negative),
}


def check_motor_params(p: MotorParams, prefix: str = "") -> None:
    """Checks across fields; ConfigError at ``prefix`` + the field's name."""
    if p.deadband > p.max_linear_speed:
        raise ConfigError(prefix + "deadband", f"must be <= max_linear_speed ({p.max_linear_speed:g}): "
                          f"no command could turn a wheel, got {p.deadband!r}")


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


# Whether a wheel turns under its command: always (at or above the breakaway), never (below the
# deadband), or only if it turns already (in between).
_ON, _OFF, _KEEP = 1, 0, None


class DiffDrive:
    """The motors: last command, current motor velocity, one ``step`` per physics tick.

    ``wheel_gains`` (left, right) are 1 + each wheel's gain error, drawn from ``rng`` when it is
    given and again whenever ``rng`` is replaced (the verification runner gives each run its own
    stream): the same stream, the same motors. With ``gain_asymmetry`` 0 nothing is drawn, so the
    slip noise draws what it always did. ``params`` are checked here (ConfigError named
    ``motor/<field>``) and read as each command arrives: replace them by building a new DiffDrive."""

    def __init__(self, params: MotorParams, rng: Optional[np.random.Generator] = None):
        run_checks(params, MOTOR_CHECKS, "motor/")
        check_motor_params(params, "motor/")
        self.params = params
        self.command: Tuple[float, float] = (0.0, 0.0)
        self.v = 0.0
        self.w = 0.0
        self.wheel_gains: Tuple[float, float] = (1.0, 1.0)
        self.rng = rng if rng is not None else np.random.default_rng(0)

    @property
    def rng(self) -> np.random.Generator:
        """The motors' random stream (gain errors, slip noise); assigning one draws the gains."""
        return self._rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self._rng = rng
        sigma = self.params.gain_asymmetry
        if sigma > 0.0:
            self.wheel_gains = (1.0 + float(rng.normal(0.0, sigma)), 1.0 + float(rng.normal(0.0, sigma)))
        else:
            self.wheel_gains = (1.0, 1.0)
        self._plan()

    def set_command(self, v: float, w: float) -> None:
        """Store a new command (m/s, rad/s); it is executed until the next one. Raises ValueError
        on a non-finite value (the previous command stays)."""
        if not is_finite(v, w):
            raise ValueError(f"velocity command must be finite, got v={v!r}, w={w!r}")
        self.command = (float(v), float(w))
        self._plan()

    def stop(self) -> None:
        """Forget the command and stand still at once (used by a teleport)."""
        self.command = (0.0, 0.0)
        self.v = self.w = 0.0
        self._plan()

    def stall(self, v: float) -> None:
        """The body was blocked: the wheels turned only as far as it moved (``v``, m/s)."""
        self.v = v

    def wheel_commands(self) -> Tuple[float, float]:
        """(left, right) wheel speeds (m/s) the motors are driven at for the command: quantised,
        times the wheel gains, before friction."""
        return self._wheels

    def _plan(self) -> None:
        """Work out, once per command, the target (v, w) of each case "left / right wheel turns"
        and whether each wheel turns."""
        p = self.params
        v, w = self.command
        gl, gr = self.wheel_gains
        half = 0.5 * p.wheel_separation
        res = p.command_resolution
        left, right = v - w * half, v + w * half
        if res > 0.0:
            left, right = res * round(left / res), res * round(right / res)
        left, right = left * gl, right * gr
        self._wheels = (left, right)
        b = p.wheel_separation
        if res > 0.0 or gl != 1.0 or gr != 1.0:
            both = (0.5 * (left + right), (right - left) / b)
        else:
            both = (v, w)       # the command itself, not its round trip through the wheels
        # Indexed [left turns][right turns].
        self._targets = (((0.0, 0.0), (0.5 * right, right / b)),
                         ((0.5 * left, -left / b), both))
        self._half = half
        deadband = p.deadband
        breakaway = p.breakaway_ratio * deadband
        self._turns = tuple(_ON if abs(u) >= breakaway else _OFF if abs(u) < deadband else _KEEP
                            for u in (left, right))
        # The target when it does not depend on whether the wheels turn now (the usual case).
        self._fixed = None if _KEEP in self._turns else self._targets[self._turns[0]][self._turns[1]]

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
        target = self._fixed
        if target is None:                  # a wheel between deadband and breakaway: is it turning?
            left, right = self._turns
            if left is _KEEP:
                left = abs(self.v - self.w * self._half) >= STANDING_SPEED
            if right is _KEEP:
                right = abs(self.v + self.w * self._half) >= STANDING_SPEED
            target = self._targets[left][right]
        v_target, w_target = target
        if self.v != v_target or self.w != w_target:
            self.v = self._follow(self.v, v_target, p.max_linear_speed,
                                  p.max_linear_acceleration, dt)
            self.w = self._follow(self.w, w_target, p.max_angular_speed,
                                  p.max_angular_acceleration, dt)
        sigma_v = p.linear_noise * abs(self.v)
        sigma_w = p.angular_noise * abs(self.w) + p.angular_noise_per_speed * abs(self.v)
        rng = self._rng
        v_exec = self.v + (rng.normal(0.0, sigma_v) if sigma_v > 0.0 else 0.0)
        w_exec = self.w + (rng.normal(0.0, sigma_w) if sigma_w > 0.0 else 0.0)
        return self.v, self.w, v_exec, w_exec
