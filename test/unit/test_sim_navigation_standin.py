"""The move_base stand-in's goal driving (leela_docking.sim.navigation_standin)."""
import math

import numpy as np
import pytest

from leela_docking.core.config import package_file
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.core.room import load_room
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.sim.navigation_standin import (GoalDriver, NavigationParams, Phase, drive_command,
                                                  make_planner, perturbed_goal)
from leela_docking.sim.simulator import Simulator
from leela_docking.core.station import StationDatabase

PARAMS = NavigationParams()


def drive_to(goal, start, rng=None, motor=None, limit_s=60.0):
    """Closed loop: 10 Hz controller, 50 Hz physics with the default motor lag."""
    sim = Simulator([], start, motor or MotorParams(linear_noise=0.0, angular_noise=0.0,
                                                    angular_noise_per_speed=0.0))
    driver = GoalDriver(goal, PARAMS, rng)
    for i in range(int(limit_s * 10)):
        command = driver.step(sim.truth)
        sim.set_command(command.v, command.w)
        if command.done:
            break
        for _ in range(5):
            sim.step(0.02)
    for _ in range(50):   # the zero command lets the motor lag settle
        sim.step(0.02)
    return driver, sim.truth


def test_first_it_turns_in_place_toward_the_goal():
    c = drive_command(Pose2D(0, 0, 0), Pose2D(0, 2, 0), Phase.TURN_TO_GOAL, PARAMS)
    assert c.v == 0.0 and c.w > 0 and not c.done
    c = drive_command(Pose2D(0, 0, 0), Pose2D(0, -2, 0), Phase.TURN_TO_GOAL, PARAMS)
    assert c.v == 0.0 and c.w < 0


def test_it_drives_forward_when_facing_the_goal_and_turns_again_when_past_it():
    c = drive_command(Pose2D(0, 0, 0), Pose2D(2, 0.01, 0), Phase.TURN_TO_GOAL, PARAMS)
    assert c.phase == Phase.DRIVE and c.v == pytest.approx(PARAMS.max_linear_speed)
    c = drive_command(Pose2D(2.2, 0, 0), Pose2D(2, 0, 0), Phase.DRIVE, PARAMS)
    assert c.v == 0.0 and c.phase == Phase.TURN_TO_GOAL


def test_at_the_position_it_turns_to_the_goal_yaw_then_is_done():
    c = drive_command(Pose2D(1, 1, 0), Pose2D(1.01, 1, 1.0), Phase.DRIVE, PARAMS)
    assert c.v == 0.0 and c.w > 0 and c.phase == Phase.TURN_TO_YAW
    c = drive_command(Pose2D(1, 1, 0.99), Pose2D(1.01, 1, 1.0), Phase.TURN_TO_YAW, PARAMS)
    assert c.done and c.v == 0.0 and c.w == 0.0


@pytest.mark.parametrize("start", [Pose2D(0, 0, 0), Pose2D(2, 1, 2.5), Pose2D(-1, 0.5, -1.0)])
def test_without_offset_it_reaches_the_goal_within_tolerances(start):
    goal = Pose2D(0.66, -0.69, math.pi)
    driver, final = drive_to(goal, start)
    assert driver.done
    # The motor lag adds a little overshoot after the stop command.
    assert final.distance_to(goal.x, goal.y) < PARAMS.xy_tolerance + 0.02
    assert abs(wrap_angle(final.yaw - goal.yaw)) < PARAMS.yaw_tolerance + 0.03


def test_with_offset_arrivals_scatter_like_move_base():
    goal = Pose2D(0.66, -0.69, math.pi)
    rng = np.random.default_rng(3)
    errors, yaw_errors = [], []
    for i in range(20):
        driver, final = drive_to(goal, Pose2D(2.0, 0.5, 0.0), rng)
        assert driver.done
        errors.append(final.distance_to(goal.x, goal.y))
        yaw_errors.append(abs(wrap_angle(final.yaw - goal.yaw)))
    assert 0.02 < np.mean(errors) < 0.10
    assert max(errors) < 0.2
    assert math.degrees(max(yaw_errors)) < 8.0


def test_perturbed_goal_statistics():
    rng = np.random.default_rng(0)
    goals = np.array([perturbed_goal(Pose2D(1, 2, 3), PARAMS, rng) for _ in range(4000)])
    assert goals[:, 0].mean() == pytest.approx(1.0, abs=0.005)
    assert goals[:, 1].std() == pytest.approx(PARAMS.position_sigma, rel=0.1)
    yaw_dev = np.degrees([wrap_angle(y - 3.0) for y in goals[:, 2]])
    assert np.std(yaw_dev) == pytest.approx(PARAMS.yaw_sigma_deg, rel=0.1)
    exact = NavigationParams(position_sigma=0.0, yaw_sigma_deg=0.0)
    assert perturbed_goal(Pose2D(1, 2, 3), exact, rng) == Pose2D(1, 2, wrap_angle(3.0))


# -- planning round the stations' bodies ------------------------------------------------------
STATIONS = StationDatabase.from_yaml_file(package_file("config", "stations.yaml"))
ROOM = load_room()
PLANNER = make_planner(STATIONS, ROOM, PARAMS)
APPROACH = STATIONS.get("room301").approach_pose()
QUIET = MotorParams(linear_noise=0.0, angular_noise=0.0, angular_noise_per_speed=0.0)


def follow(goal, start, planner, rng=None, motor=QUIET, limit_s=120.0):
    """Closed loop among the stations in the room: 10 Hz controller, 50 Hz physics. Returns the
    driver, the simulator and the ground-truth poses of every physics step."""
    sim = Simulator(STATIONS, start, motor, room=ROOM)
    driver = GoalDriver(goal, PARAMS, rng, planner)
    poses = [sim.truth]
    for _ in range(int(limit_s * 10)):
        command = driver.step(sim.truth)
        sim.set_command(command.v, command.w)
        if command.done or driver.aborted:
            break
        for _ in range(5):
            sim.step(0.02)
            poses.append(sim.truth)
    for _ in range(50):
        sim.step(0.02)
        poses.append(sim.truth)
    return driver, sim, poses


def footprint_gap(station, pose):
    """Least gap (m) between the robot's footprint at ``pose`` and the station's body box (< 0:
    they overlap)."""
    from leela_docking.sim.world import box_at, penetration
    robot = box_at(pose, load_robot_geometry().footprint)
    return -penetration(robot, box_at(station.pose, station.body()))


@pytest.mark.parametrize("x", [1.9, 2.1, 2.4])
def test_it_drives_round_room301_middle_to_room301s_approach_point(x):
    start = Pose2D(x, -0.69, math.pi)
    middle = STATIONS.get("room301_middle")
    assert footprint_gap(middle, start) > 0.0
    driver, sim, poses = follow(APPROACH, start, PLANNER)
    assert driver.done and len(driver.waypoints) > 1
    assert sim.truth.distance_to(APPROACH.x, APPROACH.y) < PARAMS.xy_tolerance + 0.02
    assert abs(wrap_angle(sim.truth.yaw - APPROACH.yaw)) < PARAMS.yaw_tolerance + 0.03
    # Round it, not through it: the body never touched, nothing hit; once away from the start
    # (where it turns 6 cm or more off the face) the body stays about the clearance away.
    assert min(footprint_gap(middle, p) for p in poses) > 0.005
    away = [p for p in poses if p.distance_to(start.x, start.y) > 0.25]
    assert min(footprint_gap(middle, p) for p in away) > PARAMS.clearance - 0.02
    assert sim.collisions == 0
    # Without the planner it drives straight at the station, whose face stops it.
    driver, sim, poses = follow(APPROACH, start, None, limit_s=20.0)
    assert not driver.done and sim.truth.x > middle.pose.x


def test_a_clear_straight_line_drives_exactly_as_without_a_planner():
    start = ROOM.far_points_of("room301")[0]
    runs = [follow(APPROACH, start, planner, np.random.default_rng(5), MotorParams())
            for planner in (None, PLANNER)]
    assert runs[1][0].waypoints == [runs[1][0].aim]
    assert runs[0][2] == runs[1][2]          # every pose of the way the same
    assert runs[0][0].aim == runs[1][0].aim


def test_a_goal_without_a_path_aborts_with_move_bases_message():
    inside = STATIONS.get("room301_middle").pose.compose(Pose2D(-0.1, 0.0, 0.0))
    driver = GoalDriver(inside, PARAMS, None, PLANNER)
    command = driver.step(Pose2D(2.5, 0.5, 0.0))
    assert driver.aborted and not driver.done
    assert (command.v, command.w, command.done) == (0.0, 0.0, False)
    assert "no valid plan" in driver.message and "room301_middle" in driver.message
    assert driver.step(Pose2D(2.5, 0.5, 0.0)).phase == Phase.ABORTED     # it stays aborted
