"""Contact between the robot and the charging stations: the face blocks, the endstop closes.

Pure functions of the ground-truth pose, shared by the simulator and by the test node that
reports the final alignment at contact, so both measure the same thing.

The robot's contact plates are at base_link x = ``robot_connector_x``; a station's plates are in
its face plane x = ``station.connector_offset`` (station frame, see ``station.py``). Only the
plates' centre point collides with the face: the endstop accepts a heading error up to
``contact_yaw_tolerance`` (8 deg), and a rigid 28 cm front would keep the plates 2 cm off the face
at that angle, so the front is modelled as compliant, as the real connector's spring plates are.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, NamedTuple, Optional, Tuple

from ..config import positive
from ..geometry import Pose2D, wrap_angle
from ..robot_model import CONNECTOR_X_HOME, default_connector_x
from ..station import PerStation, Station, body_home


@dataclass
class WorldParams:
    """Contact geometry (metres). ``robot_connector_x`` is not a parameter (``WORLD_MOVED``): the
    simulator takes it from the URDF (robot_model), as the docking core does."""

    robot_connector_x: float = field(default_factory=default_connector_x)  # m, robot plates ahead of base_link
    # The robot's plates ahead of base_link come from /robot_description (config/leela.urdf:
    # connector_joint), as for the docking core; each station's face blocks the robot across its
    # face_width (config/stations.yaml). Neither is a parameter here.
    contact_distance: float = 0.005   # m, plates within this of the station face touch


# Former parameters of leela_simulator/world, and where their values live now.
WORLD_MOVED = {"robot_connector_x": CONNECTOR_X_HOME, "face_width": body_home("face_width")}

WORLD_CHECKS = {
    "contact_distance": positive,
}


class ConnectorAlignment(NamedTuple):
    """The robot's plates relative to a station's plates (station frame, SI units)."""

    distance_m: float      # along the normal: robot plates minus station face (> 0 in front)
    lateral_m: float       # robot plates off the station normal (station y, + to the left)
    yaw_error_rad: float   # robot heading minus facing the station (pi), wrapped to [-pi, pi)


def connector_alignment(station: Station, map_T_base: Pose2D,
                        robot_connector_x: float) -> ConnectorAlignment:
    """Where the robot's plates are with respect to ``station``'s, for a ground-truth pose."""
    station_T_base = map_T_base.relative_to(station.pose)
    px, py = station_T_base.transform_point(robot_connector_x, 0.0)
    return ConnectorAlignment(px - station.connector_offset, py,
                              wrap_angle(station_T_base.yaw - math.pi))


def endstop_closed(station: Station, map_T_base: Pose2D, robot_connector_x: float,
                   contact_distance: float = 0.005) -> bool:
    """True when the plates touch ``station``'s face (within ``contact_distance``, m) and the
    robot is aligned within the station's lateral and yaw contact tolerances."""
    a = connector_alignment(station, map_T_base, robot_connector_x)
    return (abs(a.distance_m) <= contact_distance
            and abs(a.lateral_m) <= station.contact_lateral_tolerance
            and abs(a.yaw_error_rad) <= station.contact_yaw_tolerance)


def _squared_reach(station: Station, robot_connector_x: float) -> float:
    reach = abs(robot_connector_x) + station.face_width + abs(station.connector_offset) + 0.1
    return reach * reach


_SQUARED_REACH = PerStation(_squared_reach)


def _far_from(station: Station, pose: Pose2D, params: WorldParams) -> bool:
    """True when the robot's plates cannot reach the station's face from ``pose`` (a cheap
    bound, so that the exact tests run only near a station)."""
    dx, dy = pose.x - station.pose.x, pose.y - station.pose.y
    return dx * dx + dy * dy > _SQUARED_REACH(station, params.robot_connector_x)


def block_at_face(station: Station, previous: Pose2D, proposed: Pose2D,
                  params: WorldParams) -> Tuple[Pose2D, bool]:
    """Stop the motion along the station normal where the plates would go behind the face
    (``station.face_width`` wide).

    ``previous`` and ``proposed`` are map_T_base before and after a step. Returns the allowed
    pose and whether the face blocked the step. A robot whose plates already were behind the
    face (teleported there) or that passes beside the face is not blocked.
    """
    if _far_from(station, proposed, params):
        return proposed, False
    before = connector_alignment(station, previous, params.robot_connector_x)
    after = connector_alignment(station, proposed, params.robot_connector_x)
    if (after.distance_m >= 0.0 or before.distance_m < -1e-9
            or abs(after.lateral_m) > station.face_width / 2.0):
        return proposed, False
    # Push the pose back out along the station normal (station x) by the penetration depth.
    depth = -after.distance_m
    c, s = math.cos(station.pose.yaw), math.sin(station.pose.yaw)
    return Pose2D(proposed.x + depth * c, proposed.y + depth * s, proposed.yaw), True


def block_at_faces(stations: Iterable[Station], previous: Pose2D, proposed: Pose2D,
                   params: WorldParams) -> Tuple[Pose2D, bool]:
    """``block_at_face`` for every station in turn."""
    blocked_any = False
    for station in stations:
        proposed, blocked = block_at_face(station, previous, proposed, params)
        blocked_any = blocked_any or blocked
    return proposed, blocked_any


def touching_station(stations: Iterable[Station], map_T_base: Pose2D,
                     params: WorldParams) -> Optional[Station]:
    """The station whose endstop is closed by the robot at ``map_T_base``, or None."""
    for station in stations:
        if _far_from(station, map_T_base, params):
            continue
        if endstop_closed(station, map_T_base, params.robot_connector_x, params.contact_distance):
            return station
    return None
