"""Conversions between messages and the core's types: geometry_msgs and ``Pose2D`` /
``Transform3D``, and the sensor_msgs/BatteryState the nodes publish.

A ``Pose2D`` taken from a 3D message keeps x, y and the yaw of the orientation, dropping z, roll
and pitch. A non-finite value or a zero quaternion raises ValueError (say which message in the
caller), so no node takes a NaN into its state.
"""
from __future__ import annotations

import math
from typing import Tuple

from geometry_msgs.msg import Point, Pose, Quaternion, Transform, Twist, Vector3
from geometry_msgs.msg import Pose2D as Pose2DMsg
from sensor_msgs.msg import BatteryState

from ..core.geometry import Pose2D, Transform3D, is_finite, quaternion_from_yaw, yaw_from_quaternion


def _checked_quaternion(q, zero_is_identity: bool = False) -> tuple:
    values = (q.x, q.y, q.z, q.w)
    if not is_finite(*values):
        raise ValueError(f"invalid quaternion {values}")
    if math.sqrt(sum(v * v for v in values)) < 1e-9:
        if zero_is_identity:
            return 0.0, 0.0, 0.0, 1.0
        raise ValueError(f"invalid quaternion {values}")
    return values


def pose2d_from_pose(pose: Pose, zero_is_identity: bool = False) -> Pose2D:
    """geometry_msgs/Pose -> Pose2D (x, y, yaw). ``zero_is_identity``: an all-zero quaternion (an
    orientation left unset, as in hand-made markers and maps, which rviz draws unrotated) is yaw 0
    instead of an error."""
    if not is_finite(pose.position.x, pose.position.y):
        raise ValueError(f"non-finite position ({pose.position.x}, {pose.position.y})")
    q = _checked_quaternion(pose.orientation, zero_is_identity)
    return Pose2D(pose.position.x, pose.position.y, yaw_from_quaternion(*q))


def pose2d_from_msg(msg: Pose2DMsg) -> Pose2D:
    """geometry_msgs/Pose2D -> Pose2D (x, y, theta as yaw)."""
    if not is_finite(msg.x, msg.y, msg.theta):
        raise ValueError(f"non-finite pose {(msg.x, msg.y, msg.theta)}")
    return Pose2D(msg.x, msg.y, msg.theta)


def pose2d_msg(pose: Pose2D) -> Pose2DMsg:
    """Pose2D -> geometry_msgs/Pose2D."""
    return Pose2DMsg(pose.x, pose.y, pose.yaw)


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


def translation_quaternion(transform: Transform) -> Tuple[Tuple[float, float, float], Tuple[float, float, float, float]]:
    """geometry_msgs/Transform -> its translation (x, y, z) and quaternion (x, y, z, w), checked."""
    t = transform.translation
    if not is_finite(t.x, t.y, t.z):
        raise ValueError(f"non-finite translation ({t.x}, {t.y}, {t.z})")
    return (t.x, t.y, t.z), _checked_quaternion(transform.rotation)


def transform3d_from_transform(transform: Transform) -> Transform3D:
    return Transform3D.from_quaternion(*translation_quaternion(transform))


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


def battery_state(stamp, frame_id: str, location: str, voltage: float, current: float, status: int, health: int,
                  present: bool, design_capacity: float, charge: float = math.nan, capacity: float = math.nan,
                  percentage: float = math.nan) -> BatteryState:
    """The sensor_msgs/BatteryState of dock_connector and leela_simulator, one convention for both:
    voltage V, current A (+ = into the battery), charge and capacities Ah, percentage 0..1, NaN
    for what is not measured (temperature always), technology UNKNOWN (Leela's is lead-acid,
    which the message has no constant for); ``status`` and ``health`` its POWER_SUPPLY_ values."""
    msg = BatteryState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.voltage = voltage
    msg.current = current
    msg.temperature = math.nan
    msg.charge = charge
    msg.capacity = capacity
    msg.design_capacity = design_capacity
    msg.percentage = percentage
    msg.power_supply_status = int(status)
    msg.power_supply_health = int(health)
    msg.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_UNKNOWN
    msg.present = present
    msg.location = location
    return msg
