"""The clients judge a docking goal by its status and its code together."""
from types import SimpleNamespace

import pytest
from actionlib_msgs.msg import GoalStatus

from leela_docking.core.errors import DockingCommand, DockingResult
from leela_docking.ros.clients import judge_docking_result


def result(code, message="m"):
    """Stands in for leela_dockingResult (generated in the devel space, not importable here)."""
    return SimpleNamespace(docking_result=int(code), message=message)


def test_succeeded_with_success_code_is_success():
    outcome = judge_docking_result(DockingCommand.DOCK, GoalStatus.SUCCEEDED, result(DockingResult.SUCCESS))
    assert outcome.ok and outcome.docking_result == DockingResult.SUCCESS


@pytest.mark.parametrize("status", [GoalStatus.RECALLED, GoalStatus.PREEMPTED, GoalStatus.ABORTED])
def test_a_success_code_under_any_other_status_is_a_failure(status):
    outcome = judge_docking_result(DockingCommand.DOCK, status, result(DockingResult.SUCCESS, ""))
    assert not outcome.ok and outcome.docking_result == DockingResult.PREEMPTED


def test_no_result_is_preempted():
    outcome = judge_docking_result(DockingCommand.UNDOCK, GoalStatus.LOST, None)
    assert not outcome.ok and outcome.docking_result == DockingResult.PREEMPTED


def test_a_failure_code_is_reported_by_name():
    outcome = judge_docking_result(DockingCommand.DOCK, GoalStatus.ABORTED, result(DockingResult.NOT_CHARGING))
    assert not outcome.ok and "NOT_CHARGING (11)" in outcome.text
