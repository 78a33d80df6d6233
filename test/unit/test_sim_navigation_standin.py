"""The move_base stand-in's goal driving (leela_docking.sim.navigation_standin)."""
import math

import numpy as np
import pytest

from leela_docking.geometry import Pose2D, wrap_angle
from leela_docking.sim.diff_drive import MotorParams
from leela_docking.sim.navigation_standin import (GoalDriver, NavigationParams, Phase,
                                                  drive_command, perturbed_goal)
from leela_docking.sim.simulator import Simulator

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
