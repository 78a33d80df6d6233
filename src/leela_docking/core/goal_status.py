"""actionlib_msgs/GoalStatus's status codes and their names, without importing ROS.

One table for the test loop (whose records name a goal's status and which runs without ROS in
bench/verify and the Python 3.8 tests), the ROS action clients and the integration tests;
test/unit/test_ros_testing_loop.py keeps it equal to the message's constants.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Optional


class GoalStatusCode(IntEnum):
    """actionlib_msgs/GoalStatus ``status`` values."""

    PENDING = 0
    ACTIVE = 1
    PREEMPTED = 2
    SUCCEEDED = 3
    ABORTED = 4
    REJECTED = 5
    PREEMPTING = 6
    RECALLING = 7
    RECALLED = 8
    LOST = 9


GOAL_STATUS_NAMES = {int(code): code.name for code in GoalStatusCode}


def goal_status_name(status: Optional[int]) -> str:
    """The name of a GoalStatus code ("SUCCEEDED"), or the value as text when it is none of them."""
    return GOAL_STATUS_NAMES.get(status, str(status))
