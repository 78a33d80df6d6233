"""simulator/bodies (visualization_msgs/MarkerArray): the bodies the simulated cameras see
besides the stations (sim.obstacles: the robots' footprint boxes and the run-time obstacles, in
the map), from leela_simulator to fake_marker and camera_renderer."""
from __future__ import annotations

import math
from typing import Iterable, List

import rospy
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..core.geometry import Pose2D, yaw_from_quaternion
from ..sim.obstacles import ADD, CUBE, CYLINDER, DEFAULT_HEIGHT, ROBOT_PREFIX, ObstacleMarker, body_prisms
from ..sim.occlusion import Occluders
from .conversions import pose_from_pose2d

TOPIC = "simulator/bodies"


def bodies_message(markers: Iterable[ObstacleMarker], stamp, map_frame: str) -> MarkerArray:
    """The bodies (markers placed in the map) as simulator/bodies publishes them: CUBEs and
    CYLINDERs standing on the floor (scale.z their height), LINE_STRIPs as given."""
    array = MarkerArray()
    for m in markers:
        msg = Marker()
        msg.header.stamp = stamp
        msg.header.frame_id = map_frame
        msg.ns, msg.id, msg.type, msg.action = m.ns, m.id, m.type, ADD
        height = m.scale_z if m.scale_z > 0 else DEFAULT_HEIGHT
        if m.type in (CUBE, CYLINDER):           # rviz draws them about their centre
            msg.pose = pose_from_pose2d(m.pose, height / 2.0)
            msg.scale.x, msg.scale.y = m.scale_x, m.scale_y if m.type == CUBE else m.scale_x
        else:                                    # a LINE_STRIP: scale.x is the line's width in rviz
            msg.pose = pose_from_pose2d(m.pose)
            msg.scale.x = 0.02
        msg.scale.z = height
        msg.points = [Point(x, y, 0.0) for x, y in m.points]
        robot = m.ns.startswith(ROBOT_PREFIX)
        msg.color = ColorRGBA(0.3, 0.3, 0.8, 0.6) if robot else ColorRGBA(0.8, 0.4, 0.1, 0.6)
        msg.lifetime = rospy.Duration(1.0)
        array.markers.append(msg)
    return array


def markers_from_message(msg: MarkerArray) -> List[ObstacleMarker]:
    """simulator/bodies' markers as ObstacleMarkers (poses in the map)."""
    out = []
    for m in msg.markers:
        q, p = m.pose.orientation, m.pose.position
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w) if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0) else 0.0
        if not all(math.isfinite(v) for v in (p.x, p.y, yaw)):
            continue
        out.append(ObstacleMarker(m.ns, m.id, m.action, "", m.type, Pose2D(p.x, p.y, yaw), m.scale.x, m.scale.y,
                                  [(pt.x, pt.y) for pt in m.points], m.scale.z))
    return out


class BodiesListener:
    """The occluders of a camera node: simulator/bodies' bodies but its own robot's (base frame
    ``own_base_frame``), replaced whole by each message: ``occluders`` is a new Occluders each
    time, never changed after, so a reader on another thread sees one message's bodies."""

    def __init__(self, own_base_frame: str, topic: str = TOPIC):
        self.own = own_base_frame
        self.occluders = Occluders()
        self.subscriber = rospy.Subscriber(topic, MarkerArray, self.on_bodies, queue_size=2)

    def on_bodies(self, msg: MarkerArray) -> None:
        bodies = body_prisms(markers_from_message(msg), self.own)
        if bodies or self.occluders.names:              # (none before and none now: keep the same)
            self.occluders = Occluders(bodies)
