import math

import pytest
from hypothesis import assume, given, strategies as st

from leela_docking.errors import ConfigError
from leela_docking.geometry import Pose2D, wrap_angle
from leela_docking.guidance import TargetPoint, VARIANTS, arc_to_target, make_guidance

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
    assert VARIANTS == ("1", "2a", "2b", "3a", "3b")


def test_arc_that_loses_the_marker_anyway_takes_the_nearest_target():
    # Far off the normal the arc's first heading points away from the station at any T.
    assert TargetPoint("3b", 0.30, 0.05, view_angle=0.35).place_target(Pose2D(0.9, 0.25, math.pi)) == 0.30
