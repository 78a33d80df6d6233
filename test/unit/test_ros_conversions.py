"""Message <-> core conversions (leela_docking.ros.conversions); needs geometry_msgs."""
import math

import numpy as np
import pytest

pytest.importorskip("geometry_msgs.msg")

from geometry_msgs.msg import Pose, Pose2D as Pose2DMsg, Quaternion, Transform, Vector3
from sensor_msgs.msg import BatteryState

from leela_docking.core.geometry import Pose2D, Transform3D, rotation_from_quaternion
from leela_docking.ros.conversions import (battery_state, pose2d_from_msg, pose2d_from_pose, pose2d_from_transform,
                                           pose2d_msg, pose_from_pose2d, pose_from_transform3d, transform3d_from_pose,
                                           transform3d_from_transform, transform_from_pose2d,
                                           transform_from_transform3d, translation_quaternion, twist)

NAN, INF = float("nan"), float("inf")


def test_pose2d_round_trips_through_pose_and_transform():
    p = Pose2D(1.5, -0.25, 2.9)
    msg = pose_from_pose2d(p, z=0.3)
    assert msg.position.z == 0.3
    assert pose2d_from_pose(msg) == pytest.approx(p)
    assert pose2d_from_transform(transform_from_pose2d(p)) == pytest.approx(p)


def test_yaw_quaternion_is_about_z():
    msg = pose_from_pose2d(Pose2D(0, 0, math.pi / 2))
    q = msg.orientation
    assert (q.x, q.y) == (0.0, 0.0)
    assert q.z == pytest.approx(math.sqrt(0.5)) and q.w == pytest.approx(math.sqrt(0.5))


def test_transform3d_round_trips():
    q = np.array([0.1, -0.3, 0.5, 0.8])
    q /= np.linalg.norm(q)
    t = Transform3D(rotation_from_quaternion(*q), np.array([0.1, 0.2, 0.3]))
    back = transform3d_from_pose(pose_from_transform3d(t))
    assert back.rotation == pytest.approx(t.rotation)
    assert back.translation == pytest.approx(t.translation)
    back = transform3d_from_transform(transform_from_transform3d(t))
    assert back.rotation == pytest.approx(t.rotation)


def test_invalid_quaternion_and_position_raise():
    msg = Pose()  # all-zero quaternion
    with pytest.raises(ValueError):
        pose2d_from_pose(msg)
    msg.orientation = Quaternion(0, 0, 0, 1)
    msg.position.x = float("nan")
    with pytest.raises(ValueError):
        pose2d_from_pose(msg)
    with pytest.raises(ValueError):
        transform3d_from_transform(Transform())


def test_twist_is_planar():
    t = twist(0.2, -0.5)
    assert (t.linear.x, t.linear.y, t.angular.z, t.angular.x) == (0.2, 0.0, -0.5, 0.0)


def test_an_unset_orientation_is_yaw_0_only_where_asked():
    msg = Pose()
    msg.position.x = 1.5
    assert pose2d_from_pose(msg, zero_is_identity=True) == (1.5, 0.0, 0.0)
    for bad in (Quaternion(0, 0, NAN, 1), Quaternion(0, 0, 0, INF)):
        msg.orientation = bad
        with pytest.raises(ValueError, match="invalid quaternion"):
            pose2d_from_pose(msg, zero_is_identity=True)
    msg.orientation, msg.position.y = Quaternion(0, 0, 0, 1), INF
    with pytest.raises(ValueError, match="non-finite position"):
        pose2d_from_pose(msg, zero_is_identity=True)


def test_pose2d_messages_round_trip_and_non_finite_ones_are_refused():
    msg = pose2d_msg(Pose2D(1.0, -2.0, 0.5))
    assert isinstance(msg, Pose2DMsg) and (msg.x, msg.y, msg.theta) == (1.0, -2.0, 0.5)
    assert pose2d_from_msg(msg) == Pose2D(1.0, -2.0, 0.5)
    for bad in (Pose2DMsg(NAN, 0, 0), Pose2DMsg(0, INF, 0), Pose2DMsg(0, 0, NAN)):
        with pytest.raises(ValueError, match="non-finite pose"):
            pose2d_from_msg(bad)


def test_translation_quaternion_refuses_what_the_mount_cannot_use():
    t = Transform(Vector3(0.1, 0.0, 0.2), Quaternion(1, 0, 0, 0))
    assert translation_quaternion(t) == ((0.1, 0.0, 0.2), (1, 0, 0, 0))
    for bad in (Transform(Vector3(0, 0, NAN), Quaternion(0, 0, 0, 1)), Transform(Vector3(), Quaternion(0, 0, 0, 0)),
                Transform(Vector3(), Quaternion(0, 0, INF, 1))):
        with pytest.raises(ValueError):
            translation_quaternion(bad)
        with pytest.raises(ValueError):
            transform3d_from_transform(bad)


def test_battery_state_fields():
    msg = battery_state("stamp", "battery", "dock_connector", 13.2, -0.5, BatteryState.POWER_SUPPLY_STATUS_CHARGING,
                        BatteryState.POWER_SUPPLY_HEALTH_GOOD, present=False, design_capacity=7.2)
    assert (msg.header.stamp, msg.header.frame_id, msg.location) == ("stamp", "battery", "dock_connector")
    assert (msg.voltage, msg.current, msg.design_capacity, msg.present) == (13.2, -0.5, 7.2, False)
    assert all(math.isnan(v) for v in (msg.temperature, msg.charge, msg.capacity, msg.percentage))
    assert (msg.power_supply_status, msg.power_supply_health, msg.power_supply_technology) == (
        BatteryState.POWER_SUPPLY_STATUS_CHARGING, BatteryState.POWER_SUPPLY_HEALTH_GOOD,
        BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN)
    full = battery_state("s", "b", "leela_simulator", 13.6, 0.1, 4, 1, present=True, design_capacity=7.2,
                         charge=7.0, capacity=7.2, percentage=0.97)
    assert (full.charge, full.capacity, full.percentage, full.power_supply_status) == (7.0, 7.2, 0.97, 4)
    assert math.isnan(full.temperature) and full.present
