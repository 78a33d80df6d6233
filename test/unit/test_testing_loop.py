"""The test loop's logic (leela_docking.cycles.testing_loop): parameters, goal judging, the charge
step, the per-cycle line and the RESULT summary. No ROS."""
from __future__ import annotations

import os
from dataclasses import asdict

import json
import math

import pytest
import yaml
from hypothesis import given, strategies as st

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D
from leela_docking.core.station import connector_alignment
from leela_docking.core.station import StationDatabase
from leela_docking.hardware.connector import SupplyStatus
from leela_docking.cycles.testing_loop import (TESTING_CHECKS, BatterySample, ChargeStep, TestingParams,
                                               battery_full, cycle_line, estimate_alignment, fleet_results,
                                               fleet_summary, result_label, summary)

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "testing.yaml")
STATIONS_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
STATION = StationDatabase.from_yaml_file(STATIONS_FILE).get("room301")
CONNECTOR_X = TestingParams().robot_connector_x
NAN = float("nan")


def sample(stamp, status=SupplyStatus.CHARGING, voltage=13.5, current=1.5, percentage=0.5,
           present=True):
    return BatterySample(stamp, present, int(status), voltage, current, percentage)


# -- parameters -----------------------------------------------------------------------------

def test_testing_yaml_is_valid_and_equals_the_code_defaults():
    with open(CONFIG) as f:
        values = yaml.safe_load(f)
    params = dataclass_from_params(TestingParams, values, prefix="t/", checks=TESTING_CHECKS)
    assert asdict(params) == asdict(TestingParams())


@pytest.mark.parametrize("name, value", [("charge_until", "forever"), ("charge_time", -1.0),
                                         ("charge_timeout", 0.0), ("full_current", 0.0),
                                         ("far_points", [[1, 2]]), ("cycles", -1)])
def test_a_bad_parameter_is_named(name, value):
    with pytest.raises(ConfigError, match=f"parameter 't/{name}'"):
        dataclass_from_params(TestingParams, {name: value}, prefix="t/", checks=TESTING_CHECKS)


# -- full battery ---------------------------------------------------------------------------

def test_full_is_the_full_status_or_a_tapered_current_at_a_high_voltage():
    assert battery_full(sample(0, SupplyStatus.FULL, 13.6, 0.02), 13.4, 0.2)
    assert battery_full(sample(0, SupplyStatus.CHARGING, 14.4, 0.18), 13.4, 0.2)
    assert battery_full(sample(0, SupplyStatus.NOT_CHARGING, 14.4, 0.05), 13.4, 0.2)
    assert not battery_full(sample(0, SupplyStatus.CHARGING, 14.4, 0.5), 13.4, 0.2)
    # contact without charge: a low current, but at the battery's own voltage
    assert not battery_full(sample(0, SupplyStatus.NOT_CHARGING, 12.5, -0.5), 13.4, 0.2)
    assert not battery_full(sample(0, SupplyStatus.DISCHARGING, 14.4, 0.0), 13.4, 0.2)
    assert not battery_full(sample(0, SupplyStatus.FULL, present=False), 13.4, 0.2)
    assert not battery_full(sample(0, SupplyStatus.CHARGING, NAN, NAN), 13.4, 0.2)


# -- the charge step ------------------------------------------------------------------------

def test_charge_for_a_time_records_the_current_at_contact_and_the_battery_after():
    step = ChargeStep(TestingParams(charge_until="time", charge_time=5.0), start=100.0)
    step.on_battery(sample(99.9, SupplyStatus.DISCHARGING, 12.59, -0.5, 0.8))   # before contact
    assert step.finished(100.0) is None
    step.on_battery(sample(100.1, current=1.5, voltage=13.2, percentage=0.5))
    step.on_battery(sample(104.9, current=1.5, voltage=13.21, percentage=0.5003))
    assert step.finished(104.9) is None
    assert step.finished(105.0) == "time"
    r = step.record("time", 105.0)
    assert r["charge_current_a"] == 1.5 and r["charge_status"] == "CHARGING"
    assert r["voltage_at_contact_v"] == 13.2 and r["soc_at_contact"] == 0.5
    assert r["voltage_after_v"] == 13.21 and r["soc_after"] == 0.5003
    assert r["charging_seen"] and r["charge_s"] == 5.0 and r["charge_end"] == "time"


def test_charge_until_full_ends_at_full_or_at_the_timeout():
    p = TestingParams(charge_until="full", charge_timeout=100.0)
    step = ChargeStep(p, start=0.0)
    step.on_battery(sample(1.0, current=0.8, voltage=14.4))
    assert step.finished(50.0) is None
    step.on_battery(sample(60.0, SupplyStatus.FULL, 13.6, 0.02, 0.97))
    assert step.finished(60.0) == "full"
    step = ChargeStep(p, start=0.0)
    step.on_battery(sample(1.0, SupplyStatus.NOT_CHARGING, 12.5, -0.5))   # no charger
    assert step.finished(99.0) is None
    assert step.finished(100.0) == "timeout"
    r = step.record("timeout", 100.0)
    assert not r["charging_seen"] and r["charge_status"] == "NOT_CHARGING"


def test_without_battery_state_the_record_says_none():
    step = ChargeStep(TestingParams(), start=0.0)
    r = step.record("time", 5.0)
    assert r["charge_current_a"] is None and r["voltage_after_v"] is None
    line = cycle_line(1, 3, dict(_docked(), **r))
    assert "charge=time (no battery_state)" in line


def test_an_unknown_percentage_is_none():
    step = ChargeStep(TestingParams(), start=0.0)
    step.on_battery(sample(0.5, percentage=NAN))
    assert step.record("time", 5.0)["soc_after"] is None


# -- the report -----------------------------------------------------------------------------

def _docked(**kw):
    record = {"cycle": 1, "docked": True, "dock_result": 0, "dock_status": "SUCCEEDED",
              "undock_result": 0, "undock_status": "SUCCEEDED", "lateral_mm": -2.9,
              "yaw_deg": -0.15, "dock_time_s": 10.1}
    record.update(kw)
    return record


def test_cycle_line_with_the_charge():
    charge = {"charge_end": "time", "charge_s": 5.0, "charging_seen": True, "charge_current_a": 1.5,
              "charge_status": "CHARGING", "voltage_at_contact_v": 13.2, "soc_at_contact": 0.8,
              "voltage_after_v": 13.21, "current_after_a": 1.5, "soc_after": 0.8003}
    line = cycle_line(1, 3, _docked(**charge))
    assert line == ("cycle 1/3: dock=SUCCESS(0) lateral_mm=-2.9 yaw_deg=-0.15 dock_time_s=10.1 "
                    "charge_A=+1.50 after_V=13.21 after_soc=80.0% undock=SUCCESS(0)")
    charge.update(charge_end="timeout", charge_s=600.0)
    assert "charge=timeout(600s)" in cycle_line(1, 3, _docked(**charge))


def test_cycle_line_names_a_goal_that_did_not_succeed_despite_code_0():
    record = _docked(docked=False, dock_status="RECALLED", undock_result=None, undock_status=None,
                     failure="dock: SUCCESS (0) , but the goal ended RECALLED")
    del record["lateral_mm"], record["yaw_deg"]
    line = cycle_line(2, "inf", record)
    assert line.startswith("cycle 2/inf: dock=RECALLED:SUCCESS(0) dock_time_s=10.1 undock=- [")


def test_summary_is_the_result_line():
    cycles = [_docked(lateral_mm=-2.0, yaw_deg=0.1), _docked(lateral_mm=4.0, yaw_deg=-0.3),
              {"cycle": 3, "docked": False}]
    assert summary(cycles) == "RESULT docked=2/3 lateral_mm_median=3.0 yaw_deg_median=0.20"
    assert summary([]) == "RESULT docked=0/0 lateral_mm_median=nan yaw_deg_median=nan"


def test_cycle_line_says_when_the_alignment_is_the_station_estimate():
    line = cycle_line(1, 3, _docked(alignment_source="station_estimate"))
    assert "lateral_mm=-2.9 yaw_deg=-0.15 (station estimate) dock_time_s=10.1" in line
    assert "estimate" not in cycle_line(1, 3, _docked(alignment_source="ground_truth"))


# -- the alignment from the station estimate ----------------------------------------------------

finite = st.floats(-3.0, 3.0)
angle = st.floats(-math.pi, math.pi)


@given(st.tuples(finite, finite, angle), st.floats(0.0, 0.2), st.floats(-0.05, 0.05), st.floats(-0.3, 0.3))
def test_an_exact_estimate_measures_what_the_ground_truth_measures(map_T_odom, distance, lateral, yaw):
    """Wherever odom lies in the map: base_link in the estimated station frame is base_link in
    the true one when the estimate is exact, so the two paths of the measurement agree."""
    map_T_odom = Pose2D(*map_T_odom)
    station_T_base = Pose2D(STATION.connector_offset + CONNECTOR_X + distance, lateral, math.pi + yaw)
    map_T_base = STATION.pose.compose(station_T_base)
    odom_T_station = map_T_odom.inverse().compose(STATION.pose)
    odom_T_base = map_T_odom.inverse().compose(map_T_base)
    truth = connector_alignment(STATION, map_T_base, CONNECTOR_X)
    estimate = estimate_alignment(STATION, odom_T_station, odom_T_base, CONNECTOR_X)
    for a, b in zip(truth, estimate):
        assert a == pytest.approx(b, abs=1e-9)
    if yaw == 0.0:                       # facing the station: the plates are base_link's y off
        assert truth.distance_m == pytest.approx(distance, abs=1e-9)
        assert truth.lateral_m == pytest.approx(lateral, abs=1e-9)


def test_an_estimate_off_by_5_mm_to_the_side_sees_the_plates_5_mm_the_other_way():
    docked = STATION.pose.compose(STATION.mating_pose(CONNECTOR_X))
    off = STATION.pose.compose(Pose2D(0.0, 0.005, 0.0))        # the estimate, 5 mm to the left
    a = estimate_alignment(STATION, off, docked, CONNECTOR_X)
    assert a.lateral_m == pytest.approx(-0.005, abs=1e-9)
    assert a.distance_m == pytest.approx(0.0, abs=1e-9) and a.yaw_error_rad == pytest.approx(0.0, abs=1e-9)
    assert connector_alignment(STATION, docked, CONNECTOR_X).lateral_m == pytest.approx(0.0, abs=1e-9)


def test_result_codes_are_named_by_docking_result_and_unknown_ones_kept_in_the_line():
    assert [result_label(c) for c in (None, 11, 99)] == ["-", "NOT_CHARGING(11)", "99"]


def test_a_robot_of_several_is_named_and_the_fleet_line_adds_every_cycle_and_the_collisions():
    one = [{"docked": True, "lateral_mm": -2.0, "yaw_deg": 0.4}, {"docked": False}]
    two = [{"docked": True, "lateral_mm": 4.0, "yaw_deg": -0.2}]
    assert summary(one, robot="leela1") == "RESULT robot=leela1 docked=1/2 lateral_mm_median=2.0 yaw_deg_median=0.40"
    assert cycle_line(1, 2, dict(one[1], station="room301", dock_result=3), robot="leela1").startswith(
        "cycle 1/2 leela1 at room301: dock=")
    assert fleet_summary({"leela1": one, "leela2": two}, 3) == (
        "RESULT robots=2 docked=2/3 lateral_mm_median=3.0 yaw_deg_median=0.30 collisions=3")
    assert fleet_summary({"leela1": one, "leela2": two}, None) == (
        "RESULT robots=2 docked=2/3 lateral_mm_median=3.0 yaw_deg_median=0.30 collisions=unknown")


def test_the_fleet_results_hold_every_cycle_with_its_robot_the_line_and_each_robots_summary():
    one = {"cycles": [{"cycle": 1, "docked": True, "lateral_mm": -2.0, "yaw_deg": 0.4},
                      {"cycle": 2, "docked": False}],
           "summary": "RESULT robot=leela1 docked=1/2", "meta": {"station": "room301"}}
    two = {"cycles": [{"cycle": 1, "docked": True, "lateral_mm": 4.0, "yaw_deg": -0.2}],
           "summary": "RESULT robot=leela2 docked=1/1"}
    combined = fleet_results({"leela2": two, "leela1": one}, 0)
    assert [(c["robot"], c["cycle"]) for c in combined["cycles"]] == [("leela2", 1), ("leela1", 1),
                                                                     ("leela1", 2)]
    assert combined["cycles"][1] == dict(one["cycles"][0], robot="leela1")
    assert "robot" not in one["cycles"][0]                          # the inputs are left as they were
    assert combined["summary"] == fleet_summary({"leela2": two["cycles"], "leela1": one["cycles"]}, 0)
    assert combined["collisions"] == 0
    assert combined["robots"] == {"leela2": {"summary": two["summary"], "meta": {}},
                                  "leela1": {"summary": one["summary"], "meta": {"station": "room301"}}}
    assert json.loads(json.dumps(combined)) == combined
    unknown = fleet_results({"leela1": one}, None)
    assert unknown["collisions"] is None and unknown["summary"].endswith(" collisions=unknown")
