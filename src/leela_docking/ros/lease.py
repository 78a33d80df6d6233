"""The docking core's lease of its station at the station manager (docs/several_robots.md).

``site.robot_lease.RobotLease`` decides which station is held and when a renewal is due; this
keeper makes the calls. Its lock guards only the RobotLease (quick): the manager is called
outside it and off the goal's thread, so a slow or missing manager never delays a goal.
"""
from __future__ import annotations

import threading

import rospy

from ..core.errors import DockingResult
from ..site.reservations import ReservationCode
from ..site.robot_lease import RobotLease
from .station_manager_client import StationManagerClient


class LeaseKeeper:
    """Renews the held station on a timer and releases it when an UNDOCK leaves it."""

    def __init__(self, manager_ns: str, robot: str, renew_period: float):
        self.manager_ns = manager_ns
        self.manager = StationManagerClient(manager_ns, robot)
        self.lease = RobotLease(renew_period)
        self.lock = threading.Lock()
        self._missing_said = False
        rospy.Timer(rospy.Duration(min(0.5, renew_period)), self._renew)

    def goal_started(self, command: int, station: str) -> None:
        with self.lock:
            self.lease.goal_started(command, station, rospy.get_time())

    def goal_ended(self, command: int, result: DockingResult) -> None:
        with self.lock:
            station = self.lease.goal_ended(command, result)
        if station is not None:
            threading.Thread(target=self._release, args=(station,), daemon=True).start()

    def _renew(self, _event) -> None:
        with self.lock:
            station = self.lease.renewal_due(rospy.get_time())
        if station is None:
            return
        answer = self.manager.renew(station)
        if answer is None:
            if not self._missing_said:
                rospy.loginfo("no station manager at %s: the reservation of '%s' is not kept there",
                              self.manager_ns, station)
                self._missing_said = True
        elif answer.code != 0:
            rospy.logerr("station manager refused to renew '%s' for %s: %s (%s)", station,
                         self.manager.robot, answer.code.name, answer.message)
            if answer.code == ReservationCode.NOT_HOLDER:
                with self.lock:
                    if self.lease.station == station:
                        self.lease.forget()

    def _release(self, station: str) -> None:
        answer = self.manager.release(station)
        if answer is not None and answer.code == 0:
            rospy.loginfo("released station '%s' at the station manager", station)
        elif answer is not None:
            rospy.logwarn("station manager: release of '%s': %s (%s)", station, answer.code.name, answer.message)
