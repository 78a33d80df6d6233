"""Motors, kinematics, odometry and teleport of the simulator (leela_docking.sim)."""
import dataclasses
import math
from typing import Optional

import numpy as np
import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.core.room import Room
from leela_docking.sim.diff_drive import (MOTOR_CHECKS, STANDING_SPEED, DiffDrive, MotorParams,
                                          check_motor_params, integrate)
from leela_docking.sim.simulator import Simulator

# Motors that execute any command exactly: no weak-motor effects, no lag, no slip.
EXACT = dict(deadband=0.0, gain_asymmetry=0.0, command_resolution=0.0)
IDEAL = MotorParams(time_constant=0.0, max_linear_speed=10.0, max_angular_speed=10.0,
                    max_linear_acceleration=1e6, max_angular_acceleration=1e6,
                    linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0, **EXACT)


def close(a: Pose2D, b: Pose2D, tol=1e-9):
    return (abs(a.x - b.x) <= tol and abs(a.y - b.y) <= tol
            and abs(wrap_angle(a.yaw - b.yaw)) <= tol)


def run(sim, seconds, dt=0.02):
    for _ in range(int(round(seconds / dt))):
        sim.step(dt)


def test_straight_line_matches_analytic_pose():
    sim = Simulator([], Pose2D(1.0, 2.0, 0.5), IDEAL)
    sim.set_command(0.3, 0.0)
    run(sim, 4.0)
    expected = Pose2D(1.0 + 1.2 * math.cos(0.5), 2.0 + 1.2 * math.sin(0.5), 0.5)
    assert close(sim.truth, expected)
    assert close(sim.odom, expected)


def test_circle_matches_analytic_pose():
    # v = 0.5 m/s, w = 0.5 rad/s: radius 1 m around (x0 - sin(yaw0), y0 + cos(yaw0)), in a room
    # with space for it (the default one's wall y = 1.5 would stop it).
    start = Pose2D(0.0, 0.0, 0.0)
    sim = Simulator([], start, IDEAL, room=Room("open", -10.0, 10.0, -10.0, 10.0))
    sim.set_command(0.5, 0.5)
    dt = math.pi / 200         # a whole number of steps per quarter turn (pi s)
    run(sim, math.pi, dt)
    assert close(sim.truth, Pose2D(1.0, 1.0, math.pi / 2), 1e-9)
    run(sim, 3 * math.pi, dt)  # the rest of the circle
    assert close(sim.truth, start, 1e-6)


def test_integrate_arc_agrees_with_fine_euler_steps():
    pose = Pose2D(0.3, -0.2, 2.0)
    euler = pose
    n = 20000
    for _ in range(n):
        euler = Pose2D(euler.x + 0.4 * math.cos(euler.yaw) * 1.0 / n,
                       euler.y + 0.4 * math.sin(euler.yaw) * 1.0 / n,
                       euler.yaw - 1.3 / n)
    assert close(integrate(pose, 0.4, -1.3, 1.0), euler, 1e-4)


def test_last_command_is_kept_until_a_new_one():
    sim = Simulator([], Pose2D(), IDEAL)
    sim.set_command(0.2, 0.0)
    run(sim, 1.0)
    run(sim, 1.0)
    assert sim.truth.x == pytest.approx(0.4)
    sim.set_command(0.0, 0.0)
    run(sim, 1.0)
    assert sim.truth.x == pytest.approx(0.4)


def test_non_finite_command_is_rejected_and_previous_kept():
    sim = Simulator([], Pose2D(), IDEAL)
    sim.set_command(0.1, 0.0)
    with pytest.raises(ValueError):
        sim.set_command(float("nan"), 0.0)
    run(sim, 1.0)
    assert sim.truth.x == pytest.approx(0.1)


def test_first_order_lag_reaches_63_percent_after_one_time_constant():
    params = MotorParams(time_constant=0.2, max_linear_acceleration=1e6,
                         max_angular_acceleration=1e6, linear_noise=0.0, angular_noise=0.0,
                         angular_noise_per_speed=0.0, **EXACT)
    drive = DiffDrive(params)
    drive.set_command(0.5, 1.0)
    for _ in range(200):
        drive.step(0.001)
    assert drive.v == pytest.approx(0.5 * (1 - math.exp(-1)), rel=1e-3)
    assert drive.w == pytest.approx(1.0 * (1 - math.exp(-1)), rel=1e-3)


def test_speed_and_acceleration_limits():
    params = MotorParams(time_constant=0.0, max_linear_speed=0.6, max_angular_speed=2.0,
                         max_linear_acceleration=1.0, max_angular_acceleration=4.0,
                         linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0, **EXACT)
    drive = DiffDrive(params)
    drive.set_command(5.0, -9.0)
    drive.step(0.1)
    assert drive.v == pytest.approx(0.1)    # 1 m/s^2 * 0.1 s
    assert drive.w == pytest.approx(-0.4)   # 4 rad/s^2 * 0.1 s
    for _ in range(100):
        drive.step(0.1)
    assert drive.v == pytest.approx(0.6)
    assert drive.w == pytest.approx(-2.0)


def test_noise_is_seeded_and_odometry_plus_map_odom_is_the_truth():
    def drive(seed):
        sim = Simulator([], Pose2D(), MotorParams(linear_noise=0.05, angular_noise=0.05), seed=seed)
        sim.set_command(0.4, 0.3)
        run(sim, 5.0)
        return sim
    a, b, c = drive(1), drive(1), drive(2)
    assert a.truth == b.truth
    assert a.truth != c.truth
    assert not close(a.truth, a.odom, 1e-3)          # slip made the odometry drift
    assert close(a.map_T_odom.compose(a.odom), a.truth, 1e-9)


def test_a_robot_standing_still_does_not_drift_with_noise():
    sim = Simulator([], Pose2D(1.0, 1.0, 1.0), MotorParams(linear_noise=0.5, angular_noise=0.5,
                                                            angular_noise_per_speed=0.5))
    run(sim, 5.0)
    assert sim.truth == Pose2D(1.0, 1.0, 1.0)


def test_teleport_resets_truth_and_odometry_and_forgets_the_command():
    sim = Simulator([], Pose2D(), MotorParams(linear_noise=0.05))
    sim.set_command(0.5, 0.2)
    run(sim, 3.0)
    target = Pose2D(2.0, -1.0, 0.3)
    sim.teleport(target)
    assert sim.truth == target and sim.odom == target
    assert close(sim.map_T_odom, Pose2D(), 1e-12)
    run(sim, 1.0)
    assert sim.truth == target
    assert sim.velocity == (0.0, 0.0)


def test_time_advances_with_steps_only():
    sim = Simulator([], Pose2D(), IDEAL)
    run(sim, 1.0)
    assert sim.time == pytest.approx(1.0)


# -- weak motors: friction, gain errors, quantisation ----------------------------------------------
# Friction only (no lag, no slip, exact gains): deadband 2 cm/s, breakaway 3 cm/s.
FRICTION = dataclasses.replace(IDEAL, deadband=0.02, breakaway_ratio=1.5)
B = FRICTION.wheel_separation


def settle(drive: DiffDrive, steps: int = 5, dt: float = 0.02) -> None:
    for _ in range(steps):
        drive.step(dt)


def test_a_standing_wheel_starts_only_at_its_breakaway():
    breakaway = FRICTION.breakaway_ratio * FRICTION.deadband
    drive = DiffDrive(FRICTION)
    drive.set_command(0.999 * breakaway, 0.0)      # both wheels just below it: nothing moves
    settle(drive, 50)
    assert (drive.v, drive.w) == (0.0, 0.0)
    drive.set_command(breakaway, 0.0)              # at it: both start
    settle(drive)
    assert drive.v == pytest.approx(breakaway) and drive.w == pytest.approx(0.0)


def test_one_wheel_below_its_breakaway_stays_and_the_robot_pivots_about_it():
    # Left wheel 0.01 m/s (below the 0.03 breakaway), right 0.06: only the right one turns.
    left, right = 0.01, 0.06
    drive = DiffDrive(FRICTION)
    drive.set_command(0.5 * (left + right), (right - left) / B)
    settle(drive)
    assert drive.v == pytest.approx(0.5 * right) and drive.w == pytest.approx(right / B)
    assert drive.v - drive.w * 0.5 * B == pytest.approx(0.0, abs=1e-12)


def test_a_turning_wheel_keeps_turning_down_to_its_deadband_and_stops_below_it():
    drive = DiffDrive(FRICTION)
    drive.set_command(0.1, 0.0)
    settle(drive)
    drive.set_command(0.025, 0.0)                  # below the breakaway, above the deadband
    settle(drive)
    assert drive.v == pytest.approx(0.025)         # it turns: kinetic friction only
    drive.set_command(0.019, 0.0)                  # below the deadband: both wheels stop
    settle(drive)
    assert (drive.v, drive.w) == (0.0, 0.0)
    drive.set_command(0.025, 0.0)                  # standing now: 0.025 does not start it again
    settle(drive, 50)
    assert (drive.v, drive.w) == (0.0, 0.0)


def test_a_wheel_slowing_through_the_lag_counts_as_turning_until_nearly_still():
    # With the lag, a wheel told to stop decays; while faster than STANDING_SPEED it still turns,
    # so a command between deadband and breakaway catches it again.
    params = dataclasses.replace(FRICTION, time_constant=0.15)
    drive = DiffDrive(params)
    drive.set_command(0.05, 0.0)
    settle(drive, 100)
    drive.set_command(0.0, 0.0)
    settle(drive, 5)
    assert drive.v > STANDING_SPEED
    drive.set_command(0.025, 0.0)
    settle(drive, 200)
    assert drive.v == pytest.approx(0.025)
    drive.set_command(0.0, 0.0)
    settle(drive, 200)
    assert 0.0 < drive.v < STANDING_SPEED           # stands (exponential tail)
    drive.set_command(0.025, 0.0)
    settle(drive, 50)
    assert drive.v < STANDING_SPEED


@pytest.mark.parametrize("seed", range(10))
def test_the_thesis_search_turn_turns_on_the_default_motors_and_a_slower_one_does_not(seed):
    # 0.15 rad/s asks each wheel for 0.018 m/s, above the default breakaway (0.0156 m/s); 0.10
    # rad/s asks for 0.012: a standing robot does not start. Default motors: lag, slip, gains.
    start = Pose2D(1.0, 2.0, 0.3)
    sim = Simulator([], start, MotorParams(), seed=seed)
    sim.set_command(0.0, 0.15)
    run(sim, 5.0)
    turned = wrap_angle(sim.truth.yaw - start.yaw)
    assert 0.6 < turned < 0.8                       # 0.75 rad, less the lag, +- the gains and slip
    slow = Simulator([], start, MotorParams(), seed=seed)
    slow.set_command(0.0, 0.10)
    run(slow, 5.0)
    assert slow.truth == start and slow.odom == start and slow.velocity == (0.0, 0.0)


def test_the_slowest_approach_crawl_stalls_on_motors_with_a_3_cm_per_s_deadband():
    start = Pose2D()
    weak = Simulator([], start, MotorParams(deadband=0.03), seed=1)
    weak.set_command(0.03, 0.0)         # breakaway 0.039: a standing robot does not start
    run(weak, 5.0)
    assert weak.truth == start and weak.velocity == (0.0, 0.0)
    default = Simulator([], start, MotorParams(), seed=1)
    default.set_command(0.03, 0.0)      # the default deadband (0.012) lets it crawl
    run(default, 5.0)
    assert default.truth.x == pytest.approx(0.15, abs=0.02)


def gain_drive(seed: int, sigma: float = 0.02) -> DiffDrive:
    return DiffDrive(dataclasses.replace(IDEAL, gain_asymmetry=sigma), np.random.default_rng(seed))


def test_gain_asymmetry_curves_a_straight_command_by_the_expected_arc():
    params = dataclasses.replace(IDEAL, gain_asymmetry=0.02)
    start, v, seconds = Pose2D(0.5, -0.5, 0.2), 0.2, 10.0
    sim = Simulator([], start, params, seed=5)
    gl, gr = sim.drive.wheel_gains
    assert gl != 1.0 and gr != 1.0 and gl != gr
    sim.set_command(v, 0.0)
    run(sim, seconds)
    v_exec, w_exec = v * 0.5 * (gl + gr), v * (gr - gl) / params.wheel_separation
    assert sim.velocity == pytest.approx((v_exec, w_exec), abs=1e-12)
    assert close(sim.truth, integrate(start, v_exec, w_exec, seconds), 1e-9)
    assert wrap_angle(sim.truth.yaw - start.yaw) == pytest.approx(w_exec * seconds)
    assert abs(w_exec * seconds) > 1e-3                 # a visible arc, not a rounding error


def test_gain_errors_are_drawn_once_per_stream_the_same_for_the_same_seed():
    assert gain_drive(3).wheel_gains == gain_drive(3).wheel_gains
    assert gain_drive(3).wheel_gains != gain_drive(4).wheel_gains
    # Each wheel's error has sigma gain_asymmetry.
    errors = np.array([gain_drive(seed).wheel_gains for seed in range(2000)]) - 1.0
    assert errors.std() == pytest.approx(0.02, rel=0.1) and abs(errors.mean()) < 0.002
    # A new stream (a run's own) draws them again from it; a command or a teleport does not.
    drive = gain_drive(3)
    drive.rng = np.random.default_rng(4)
    assert drive.wheel_gains == gain_drive(4).wheel_gains
    drive.set_command(0.1, 0.2)
    drive.stop()
    assert drive.wheel_gains == gain_drive(4).wheel_gains
    assert gain_drive(3, sigma=0.0).wheel_gains == (1.0, 1.0)


def test_gain_errors_come_from_the_simulators_seed():
    params = MotorParams()
    a, b = Simulator([], Pose2D(), params, seed=8), Simulator([], Pose2D(), params, seed=8)
    assert a.drive.wheel_gains == b.drive.wheel_gains
    assert a.drive.wheel_gains != Simulator([], Pose2D(), params, seed=9).drive.wheel_gains
    for sim in (a, b):
        sim.set_command(0.2, 0.1)
        run(sim, 3.0)
    assert a.truth == b.truth


def test_the_board_quantises_each_wheel_command():
    params = dataclasses.replace(IDEAL, command_resolution=0.01)
    half = 0.5 * params.wheel_separation
    drive = DiffDrive(params)
    drive.set_command(0.034, 0.0)                   # both wheels 0.034 -> 0.03
    assert drive.wheel_commands() == pytest.approx((0.03, 0.03))
    settle(drive)
    assert drive.v == pytest.approx(0.03) and drive.w == pytest.approx(0.0, abs=1e-12)
    drive.set_command(0.0, 0.3)                     # wheels -+0.036 -> -+0.04
    assert drive.wheel_commands() == pytest.approx((-0.04, 0.04))
    settle(drive)
    assert drive.v == pytest.approx(0.0, abs=1e-12) and drive.w == pytest.approx(0.04 / half)
    drive.set_command(-0.026, 0.0)                  # negative ones to the nearest step too
    assert drive.wheel_commands() == pytest.approx((-0.03, -0.03))
    drive.set_command(0.004, 0.0)                   # below half a step: nothing
    assert drive.wheel_commands() == (0.0, 0.0)


def test_quantisation_then_gain_then_friction():
    # The gains scale the quantised command, and friction judges what the wheel is driven at.
    params = dataclasses.replace(IDEAL, command_resolution=0.01, gain_asymmetry=0.02, deadband=0.02,
                                 breakaway_ratio=1.5)
    drive = DiffDrive(params, np.random.default_rng(5))
    gl, gr = drive.wheel_gains
    drive.set_command(0.034, 0.0)
    assert drive.wheel_commands() == pytest.approx((0.03 * gl, 0.03 * gr))
    settle(drive)
    left, right = [u if abs(u) >= 0.03 else 0.0 for u in (0.03 * gl, 0.03 * gr)]
    expected = (0.5 * (left + right), (right - left) / params.wheel_separation)
    assert (drive.v, drive.w) == pytest.approx(expected)


class OldDiffDrive:
    """The motor model before the weak motors (a first-order lag, accel limits on v and w, slip),
    kept here as the reference of the zero-parameter model."""

    def __init__(self, params: MotorParams, rng: Optional[np.random.Generator] = None):
        self.params = params
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.command = (0.0, 0.0)
        self.v = 0.0
        self.w = 0.0

    def set_command(self, v, w):
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError("velocity command must be finite")
        self.command = (float(v), float(w))

    def stop(self):
        self.command = (0.0, 0.0)
        self.v = self.w = 0.0

    def stall(self, v):
        self.v = v

    def _follow(self, current, target, max_speed, max_accel, dt):
        target = max(-max_speed, min(max_speed, target))
        tau = self.params.time_constant
        alpha = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau)
        limit = max_accel * dt
        return current + max(-limit, min(limit, (target - current) * alpha))

    def step(self, dt):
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


# A command sequence (10 Hz) with slow, fast, reversed and tiny commands, stops and a teleport.
SEQUENCE = [(0.1, 0.3), (0.05, -0.2), (0.0, 0.15), (0.2, 0.0), (0.0, 0.0), (-0.1, 0.5),
            (0.003, 0.01), (0.0, 0.1), (0.01, 0.0), (0.6, -2.0)]


def test_with_every_weak_motor_parameter_0_the_poses_are_the_old_models():
    params = dataclasses.replace(MotorParams(), deadband=0.0, gain_asymmetry=0.0, command_resolution=0.0)
    start = Pose2D(0.5, 0.2, 0.3)
    new = Simulator([], start, params, seed=7)
    old = Simulator([], start, params, seed=7)
    old.drive = OldDiffDrive(params, np.random.default_rng(7))
    for i in range(1500):
        if i % 5 == 0:
            command = SEQUENCE[(i // 5) % len(SEQUENCE)]
            new.set_command(*command)
            old.set_command(*command)
        if i == 700:
            new.teleport(Pose2D(1.0, 1.0, -1.0))
            old.teleport(Pose2D(1.0, 1.0, -1.0))
        new.step(0.02)
        old.step(0.02)
        assert new.truth == old.truth and new.odom == old.odom and new.velocity == old.velocity, i
    assert new.drive.rng.bit_generator.state == old.drive.rng.bit_generator.state


def test_deadband_0_changes_only_by_the_gains_and_the_quantisation():
    # Friction off: the motors head for the gained, quantised command, whatever its size.
    params = dataclasses.replace(IDEAL, deadband=0.0, gain_asymmetry=0.02, command_resolution=0.002)
    drive = DiffDrive(params, np.random.default_rng(2))
    gl, gr = drive.wheel_gains
    drive.set_command(0.002, 0.0)                  # a tiny command still moves
    settle(drive)
    assert drive.v == pytest.approx(0.002 * 0.5 * (gl + gr))


# -- bad parameters --------------------------------------------------------------------------------
@pytest.mark.parametrize("name, value", [
    ("deadband", -0.01), ("deadband", math.inf), ("deadband", math.nan),
    ("breakaway_ratio", 0.9), ("breakaway_ratio", -1.0), ("breakaway_ratio", math.inf),
    ("gain_asymmetry", -0.02), ("gain_asymmetry", math.nan),
    ("command_resolution", -0.002), ("command_resolution", math.inf),
    ("wheel_separation", 0.0), ("wheel_separation", math.inf),
])
def test_a_bad_weak_motor_parameter_is_refused_with_its_name(name, value):
    with pytest.raises(ConfigError, match=f"leela_simulator/motor/{name}"):
        dataclass_from_params(MotorParams, {name: value}, "leela_simulator/motor/", MOTOR_CHECKS)
    with pytest.raises(ConfigError, match=f"motor/{name}"):            # also built directly
        DiffDrive(dataclasses.replace(MotorParams(), **{name: value}))


def test_a_deadband_above_the_top_speed_is_refused():
    params = MotorParams(deadband=0.7, max_linear_speed=0.6)
    with pytest.raises(ConfigError, match="leela_simulator/motor/deadband.*max_linear_speed"):
        check_motor_params(params, "leela_simulator/motor/")
    with pytest.raises(ConfigError, match="motor/deadband"):
        Simulator([], Pose2D(), params)
    check_motor_params(MotorParams(deadband=0.6, max_linear_speed=0.6))
    check_motor_params(MotorParams())
