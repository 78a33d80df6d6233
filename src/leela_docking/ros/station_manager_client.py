"""A robot's client of the site's station manager (nodes/station_manager): reserve, renew and
release, each answered with the manager's code (ReservationCode) and message. A manager that is
not running answers ``None`` (nothing was decided), never success."""
from __future__ import annotations

from typing import NamedTuple, Optional

import rospy
from geometry_msgs.msg import Pose2D as Pose2DMsg

from ..core.geometry import Pose2D
from ..site.reservations import ReservationCode

DEFAULT_ROBOT_NAME = "leela"    # a single robot in the root namespace


class Answer(NamedTuple):
    code: ReservationCode
    message: str
    station: str = ""
    approach: Optional[Pose2D] = None
    lease_timeout: float = 0.0


class StationManagerClient:
    """The services of the manager in ``namespace`` (e.g. /station_manager) for robot ``robot``."""

    def __init__(self, namespace: str, robot: str, timeout: float = 2.0):
        from ..srv import ReserveStation, StationLease
        ns = namespace.rstrip("/")
        self.robot = robot
        self.timeout = timeout
        self.names = {what: f"{ns}/{what}" for what in ("reserve", "renew", "release")}
        self._reserve = rospy.ServiceProxy(self.names["reserve"], ReserveStation)
        self._renew = rospy.ServiceProxy(self.names["renew"], StationLease)
        self._release = rospy.ServiceProxy(self.names["release"], StationLease)

    def available(self, timeout: Optional[float] = None) -> bool:
        try:
            self._reserve.wait_for_service(timeout=self.timeout if timeout is None else timeout)
            return True
        except rospy.ROSException:
            return False

    def _call(self, proxy, *args) -> Optional[object]:
        try:
            proxy.wait_for_service(timeout=self.timeout)
            return proxy(*args)
        except (rospy.ROSException, rospy.ServiceException) as error:
            rospy.logdebug("station manager: %s", error)
            return None

    def reserve(self, pose: Pose2D, station: str = "") -> Optional[Answer]:
        r = self._call(self._reserve, self.robot, Pose2DMsg(pose.x, pose.y, pose.yaw), station)
        if r is None:
            return None
        approach = Pose2D(r.approach.x, r.approach.y, r.approach.theta) if r.code == 0 else None
        return Answer(ReservationCode(r.code), r.message, r.station, approach, r.lease_timeout)

    def renew(self, station: str) -> Optional[Answer]:
        r = self._call(self._renew, self.robot, station)
        return None if r is None else Answer(ReservationCode(r.code), r.message, station, None, r.lease_timeout)

    def release(self, station: str) -> Optional[Answer]:
        r = self._call(self._release, self.robot, station)
        return None if r is None else Answer(ReservationCode(r.code), r.message, station)


class LeaseRenewer:
    """Renews a reservation at a third of its timeout (ROS time, as the manager's lease), while a
    client (leela_dock, the test loop) drives to the station and docks; ``end`` stops it and, if
    asked, releases the station."""

    def __init__(self, manager: StationManagerClient, station: str, lease_timeout: float):
        self.manager, self.station = manager, station
        self.timer = rospy.Timer(rospy.Duration(max(0.5, lease_timeout / 3.0)), self.renew)

    def renew(self, _event=None) -> None:
        answer = self.manager.renew(self.station)
        if answer is not None and answer.code != ReservationCode.SUCCESS:
            rospy.logerr("lease of '%s' lost: %s: %s", self.station, answer.code.name, answer.message)

    def end(self, release: bool) -> None:
        self.timer.shutdown()
        if release:
            answer = self.manager.release(self.station)
            rospy.loginfo("released station '%s': %s", self.station,
                          "done" if answer is not None and answer.code == 0 else answer)
