"""Is ROS time advancing? A check on the monotonic wall clock, for every node that waits on ROS time.

With ``/use_sim_time`` true and no ``/clock`` (left set by an earlier simulation on a roscore
the robot reuses, or a simulator that hung), ROS time stands still: every ROS-time timeout, rate
and timer waits forever, so a goal never ends. ``RosClockMonitor`` is fed pairs of (ROS time,
monotonic wall time) and says when ROS time has not advanced for ``stall_timeout`` s of wall
time (``first_clock_timeout`` while it is still 0: no /clock yet). A clock that goes back is not a
stall (the callers handle the jump), and neither is a gap
in the monitor's own updates (its process was stopped or starved: the /clock it missed meanwhile
has not been read yet). No rospy here.
"""
from __future__ import annotations

import math

# s of wall time without ROS time advancing that count as stopped: leela_simulator publishes
# /clock at 50 Hz of sim time and runs at >= 0.25 x real time even loaded (12.5 Hz of wall time),
# so 1 s is more than 12 periods of silence.
STALL_TIMEOUT = 1.0
# s of wall time a ROS time of 0 (no /clock received yet) may stand before it counts as stopped:
# a node's /clock subscription takes a while to connect on a loaded machine at start-up (1.3 s
# seen with a simulation's dozen nodes starting on 2 cores), and nothing has moved the robot yet.
FIRST_CLOCK_TIMEOUT = 5.0
# s of wall time between two updates beyond which the monitor was not watching (its callers look
# every 0.05 s at most): the silence is counted afresh from there.
MAX_UPDATE_GAP = 0.25


class RosClockMonitor:
    """``update(ros_now, wall_now)`` at every look at the clock; returns why ROS time counts as
    stopped ("" while it advances). ``wall_now``: time.monotonic()."""

    def __init__(self, stall_timeout: float = STALL_TIMEOUT, wall_now: float = -math.inf,
                 max_update_gap: float = MAX_UPDATE_GAP, first_clock_timeout: float = FIRST_CLOCK_TIMEOUT):
        if not stall_timeout > 0:
            raise ValueError(f"stall_timeout must be > 0 s, got {stall_timeout!r}")
        self.stall_timeout = stall_timeout
        self.first_clock_timeout = max(stall_timeout, first_clock_timeout)
        self.max_update_gap = max_update_gap
        self.last_ros = -math.inf
        self.last_advance = wall_now       # wall time ROS time last moved (or the monitor started)
        self.last_update = wall_now        # wall time of the last update
        self.stalls = 0                    # times it was found stopped

    def update(self, ros_now: float, wall_now: float) -> str:
        gap = wall_now - self.last_update
        self.last_update = wall_now
        if gap > self.max_update_gap and math.isfinite(gap):
            self.last_advance = wall_now   # not watched meanwhile: count from now
        if ros_now != self.last_ros or math.isinf(self.last_advance):
            was_stalled = self.stalled_for(wall_now) > self.stall_timeout
            self.last_ros, self.last_advance = ros_now, wall_now
            if was_stalled:
                self.stalls += 1
            return ""
        stalled = self.stalled_for(wall_now)
        if stalled <= (self.first_clock_timeout if ros_now == 0.0 else self.stall_timeout):
            return ""
        return (f"ROS time has not advanced for {stalled:.1f} s of wall time (stuck at "
                f"{ros_now:.3f} s): /use_sim_time true with no /clock, or the simulator hung?")

    def stalled_for(self, wall_now: float) -> float:
        """s of wall time since ROS time last moved."""
        return wall_now - self.last_advance if math.isfinite(self.last_advance) else 0.0
