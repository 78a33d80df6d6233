"""leela_dock's attempts (cycles.cycle.dock_attempts: leela_dock's own loop, and the cycle's in mode
dock_retry) and the test loop's dock_retry parameters. No ROS."""
from __future__ import annotations

import os
from typing import NamedTuple, Optional

import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError, DockingResult
from leela_docking.core.station import StationDatabase
from leela_docking.cycles.cycle import MODES, attempt_name, dock_attempts
from leela_docking.cycles.testing_loop import TESTING_CHECKS, TestingParams
from leela_docking.verification.suites import MODES as SUITE_MODES

STATION = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")).get("room301")


class Outcome(NamedTuple):         # as ros.clients.Outcome
    ok: bool
    text: str
    docking_result: Optional[int] = None


DOCKED = Outcome(True, "dock: SUCCESS (0)", int(DockingResult.SUCCESS))
BLOCKED = Outcome(False, "dock: APPROACH_BLOCKED (16)", int(DockingResult.APPROACH_BLOCKED))
NO_PATH = Outcome(False, "move_base to (1.00, 0.00) ended ABORTED")


def scripted(*outcomes):
    """A step returning ``outcomes`` one after the other; its calls counted in ``.calls``."""
    queue = list(outcomes)

    def step():
        step.calls += 1
        return queue.pop(0)
    step.calls = 0
    return step


def test_a_first_goal_that_docks_is_the_only_attempt():
    first, again = scripted(DOCKED), scripted()
    outcome, names = dock_attempts(first, again, 5)
    assert outcome is DOCKED and names == ["SUCCESS"] and again.calls == 0


def test_after_a_failed_first_goal_the_attempts_go_on_until_one_docks():
    reported = []
    outcome, names = dock_attempts(scripted(BLOCKED), scripted(NO_PATH, BLOCKED, DOCKED), 5,
                                   report=lambda n, o: reported.append((n, o)))
    assert outcome is DOCKED
    assert names == ["APPROACH_BLOCKED", "move_base", "APPROACH_BLOCKED", "SUCCESS"]
    assert reported == [(1, BLOCKED), (2, NO_PATH), (3, BLOCKED), (4, DOCKED)]


@pytest.mark.parametrize("attempts", [1, 2, 5])
def test_attempts_goals_at_most(attempts):
    again = scripted(*[BLOCKED] * 10)
    outcome, names = dock_attempts(scripted(BLOCKED), again, attempts)
    assert not outcome.ok and len(names) == attempts and again.calls == attempts - 1


def test_no_attempt_after_a_stop():
    again = scripted(BLOCKED, BLOCKED)
    outcome, names = dock_attempts(scripted(BLOCKED), again, 5, stopped=lambda: again.calls >= 1)
    assert names == ["APPROACH_BLOCKED", "APPROACH_BLOCKED"] and again.calls == 1


def test_attempt_names_are_the_lockstep_records():
    # DockingResult(result).name, or "move_base" for a failed navigation
    assert attempt_name(BLOCKED) == DockingResult.APPROACH_BLOCKED.name
    assert attempt_name(NO_PATH) == "move_base"


def test_the_test_loop_runs_the_suites_dock_retry_mode():
    assert {"dock", "dock_retry", "cycle"} <= set(SUITE_MODES) & set(MODES)
    params = dataclass_from_params(TestingParams, {"mode": "dock_retry", "attempts": 3}, prefix="t/",
                                   checks=TESTING_CHECKS)
    assert (params.mode, params.attempts) == ("dock_retry", 3)
    with pytest.raises(ConfigError, match="parameter 't/attempts'"):
        dataclass_from_params(TestingParams, {"attempts": 0}, prefix="t/", checks=TESTING_CHECKS)
