"""The test loop's logic (leela_docking.testing_loop): parameters, goal judging, the charge
step, the per-cycle line and the RESULT summary. No ROS."""
from __future__ import annotations

import os
from dataclasses import asdict

import pytest
import yaml

from leela_docking.config import dataclass_from_params
from leela_docking.errors import ConfigError
from leela_docking.sim.battery import SupplyStatus
from leela_docking.testing_loop import (TESTING_CHECKS, BatterySample, ChargeStep,
                                        TestingParams, battery_full, cycle_line,
                                        summary)

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "testing.yaml")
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
