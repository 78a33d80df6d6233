"""Waiting on ROS time with a wall-clock guard (leela_docking.core.clock): for the docking core's
control loop and the action clients, so that ROS time that stops does not make them wait forever."""
from __future__ import annotations

import time
from typing import Callable, Optional

import rospy

from ..core.clock import STALL_TIMEOUT, RosClockMonitor

WALL_POLL = 0.05  # s, the longest wall-clock wait between two looks at the ROS clock


def _wait_a_little(seconds: float) -> None:
    """Wait up to ``seconds`` of wall time, or until /clock advances (simulated time)."""
    seconds = max(0.0, min(seconds, WALL_POLL))
    if rospy.rostime.is_wallclock():
        time.sleep(seconds)
    else:
        cond = rospy.rostime.get_rostime_cond()
        with cond:
            cond.wait(seconds)


class RosPacer:
    """rospy.Rate with a wall-clock guard: ``sleep()`` returns "" after one period of ROS time,
    or, when ROS time has stopped for ``stall_timeout`` s of wall time, why."""

    def __init__(self, rate: float, stall_timeout: float = STALL_TIMEOUT):
        self.period = 1.0 / rate
        self.monitor = RosClockMonitor(stall_timeout, time.monotonic())
        self.next = rospy.get_time() + self.period

    def sleep(self) -> str:
        while not rospy.is_shutdown():
            now = rospy.get_time()
            problem = self.monitor.update(now, time.monotonic())
            if problem:
                return problem
            if now >= self.next:
                self.next = max(self.next + self.period, now)
                return ""
            if self.next - now > 2 * self.period:   # time went back: a new phase from here
                self.next = now + self.period
            _wait_a_little(self.next - now)
        return ""


def wait_until(done: Callable[[], bool], timeout: float, stall_timeout: float = STALL_TIMEOUT,
               tick: Optional[Callable[[], Optional[str]]] = None) -> str:
    """Wait until ``done()``: "" when it is, "timeout" after ``timeout`` s of ROS time, the text
    of ``tick()`` when it returns one (checked at every look), or why ROS time stopped."""
    monitor = RosClockMonitor(stall_timeout, time.monotonic())
    start = rospy.get_time()
    while not rospy.is_shutdown():
        if done():
            return ""
        now = rospy.get_time()
        problem = monitor.update(now, time.monotonic())
        if problem:
            return problem
        if tick is not None:
            ended = tick()
            if ended:
                return ended
        if now - start > timeout:
            return "timeout"
        _wait_a_little(WALL_POLL)
    return "timeout"


def ros_time_advancing(stall_timeout: float = STALL_TIMEOUT) -> str:
    """"" when ROS time moves within ``stall_timeout`` s of wall time (at once on the wall
    clock), else why not: a check before a node starts waiting on it."""
    if rospy.rostime.is_wallclock():
        return ""
    monitor = RosClockMonitor(stall_timeout, time.monotonic())
    first = rospy.get_time()
    while not rospy.is_shutdown():
        now = rospy.get_time()
        if now != first:
            return ""
        problem = monitor.update(now, time.monotonic())
        if problem:
            return problem
        _wait_a_little(WALL_POLL)
    return ""
