"""leela_dock's attempts as the test loop runs them (testing_loop.dock_attempts, mode dock_retry)
and the dock_retry cycle as a bench/verify record. No ROS."""
from __future__ import annotations

import os
from typing import NamedTuple, Optional

import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError, DockingResult
from leela_docking.core.station import StationDatabase
from leela_docking.cycles.testing_loop import (MODES, TESTING_CHECKS, RecordContext, TestingParams,
                                               attempt_name, dock_attempts, verifier_record)
from leela_docking.cycles.records import check_record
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
    # runner._run's dock_retry: DockingResult(result).name, or "move_base" for a failed navigation
    assert attempt_name(BLOCKED) == DockingResult.APPROACH_BLOCKED.name
    assert attempt_name(NO_PATH) == "move_base"


def test_the_test_loop_runs_the_suites_dock_retry_mode():
    assert {"dock", "dock_retry", "cycle"} <= set(SUITE_MODES) & set(MODES)
    params = dataclass_from_params(TestingParams, {"mode": "dock_retry", "attempts": 3}, prefix="t/",
                                   checks=TESTING_CHECKS)
    assert (params.mode, params.attempts) == ("dock_retry", 3)
    with pytest.raises(ConfigError, match="parameter 't/attempts'"):
        dataclass_from_params(TestingParams, {"attempts": 0}, prefix="t/", checks=TESTING_CHECKS)


def context():
    return RecordContext(source="ros", suite="thesis", group="", session="ros-20261224-000000", seed=3,
                         station=STATION, config={"far_points": [[1.6, 0.4, 0.0]]})


def retry_cycle(**kw):
    record = {"cycle": 1, "mode": "dock_retry", "far_point": [1.6, 0.4, 0.0], "docked": True,
              "dock_result": 0, "dock_message": "dock: SUCCESS (0) docked", "dock_phase": "MATING",
              "undock_result": None, "dock_time_s": 30.3, "attempts": ["APPROACH_BLOCKED", "SUCCESS"]}
    record.update(kw)
    return record


def test_a_docked_retry_cycle_is_a_success_without_an_undock_and_keeps_its_attempts():
    r = verifier_record(context(), retry_cycle(), None, None, [], 31.0, 9.0)
    assert check_record(r) is None
    assert r["success"] and r["failure"] == "" and r["config"]["mode"] == "dock_retry"
    assert r["attempts"] == ["APPROACH_BLOCKED", "SUCCESS"] and r["dock_time_s"] == 30.3


def test_a_retry_cycle_that_never_docked_fails_with_its_last_docking_result():
    r = verifier_record(context(), retry_cycle(
        docked=False, failed_step="dock", dock_result=16, dock_message="dock: APPROACH_BLOCKED (16)",
        dock_phase="SEARCHING_STATION", failure="move_base to (1.00, 0.00) ended ABORTED",
        attempts=["APPROACH_BLOCKED", "move_base"]), None, None, [], 60.0, 20.0)
    assert check_record(r) is None and not r["success"]
    assert (r["failure"], r["result_name"], r["phase"]) == ("APPROACH_BLOCKED", "APPROACH_BLOCKED",
                                                            "SEARCHING_STATION")
    assert r["attempts"] == ["APPROACH_BLOCKED", "move_base"] and r["dock_time_s"] is None
