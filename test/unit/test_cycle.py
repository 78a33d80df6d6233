"""One docking cycle (leela_docking.cycles.cycle): the steps of each mode on a scripted back end,
leela_dock's attempts, the one set of failure classes, and the run record both back ends write.
No ROS; the lockstep back end's records are test_verification's."""
from __future__ import annotations

import json
import math
import os

import pytest

from leela_docking.core.errors import DockingCommand, DockingResult
from leela_docking.core.geometry import Pose2D
from leela_docking.core.station import StationDatabase, connector_alignment
from leela_docking.cycles.cycle import (DOCK_MODES, MODES, CycleBackend, CyclePlan, CycleResult, GoalEnd,
                                        cycle_record, failure_of, result_name, run_cycle)
from leela_docking.cycles.records import RecordIdentity, check_record
from leela_docking.cycles.testing_loop import RecordContext, cycle_line, loop_record
from leela_docking.verification.suites import MODES as SUITE_MODES

STATION = StationDatabase.from_yaml_file(
    os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")).get("room301")
CONNECTOR_X = 0.18
FAR = Pose2D(1.6, 0.4, 0.0)

ARRIVED = GoalEnd(True, "move_base reached")
NO_PATH = GoalEnd(False, "move_base to (1.00, 0.00) ended ABORTED")
DOCKED = GoalEnd(True, "dock: SUCCESS (0) docked", int(DockingResult.SUCCESS), "MATING", "SUCCEEDED")
LOST = GoalEnd(False, "dock: MARKERS_LOST (3) lost", int(DockingResult.MARKERS_LOST), "DOCKING_STATION", "ABORTED")
BLOCKED = GoalEnd(False, "dock: APPROACH_BLOCKED (16)", int(DockingResult.APPROACH_BLOCKED), "SEARCHING_STATION")
UNDOCKED = GoalEnd(True, "undock: SUCCESS (0)", int(DockingResult.SUCCESS), "UNDOCKING", "SUCCEEDED")
UNDOCK_BLOCKED = GoalEnd(False, "undock: OBSTACLE_TIMEOUT (4)", int(DockingResult.OBSTACLE_TIMEOUT), "UNDOCKING")
# Facing the station straight (yaw pi): the plates are base_link's y off the normal.
TRUTH = connector_alignment(STATION, STATION.pose.compose(Pose2D(0.358, 0.0012, math.pi)), CONNECTOR_X)
ESTIMATE = connector_alignment(STATION, STATION.pose.compose(Pose2D(0.36, -0.0031, math.pi)), CONNECTOR_X)


class Scripted(CycleBackend):
    """A back end whose goals end as scripted, each taking ``goal_time`` s; it logs every call."""

    def __init__(self, navigation=(), docking=(), reserve=GoalEnd(True, "reserved"), stands=None,
                 truth=TRUTH, estimate=None, goal_time=10.0):
        self.navigation, self.docking = list(navigation), list(docking)
        self.reserved, self.stands, self.truth, self.estimate = reserve, stands, truth, estimate
        self.goal_time, self.clock, self.calls = goal_time, 0.0, []

    def settle(self):
        self.calls.append("settle")
        return self.stands

    def now(self):
        return self.clock

    def navigate(self, goal):
        self.calls.append(("navigate", tuple(goal)))
        self.clock += self.goal_time
        return self.navigation.pop(0)

    def reserve(self, here):
        self.calls.append("reserve")
        return self.reserved

    def end_reservation(self, release):
        self.calls.append(("end_reservation", release))

    def approach_pose(self):
        return STATION.approach_pose()

    def docking_goal(self, command):
        self.calls.append(DockingCommand(command).name)
        self.clock += self.goal_time
        return self.docking.pop(0)

    def charge(self):
        self.calls.append("charge")
        self.clock += 90.0
        return {"charge_end": "time", "charge_s": 90.0, "charge_current_a": 1.5}

    def contact(self):
        self.calls.append("contact")
        return self.truth, self.estimate

    def dock_path(self):
        return [[0.612345, 0.01, 3.1], [0.36, 0.0, 3.14]]


APPROACH = tuple(STATION.approach_pose())


def test_a_cycle_goes_far_point_station_approach_point_dock_charge_undock():
    backend = Scripted([ARRIVED, ARRIVED], [DOCKED, UNDOCKED])
    result = run_cycle(backend, CyclePlan("cycle", FAR))
    assert backend.calls == ["settle", ("navigate", tuple(FAR)), "reserve", ("navigate", APPROACH), "DOCK",
                             ("end_reservation", False), "contact", "charge", "UNDOCK"]
    assert result.success and result.docked and result.start == FAR
    assert result.dock_time_s == 10.0 and result.truth == TRUTH and result.undock == UNDOCKED


@pytest.mark.parametrize("mode, calls", [
    ("dock", ["settle", "DOCK", ("end_reservation", False), "contact"]),
    ("dock_retry", ["settle", "DOCK", ("end_reservation", False), "contact"]),
    ("dock_undock", ["settle", "DOCK", ("end_reservation", False), "contact", "charge", "UNDOCK"]),
])
def test_the_dock_modes_start_where_the_robot_stands(mode, calls):
    here = Pose2D(1.0, 0.2, 3.0)
    backend = Scripted([], [DOCKED, UNDOCKED], stands=here)
    result = run_cycle(backend, CyclePlan(mode, FAR, attempts=3))
    assert backend.calls == calls and result.success and result.start == here
    assert (result.attempts is not None) == (mode == "dock_retry")


def test_a_dock_mode_without_a_known_pose_keeps_the_far_point_it_was_given():
    assert run_cycle(Scripted([], [DOCKED]), CyclePlan("dock", FAR)).start == FAR


def test_every_mode_of_the_cycle_is_a_mode_of_the_suites():
    assert set(MODES) == set(SUITE_MODES) and set(DOCK_MODES) == set(MODES) - {"cycle"}
    with pytest.raises(ValueError, match="cycle mode must be one of"):
        run_cycle(Scripted(), CyclePlan("charge", FAR))


def test_a_failed_step_ends_the_cycle_and_an_unreached_approach_point_releases_the_station():
    backend = Scripted([NO_PATH])
    result = run_cycle(backend, CyclePlan("cycle", FAR))
    assert backend.calls == ["settle", ("navigate", tuple(FAR))] and result.failed_step == "far_point"
    backend = Scripted([ARRIVED], reserve=GoalEnd(False, "no station: ALL_TAKEN"))
    assert run_cycle(backend, CyclePlan("cycle", FAR)).failed_step == "station"
    assert backend.calls[-1] == "reserve"
    backend = Scripted([ARRIVED, NO_PATH])
    result = run_cycle(backend, CyclePlan("cycle", FAR))
    assert result.failed_step == "approach_point" and backend.calls[-1] == ("end_reservation", True)
    assert result.dock is None and result.dock_time_s is None


def test_a_failed_dock_releases_the_station_and_neither_charges_nor_undocks():
    backend = Scripted([ARRIVED, ARRIVED], [LOST])
    result = run_cycle(backend, CyclePlan("cycle", FAR))
    assert backend.calls[-2:] == ["DOCK", ("end_reservation", True)]
    assert result.failed_step == "dock" and result.truth is None and result.charge is None


def test_dock_retry_sends_move_base_and_a_docking_goal_until_one_docks():
    backend = Scripted([NO_PATH, ARRIVED], [BLOCKED, DOCKED], stands=FAR)
    attempts = []
    backend.attempt_ended = lambda n, end: attempts.append((n, end))
    result = run_cycle(backend, CyclePlan("dock_retry", FAR, attempts=5))
    assert result.success and result.attempts == ["APPROACH_BLOCKED", "move_base", "SUCCESS"]
    assert attempts == [(1, BLOCKED), (2, NO_PATH), (3, DOCKED)]
    assert backend.calls[1:6] == ["DOCK", ("navigate", APPROACH), ("navigate", APPROACH), "DOCK",
                                  ("end_reservation", False)]
    assert result.dock_time_s == 40.0      # from the first docking goal's start to the last's end


@pytest.mark.parametrize("attempts", [1, 2, 4])
def test_dock_retry_sends_attempts_docking_goals_at_most(attempts):
    backend = Scripted([ARRIVED] * 10, [BLOCKED] * 10)
    result = run_cycle(backend, CyclePlan("dock_retry", FAR, attempts=attempts))
    assert backend.calls.count("DOCK") == attempts and len(result.attempts) == attempts
    assert not result.success and result.dock == BLOCKED


def test_no_attempt_after_a_stop():
    backend = Scripted([ARRIVED] * 3, [BLOCKED] * 3)
    backend.stopped = lambda: backend.calls.count("DOCK") >= 2
    result = run_cycle(backend, CyclePlan("dock_retry", FAR, attempts=5))
    assert result.attempts == ["APPROACH_BLOCKED", "APPROACH_BLOCKED"]


# -- the failure classes and the record --------------------------------------------------------------

def robot(n=7) -> RecordIdentity:
    ctx = RecordContext("robot", "thesis", "station1_B", "robot-20190520-101500", 4,
                        {"far_points": [list(FAR)], "charge_time": 90.0})
    return ctx.identity(n, STATION, "cycle", FAR)


@pytest.mark.parametrize("navigation, docking, reserve, failure, phase, message", [
    ([NO_PATH], [], None, "move_base", "far_point", NO_PATH.text),
    ([ARRIVED, NO_PATH], [], None, "move_base", "approach_point", NO_PATH.text),
    ([ARRIVED], [], GoalEnd(False, "no station: ALL_TAKEN"), "no_station", "station", "no station: ALL_TAKEN"),
    ([ARRIVED, ARRIVED], [LOST], None, "MARKERS_LOST", "DOCKING_STATION", LOST.text),
    ([ARRIVED, ARRIVED], [DOCKED, UNDOCK_BLOCKED], None, "undock_OBSTACLE_TIMEOUT", "UNDOCKING",
     UNDOCK_BLOCKED.text),
    ([ARRIVED, ARRIVED], [GoalEnd(False, "dock: 99", 99, "MATING")], None, "UNKNOWN_99", "MATING", "dock: 99"),
    ([ARRIVED, ARRIVED], [GoalEnd(False, "server died")], None, "dock", "", "server died"),
    ([ARRIVED, ARRIVED], [DOCKED, GoalEnd(False, "undock: no result")], None, "undock_NONE", "UNDOCKING",
     "undock: no result"),
])
def test_a_failed_cycle_names_its_class_phase_and_message(navigation, docking, reserve, failure, phase, message):
    backend = Scripted(navigation, docking, **({"reserve": reserve} if reserve else {}))
    result = run_cycle(backend, CyclePlan("cycle", FAR))
    assert failure_of(result) == (failure, phase, message)
    record = cycle_record(robot(), STATION, result, 60.0, 60.0)
    assert check_record(record) is None and not record["success"]
    assert (record["failure"], record["phase"], record["message"]) == (failure, phase, message)
    if not result.docked:
        assert record["lateral_mm"] is None and record["dock_time_s"] is None


def test_a_docked_cycle_on_the_robot_is_a_successful_record_measured_on_the_estimate():
    result = run_cycle(Scripted([ARRIVED, ARRIVED], [DOCKED, UNDOCKED], truth=None, estimate=ESTIMATE),
                       CyclePlan("cycle", FAR))
    r = cycle_record(robot(), STATION, result, 130.0, 130.2)
    assert check_record(r) is None
    assert r["run_id"] == "robot-20190520-101500-00007" and r["source"] == "robot"
    assert (r["suite"], r["group"], r["seed"]) == ("thesis", "station1_B", 4)
    assert r["success"] and r["failure"] == "" and r["result"] == 0 and r["result_name"] == "SUCCESS"
    assert r["message"] == DOCKED.text and r["undock_result"] == 0
    assert r["alignment_source"] == "station_estimate"
    assert r["lateral_mm"] == pytest.approx(-3.1, abs=1e-3) and r["yaw_deg"] == pytest.approx(0.0, abs=1e-4)
    assert r["alignment"] == {"ground_truth": None, "station_estimate": {
        "lateral_mm": r["lateral_mm"], "longitudinal_mm": r["longitudinal_mm"], "yaw_deg": r["yaw_deg"]}}
    assert r["dock_time_s"] == 10.0
    far = FAR.relative_to(STATION.pose)
    assert r["start_station_frame"] == pytest.approx([far.x, far.y, far.yaw], abs=1e-4)
    assert r["path"] == [[0.6123, 0.01, 3.1], [0.36, 0.0, 3.14]] and r["faults"] == {}
    assert (r["sim_time_s"], r["wall_time_s"]) == (130.0, 130.2)
    assert r["config"]["start"] == list(FAR) and r["config"]["mode"] == "cycle" and r["config"]["index"] == 7
    assert r["config"]["station"] == "room301" and r["config"]["charge_time"] == 90.0
    assert r["charge"] == {"charge_end": "time", "charge_s": 90.0, "charge_current_a": 1.5}
    json.loads(json.dumps(r))


def test_with_a_ground_truth_it_measures_and_the_estimate_is_kept():
    result = run_cycle(Scripted([ARRIVED, ARRIVED], [DOCKED, UNDOCKED], estimate=ESTIMATE), CyclePlan("cycle", FAR))
    ros = RecordIdentity("ros-1", "thesis", "", 3, "ros", {})
    r = cycle_record(ros, STATION, result)
    assert check_record(r) is None and r["alignment_source"] == "ground_truth"
    assert r["lateral_mm"] == pytest.approx(1.2, abs=1e-3)
    assert r["alignment"]["station_estimate"]["lateral_mm"] == pytest.approx(-3.1, abs=1e-3)
    assert r["alignment"]["ground_truth"]["lateral_mm"] == r["lateral_mm"]


@pytest.mark.parametrize("source, measured_on", [("robot", "station_estimate"), ("ros", "ground_truth"),
                                                 ("lockstep", "ground_truth")])
def test_a_docked_cycle_without_any_measurement_has_empty_errors(source, measured_on):
    result = run_cycle(Scripted([], [DOCKED], stands=FAR, truth=None), CyclePlan("dock", FAR))
    r = cycle_record(RecordIdentity("r", "", "", None, source, {}), STATION, result)
    assert check_record(r) is None and r["success"]
    assert r["lateral_mm"] is r["longitudinal_mm"] is r["yaw_deg"] is None
    assert r["alignment_source"] == measured_on


def test_a_retry_that_never_docked_fails_with_its_last_docking_result_and_keeps_its_attempts():
    result = run_cycle(Scripted([ARRIVED, NO_PATH], [BLOCKED, BLOCKED], stands=FAR),
                       CyclePlan("dock_retry", FAR, attempts=3))
    r = cycle_record(robot(), STATION, result)
    assert check_record(r) is None and not r["success"]
    assert (r["failure"], r["result_name"], r["phase"], r["message"]) == (
        "APPROACH_BLOCKED", "APPROACH_BLOCKED", "SEARCHING_STATION", BLOCKED.text)
    assert r["attempts"] == ["APPROACH_BLOCKED", "APPROACH_BLOCKED", "move_base"] and r["dock_time_s"] is None


def test_result_codes_are_named_by_docking_result_and_unknown_ones_kept():
    assert [result_name(c) for c in (None, 0, 11, 99)] == ["", "SUCCESS", "NOT_CHARGING", "UNKNOWN_99"]
    assert failure_of(CycleResult("dock")) == ("", "", "")


# -- the test loop's own record of a cycle -------------------------------------------------------

def test_the_loop_record_holds_each_goal_the_alignment_and_the_charge_for_its_line():
    result = run_cycle(Scripted([ARRIVED, ARRIVED], [DOCKED, UNDOCKED]), CyclePlan("cycle", FAR))
    record = loop_record(3, result, "room301", [[1.0, 0.4, 3.1]])
    assert record["docked"] and (record["dock_result"], record["dock_status"]) == (0, "SUCCEEDED")
    assert record["undock_message"] == UNDOCKED.text and record["dock_phase"] == "MATING"
    assert record["lateral_mm"] == pytest.approx(1.2, abs=0.01) and record["alignment_source"] == "ground_truth"
    assert record["path"] == [[1.0, 0.4, 3.1]] and record["far_point"] == list(FAR)
    assert record["charge_current_a"] == 1.5 and "failure" not in record
    line = cycle_line(3, 5, record)
    assert line.startswith("cycle 3/5: dock=SUCCESS(0) lateral_mm=+1.2") and "undock=SUCCESS(0)" in line
    json.dumps(record)


def test_the_loop_record_of_a_failed_cycle_names_the_step_and_its_text():
    result = run_cycle(Scripted([ARRIVED, ARRIVED], [LOST]), CyclePlan("cycle", FAR))
    record = loop_record(1, result, "room301", [])
    assert (record["failed_step"], record["failure"]) == ("dock", LOST.text) and not record["docked"]
    assert "lateral_mm" not in record and record["dock_time_s"] == 10.0
    line = cycle_line(1, 1, record)
    assert "dock=ABORTED:MARKERS_LOST(3)" in line and line.endswith(f"[{LOST.text}]")
