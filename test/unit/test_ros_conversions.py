"""Message <-> core conversions (leela_docking.ros.conversions); needs geometry_msgs."""
import math

import numpy as np
import pytest

pytest.importorskip("geometry_msgs.msg")

from geometry_msgs.msg import Pose, Quaternion, Transform

from leela_docking.core.geometry import Pose2D, Transform3D, rotation_from_quaternion
from leela_docking.ros.conversions import (pose2d_from_pose, pose2d_from_transform, pose_from_pose2d,
                                           pose_from_transform3d, transform3d_from_pose,
                                           transform3d_from_transform, transform_from_pose2d,
                                           transform_from_transform3d, twist)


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
