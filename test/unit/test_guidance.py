import math

import pytest
from hypothesis import assume, given, strategies as st

from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.core.guidance import (HANDOVER_HEADING, GracefulParams, TargetPoint, VARIANTS,
                                         arc_to_target, graceful_curvature, make_guidance)

MATING = Pose2D(0.18, 0.0, math.pi)


def travel_arc(start: Pose2D, curvature: float, length: float) -> Pose2D:
    """Exact end pose after ``length`` m on an arc of constant ``curvature`` from ``start``."""
    if abs(curvature) < 1e-12:
        return start.compose(Pose2D(length, 0.0, 0.0))
    a = curvature * length
    return start.compose(Pose2D(math.sin(a) / curvature, (1 - math.cos(a)) / curvature, a))


@given(st.floats(0.5, 1.5), st.floats(-0.5, 0.5), st.floats(0.3, 0.45))
def test_arc_ends_at_target_facing_the_station(x, y, t):
    assume(abs(y) > 1e-3)
    heading, curvature, length = arc_to_target(Pose2D(x, y, 0.0), t)
    end = travel_arc(Pose2D(x, y, heading), curvature, length)
    assert end.x == pytest.approx(t, abs=1e-6) and end.y == pytest.approx(0.0, abs=1e-6)
    assert abs(wrap_angle(end.yaw - math.pi)) < 1e-6


def test_arc_on_the_normal_is_the_straight_line():
    heading, curvature, length = arc_to_target(Pose2D(0.8, 0.0, 0.3), 0.45)
    assert curvature == 0.0 and length == pytest.approx(0.35) and abs(wrap_angle(heading - math.pi)) < 1e-12


def test_2a_aims_at_target_then_at_the_centre_marker():
    g = make_guidance("2a", 0.45, 0.05)
    robot = Pose2D(0.8, 0.2, math.pi)
    aim = g.aim(robot, MATING)
    assert aim.phase == "target_point"
    assert aim.heading_error == pytest.approx(wrap_angle(math.atan2(-0.2, -0.35) - math.pi))
    aim = g.aim(Pose2D(0.46, 0.01, math.pi), MATING)
    assert aim.phase == "centre_marker"
    # Once on the final leg it stays there, even if the estimate jumps back out.
    assert g.aim(Pose2D(0.8, 0.2, math.pi), MATING).phase == "centre_marker"
    g.reset()
    assert g.aim(Pose2D(0.8, 0.2, math.pi), MATING).phase == "target_point"


@pytest.mark.parametrize("variant, robot", [("2b", Pose2D(0.9, 0.25, math.pi)),
                                            ("3b", Pose2D(0.9, 0.08, math.pi))])
def test_farthest_target_keeps_the_centre_marker_at_the_view_angle(variant, robot):
    g = TargetPoint(variant, 0.30, 0.05, view_angle=0.35)
    t = g.place_target(robot)
    assert 0.30 < t < 0.85
    heading = g._heading_to(robot, t)
    assert abs(wrap_angle(heading - robot.bearing_to(0.0, 0.0))) == pytest.approx(0.35, abs=1e-6)
    # Further out than 2a's fixed point, which is the nearest allowed.
    assert t > TargetPoint("2a", 0.30, 0.05).place_target(robot)


def test_farthest_target_on_the_normal_is_just_ahead_of_the_robot():
    assert TargetPoint("2b", 0.3, 0.05).place_target(Pose2D(0.9, 0.0, math.pi)) == pytest.approx(0.85)


def test_arc_variant_feeds_curvature_forward():
    aim = make_guidance("3a", 0.45, 0.05).aim(Pose2D(0.9, 0.2, math.pi), MATING)
    assert aim.phase == "arc_to_target" and aim.curvature != 0.0


def test_unknown_variant():
    with pytest.raises(ConfigError, match="guidance"):
        make_guidance("4", 0.45, 0.05)
    assert VARIANTS == ("1", "2a", "2b", "3a", "3b", "graceful")


def test_arc_that_loses_the_marker_anyway_takes_the_nearest_target():
    # Far off the normal the arc's first heading points away from the station at any T.
    assert TargetPoint("3b", 0.30, 0.05, view_angle=0.35).place_target(Pose2D(0.9, 0.25, math.pi)) == 0.30


# -- graceful: the smooth control law --------------------------------------------------------------
def test_graceful_on_the_normal_drives_straight():
    curvature, r = graceful_curvature(Pose2D(0.9, 0.0, math.pi), Pose2D(0.28, 0.0, math.pi), 3.0, 2.0)
    assert curvature == pytest.approx(0.0, abs=1e-12) and r == pytest.approx(0.62)


def test_graceful_turns_toward_the_normal_from_either_side():
    target = Pose2D(0.28, 0.0, math.pi)
    left = graceful_curvature(Pose2D(1.0, 0.3, math.pi), target, 3.0, 2.0)[0]
    right = graceful_curvature(Pose2D(1.0, -0.3, math.pi), target, 3.0, 2.0)[0]
    # Heading pi at y > 0: turning left (+) points the robot toward -y, the normal.
    assert left > 0.0 and right == pytest.approx(-left)


def drive(guidance, start, dt=0.05, limit=60.0):
    """An ideal unicycle following the guidance as the core steers it: the docking defaults'
    heading control up to the mating start, then the mating speed with its heading correction
    (DockingStateMachine._mating) up to contact: (the pose where the final leg started, the
    pose at contact); None for one never reached."""
    from leela_docking.core.control import heading_control
    from leela_docking.core.docking import DockingParams
    from leela_docking.sim.diff_drive import integrate
    p = DockingParams()
    params, robot, handover = p.heading_params(), start, None
    for _ in range(int(limit / dt)):
        if robot.x <= MATING.x:
            return handover, robot
        aim = guidance.aim(robot, MATING)
        if aim.phase == "centre_marker" and handover is None:
            handover = robot
        if robot.x - MATING.x > p.mating_start_distance:
            cmd = heading_control(aim.heading_error, aim.distance - p.mating_start_distance, params,
                                  speed=aim.speed, curvature=aim.curvature)
        else:
            cmd = heading_control(aim.heading_error, math.inf, params, speed=p.mating_speed,
                                  curvature=aim.curvature)._replace(linear=p.mating_speed)
        robot = integrate(robot, cmd.linear, cmd.angular, dt)
    return handover, None


@pytest.mark.parametrize("distance", [0.6, 0.8, 1.1, 1.5])
@pytest.mark.parametrize("off_normal_deg", [-60, -30, 0, 30, 60])
@pytest.mark.parametrize("heading_off_deg", [-30, 0, 30])
def test_graceful_converges_onto_the_normal_from_a_grid_of_starts(distance, off_normal_deg, heading_off_deg):
    """Most of the wide suite's funnel (0.6-1.5 m from the face, +-60 deg off the normal, heading
    +-30 deg from facing the station): the final leg starts near the staging point, roughly
    facing the station, and the robot reaches contact with its plates on the normal and facing
    the station."""
    a = math.radians(off_normal_deg)
    x, y = distance * math.cos(a), distance * math.sin(a)
    facing = math.atan2(-y, -x)
    from leela_docking.core.docking import DockingParams
    params = DockingParams().graceful_params()       # the law as the core runs it
    g = make_guidance("graceful", 0.45, 0.05, graceful=params)
    handover, end = drive(g, Pose2D(x, y, wrap_angle(facing + math.radians(heading_off_deg))))
    assert handover is not None, "the final leg never started"
    assert handover.distance_to(MATING.x + params.final_distance, 0.0) <= params.handover_distance + 0.01
    assert abs(wrap_angle(handover.yaw - math.pi)) <= HANDOVER_HEADING
    assert end is not None, "contact was never reached"
    plates_y = end.y + 0.18 * math.sin(end.yaw)
    assert abs(plates_y) < 0.002                        # m off the normal
    assert abs(wrap_angle(end.yaw - math.pi)) < math.radians(1.0)


# -- the final leg ---------------------------------------------------------------------------------
def final_leg_to_contact(lookahead, start, dt=0.02):
    """An ideal unicycle on graceful's final leg from ``start`` (handed over at once) to contact,
    steered as the core steers it (``drive``)."""
    g = make_guidance("graceful", 0.45, 0.05, graceful=GracefulParams(final_lookahead=lookahead))
    handover, contact = drive(g, start, dt=dt, limit=20.0)
    assert handover == start, "the final leg did not start at once"
    assert contact is not None, "contact was never reached"
    return contact


def test_final_leg_aims_at_the_marker_or_at_the_normal_ahead():
    robot = Pose2D(0.36, 0.006, math.pi)
    at_marker = make_guidance("graceful", 0.45, 0.05, graceful=GracefulParams(handover_distance=1.0))
    ahead = make_guidance("graceful", 0.45, 0.05, graceful=GracefulParams(handover_distance=1.0,
                                                                           final_lookahead=0.15))
    assert at_marker.aim(robot, MATING).heading_error == pytest.approx(
        wrap_angle(robot.bearing_to(0.0, 0.0) - math.pi))
    assert ahead.aim(robot, MATING).heading_error == pytest.approx(
        wrap_angle(robot.bearing_to(0.21, 0.0) - math.pi))
    # Within the lookahead of the face it aims at the face itself, never behind it.
    near = Pose2D(0.1, 0.006, math.pi)
    assert ahead.aim(near, MATING).heading_error == pytest.approx(wrap_angle(near.bearing_to(0.0, 0.0) - math.pi))


@pytest.mark.parametrize("lateral", [0.003, 0.006, -0.01])
@pytest.mark.parametrize("heading_off_deg", [-10, 0, 10])
def test_final_leg_with_a_lookahead_steers_onto_the_normal(lateral, heading_off_deg):
    """Handed over a few mm off the normal at 0.36 m: straight at the marker, the robot keeps
    pointing at it and reaches the face about as far off the normal as the line of sight leaves
    it; aiming 0.15 m ahead on the normal, it steers onto the normal, reaching the face at most
    60 % as far off, or within 1 mm (and, over these starts, turned less on average: the next
    test)."""
    start = Pose2D(0.36, lateral, wrap_angle(math.pi + math.radians(heading_off_deg)))
    at_marker, ahead = final_leg_to_contact(0.0, start), final_leg_to_contact(0.15, start)
    assert abs(ahead.y) <= max(0.6 * abs(at_marker.y), 0.001)


def test_final_leg_with_a_lookahead_arrives_turned_less_on_average():
    starts = [Pose2D(0.36, y, wrap_angle(math.pi + math.radians(h)))
              for y in (0.003, 0.006, -0.01) for h in (-10, 0, 10)]
    def mean_turn(lookahead):
        return sum(abs(wrap_angle(final_leg_to_contact(lookahead, s).yaw - math.pi)) for s in starts) / len(starts)
    assert mean_turn(0.15) < 0.9 * mean_turn(0.0)


def test_a_negative_final_lookahead_is_refused():
    from leela_docking.core.docking import DockingParams
    with pytest.raises(ConfigError, match="graceful_final_lookahead"):
        DockingParams.from_params({"graceful_final_lookahead": -0.1})
