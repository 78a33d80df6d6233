"""The test loop's goal-status numbers are actionlib_msgs/GoalStatus's."""
import pytest

GoalStatus = pytest.importorskip("actionlib_msgs.msg").GoalStatus

from leela_docking.cycles.testing_loop import GOAL_STATUS_NAMES  # noqa: E402


def test_goal_status_numbers():
    for number, name in GOAL_STATUS_NAMES.items():
        assert getattr(GoalStatus, name) == number
