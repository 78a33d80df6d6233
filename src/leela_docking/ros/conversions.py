"""Conversions between geometry_msgs and the core's ``Pose2D`` / ``Transform3D``.

A ``Pose2D`` taken from a 3D message keeps x, y and the yaw of the orientation, dropping z, roll
and pitch. A zero or non-finite quaternion raises ValueError (say which message in the caller).
"""
from __future__ import annotations

import math

from geometry_msgs.msg import Point, Pose, Quaternion, Transform, Twist, Vector3

from ..core.geometry import Pose2D, Transform3D, is_finite, quaternion_from_yaw, yaw_from_quaternion


def _checked_quaternion(q) -> tuple:
    values = (q.x, q.y, q.z, q.w)
    if not is_finite(*values) or math.sqrt(sum(v * v for v in values)) < 1e-9:
        raise ValueError(f"invalid quaternion {values}")
    return values


def pose2d_from_pose(pose: Pose) -> Pose2D:
    """geometry_msgs/Pose -> Pose2D (x, y, yaw)."""
    if not is_finite(pose.position.x, pose.position.y):
        raise ValueError(f"non-finite position ({pose.position.x}, {pose.position.y})")
    return Pose2D(pose.position.x, pose.position.y, yaw_from_quaternion(*_checked_quaternion(pose.orientation)))


def pose2d_from_transform(transform: Transform) -> Pose2D:
    """geometry_msgs/Transform (e.g. TransformStamped.transform) -> Pose2D (x, y, yaw)."""
    t = transform.translation
    if not is_finite(t.x, t.y):
        raise ValueError(f"non-finite translation ({t.x}, {t.y})")
    return Pose2D(t.x, t.y, yaw_from_quaternion(*_checked_quaternion(transform.rotation)))


def pose_from_pose2d(pose: Pose2D, z: float = 0.0) -> Pose:
    """Pose2D -> geometry_msgs/Pose at height ``z`` (m)."""
    return Pose(Point(pose.x, pose.y, z), Quaternion(*quaternion_from_yaw(pose.yaw)))


def transform_from_pose2d(pose: Pose2D, z: float = 0.0) -> Transform:
    """Pose2D -> geometry_msgs/Transform (for a TransformStamped)."""
    return Transform(Vector3(pose.x, pose.y, z), Quaternion(*quaternion_from_yaw(pose.yaw)))


def transform3d_from_transform(transform: Transform) -> Transform3D:
    t = transform.translation
    if not is_finite(t.x, t.y, t.z):
        raise ValueError(f"non-finite translation ({t.x}, {t.y}, {t.z})")
    return Transform3D.from_quaternion((t.x, t.y, t.z), _checked_quaternion(transform.rotation))


def transform3d_from_pose(pose: Pose) -> Transform3D:
    p = pose.position
    if not is_finite(p.x, p.y, p.z):
        raise ValueError(f"non-finite position ({p.x}, {p.y}, {p.z})")
    return Transform3D.from_quaternion((p.x, p.y, p.z), _checked_quaternion(pose.orientation))


def pose_from_transform3d(transform: Transform3D) -> Pose:
    t = transform.translation
    return Pose(Point(float(t[0]), float(t[1]), float(t[2])), Quaternion(*transform.quaternion()))


def transform_from_transform3d(transform: Transform3D) -> Transform:
    t = transform.translation
    return Transform(Vector3(float(t[0]), float(t[1]), float(t[2])), Quaternion(*transform.quaternion()))


def twist(v: float = 0.0, w: float = 0.0) -> Twist:
    """A planar velocity command: ``v`` (m/s) along base_link x, ``w`` (rad/s) about z."""
    msg = Twist()
    msg.linear.x = float(v)
    msg.angular.z = float(w)
    return msg
