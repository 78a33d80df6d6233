"""Motors, kinematics, odometry and teleport of the simulator (leela_docking.sim)."""
import math

import pytest

from leela_docking.geometry import Pose2D, wrap_angle
from leela_docking.sim.diff_drive import DiffDrive, MotorParams, integrate
from leela_docking.sim.simulator import Simulator

IDEAL = MotorParams(time_constant=0.0, max_linear_speed=10.0, max_angular_speed=10.0,
                    max_linear_acceleration=1e6, max_angular_acceleration=1e6,
                    linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0)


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
    # v = 0.5 m/s, w = 0.5 rad/s: radius 1 m around (x0 - sin(yaw0), y0 + cos(yaw0)).
    start = Pose2D(0.0, 0.0, 0.0)
    sim = Simulator([], start, IDEAL)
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
                         angular_noise_per_speed=0.0)
    drive = DiffDrive(params)
    drive.set_command(0.5, 1.0)
    for _ in range(200):
        drive.step(0.001)
    assert drive.v == pytest.approx(0.5 * (1 - math.exp(-1)), rel=1e-3)
    assert drive.w == pytest.approx(1.0 * (1 - math.exp(-1)), rel=1e-3)


def test_speed_and_acceleration_limits():
    params = MotorParams(time_constant=0.0, max_linear_speed=0.6, max_angular_speed=2.0,
                         max_linear_acceleration=1.0, max_angular_acceleration=4.0,
                         linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0)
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
