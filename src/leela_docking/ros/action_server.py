"""The docking action server: actionlib's SimpleActionServer, made safe for a docking core.

- actionlib ends a goal that is cancelled or replaced before it ran (RECALLED) with a default
  result, whose docking_result would be 0 = SUCCESS: here every default result is the one given
  (leela_docking_core: PREEMPTED).
- A cancel that overtakes its goal is kept by actionlib only for status_list_timeout (5 s, of
  ROS time: 1.25 s of wall time in a 4x simulation); a goal delayed past that would be accepted
  and driven although its client gave it up. The ids of the last cancels are kept here, and such
  a goal is recalled on arrival.
"""
from __future__ import annotations

import collections
import threading
from typing import Callable

import actionlib
import rospy
from actionlib_msgs.msg import GoalID


class RecentIds:
    """The last ``capacity`` ids seen, oldest forgotten first (thread-safe)."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self._ids: "collections.OrderedDict[str, bool]" = collections.OrderedDict()
        self._lock = threading.Lock()

    def add(self, goal_id: str) -> None:
        with self._lock:
            self._ids[goal_id] = True
            self._ids.move_to_end(goal_id)
            while len(self._ids) > self.capacity:
                self._ids.popitem(last=False)

    def __contains__(self, goal_id: str) -> bool:
        with self._lock:
            return goal_id in self._ids


class CancelAwareActionServer(actionlib.SimpleActionServer):
    """SimpleActionServer that never runs a cancelled goal and never reports a default result
    other than ``default_result()`` for one."""

    REMEMBERED_CANCELS = 1000

    def __init__(self, name: str, action_type, default_result: Callable[[], object], **kwargs):
        self._cancelled = RecentIds(self.REMEMBERED_CANCELS)
        super().__init__(name, action_type, **kwargs)
        self.action_server.ActionResultType = default_result
        rospy.Subscriber(rospy.remap_name(name) + "/cancel", GoalID, self._remember_cancel, queue_size=100)

    def _remember_cancel(self, msg: GoalID) -> None:
        if msg.id:
            self._cancelled.add(msg.id)

    def internal_goal_callback(self, goal):
        if goal.get_goal_id().id in self._cancelled:
            rospy.logwarn("goal %s arrived after its cancel: recalled, not run", goal.get_goal_id().id)
            goal.set_canceled(None, "cancelled before it reached the server")
            return
        super().internal_goal_callback(goal)
