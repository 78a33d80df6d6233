"""The goal-status names of core.goal_status (the test loop's, the clients', the integration
tests') are actionlib_msgs/GoalStatus's."""
import pytest

GoalStatus = pytest.importorskip("actionlib_msgs.msg").GoalStatus

from leela_docking.core.goal_status import GOAL_STATUS_NAMES, GoalStatusCode, goal_status_name  # noqa: E402


def test_goal_status_codes_are_the_messages():
    constants = {name: value for name, value in vars(GoalStatus).items()
                 if name.isupper() and isinstance(value, int)}
    assert {code.name: int(code) for code in GoalStatusCode} == constants
    assert GOAL_STATUS_NAMES == {value: name for name, value in constants.items()}


def test_status_names_and_unknown_codes():
    assert goal_status_name(GoalStatus.ABORTED) == "ABORTED"
    assert goal_status_name(42) == "42" and goal_status_name(None) == "None"
