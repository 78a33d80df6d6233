"""The battery and charger model (leela_docking.sim.battery): time as an input, no ROS."""
from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.sim.battery import (BATTERY_CHECKS, Battery, BatteryParams, ChargerPhase, SupplyStatus,
                                       check_battery_params)

P = BatteryParams()
HOUR = 3600.0
CC = P.charge_current - P.load_current      # A into the battery in constant current


def soc_per(amperes, seconds, capacity=P.capacity):
    return amperes * seconds / HOUR / capacity


# -- parameters -----------------------------------------------------------------------------

def test_defaults_are_consistent_and_follow_the_thesis_battery():
    assert check_battery_params(P) is None
    assert P.capacity == 7.2                       # thesis 5.1: 12 V 7.2 Ah lead battery
    assert P.empty_voltage < P.full_voltage < P.float_voltage <= P.charge_voltage
    assert P.charge_current <= 0.3 * P.capacity    # SLA: initial charge current <= 0.3 C


@pytest.mark.parametrize("name, value", [("capacity", 0.0), ("initial_soc", 1.5),
                                         ("internal_resistance", 0.0), ("polarization", -0.1),
                                         ("load_current", -0.5), ("max_step", 0.0),
                                         ("end_current", 0.0)])
def test_a_bad_field_is_a_config_error_naming_it(name, value):
    with pytest.raises(ConfigError, match=f"parameter 'battery/{name}'"):
        dataclass_from_params(BatteryParams, {name: value}, prefix="battery/", checks=BATTERY_CHECKS)


def test_an_unknown_field_is_a_config_error():
    with pytest.raises(ConfigError, match="battery/capacty"):
        dataclass_from_params(BatteryParams, {"capacty": 7.0}, prefix="battery/", checks=BATTERY_CHECKS)


@pytest.mark.parametrize("change, name", [
    ({"full_voltage": 11.0}, "full_voltage"),
    ({"charge_current": 0.4}, "charge_current"),
    ({"end_current": 1.5}, "end_current"),
    ({"float_voltage": 12.5}, "float_voltage"),
    ({"charge_voltage": 13.0}, "charge_voltage"),
])
def test_cross_field_checks_name_the_field(change, name):
    problem = check_battery_params(replace(P, **change))
    assert problem is not None and problem[0] == name
    with pytest.raises(ValueError, match=name):
        Battery(replace(P, **change))


def test_supply_status_numbers_are_battery_states():
    # sensor_msgs/BatteryState power_supply_status (test_ros_battery_status.py checks the msg)
    assert [int(s) for s in SupplyStatus] == [0, 1, 2, 3, 4]


# -- the battery alone ----------------------------------------------------------------------

def test_open_circuit_voltage_is_linear_in_the_state_of_charge():
    b = Battery()
    assert b.open_circuit_voltage(0.0) == pytest.approx(11.8)
    assert b.open_circuit_voltage(0.5) == pytest.approx(12.3)
    assert b.open_circuit_voltage(1.0) == pytest.approx(12.8)
    assert b.terminal_voltage(0.8, 0.0) == pytest.approx(12.6)


def test_without_contact_the_load_discharges_the_battery_linearly():
    b = Battery(soc=0.8)
    r = b.update(0.0, contact=False)
    assert r.current == -P.load_current
    assert r.status is SupplyStatus.DISCHARGING and r.phase is ChargerPhase.OFF
    assert r.voltage == pytest.approx(12.6 - P.load_current * P.internal_resistance)
    r = b.update(HOUR)
    assert r.soc == pytest.approx(0.8 - soc_per(P.load_current, HOUR))
    assert r.charge == pytest.approx(r.soc * P.capacity)
    assert r.time == HOUR


def test_the_state_of_charge_stays_in_zero_to_one():
    b = Battery(soc=0.01)
    assert b.update(10 * HOUR).soc == 0.0
    b = Battery(soc=0.999)
    b.update(0.0, contact=True)
    assert b.update(10 * HOUR).soc == 1.0


# -- the charger ----------------------------------------------------------------------------

def test_contact_starts_a_constant_current_charge_of_the_supply_limit_minus_the_load():
    b = Battery(soc=0.2)
    before = b.update(0.0)
    r = b.update(0.0, contact=True)
    assert before.current < 0 < r.current
    assert r.current == pytest.approx(CC)
    assert r.phase is ChargerPhase.CONSTANT_CURRENT and r.status is SupplyStatus.CHARGING
    assert b.open_circuit_voltage(0.2) < r.voltage < P.charge_voltage
    r = b.update(1800.0)
    assert r.soc == pytest.approx(0.2 + soc_per(CC, 1800.0))
    assert r.current == pytest.approx(CC)
    assert r.voltage > before.voltage


def test_charge_cc_then_cv_taper_then_float():
    b = Battery(soc=0.2)
    b.update(0.0, contact=True)
    t, history = 0.0, []
    while t < 12 * HOUR:
        t += 60.0
        history.append(b.update(t))
        if history[-1].phase is ChargerPhase.FLOAT:
            break
    phases = [r.phase for r in history]
    assert phases[0] is ChargerPhase.CONSTANT_CURRENT and phases[-1] is ChargerPhase.FLOAT
    first_cv = phases.index(ChargerPhase.CONSTANT_VOLTAGE)
    first_float = phases.index(ChargerPhase.FLOAT)
    assert set(phases[:first_cv]) == {ChargerPhase.CONSTANT_CURRENT}
    assert set(phases[first_cv:first_float]) == {ChargerPhase.CONSTANT_VOLTAGE}
    # The voltage rises to the limit and stays there; the current tapers.
    assert all(r.voltage <= P.charge_voltage + 1e-9 for r in history)
    cv = history[first_cv:first_float]
    assert all(r.voltage == pytest.approx(P.charge_voltage) for r in cv)
    assert all(a.current > b_.current for a, b_ in zip(cv, cv[1:]))
    assert cv[-1].current > P.end_current >= history[first_float].current - 1e-9
    # Figures: constant current reaches the limit at ~60-65 %, the charge completes at ~96 %,
    # 5 to 8 hours after 20 % at 0.2 C (a usual 12 V SLA charge).
    assert 0.55 < history[first_cv].soc < 0.7
    assert 0.94 < history[first_float].soc < 0.98
    assert 5 * HOUR < t < 8 * HOUR
    full = history[first_float]
    assert full.status is SupplyStatus.FULL
    assert full.voltage == pytest.approx(P.float_voltage)
    assert 0.0 < full.current < P.end_current


def test_float_tops_up_to_full_and_never_beyond():
    b = Battery(soc=0.99)
    r = b.update(0.0, contact=True)
    assert r.phase is ChargerPhase.FLOAT  # already past the end current at contact
    r = b.update(48 * HOUR)
    assert r.soc == 1.0 and r.status is SupplyStatus.FULL
    assert 0.0 < r.current < 0.05   # the float current (gassing)
    assert r.voltage == pytest.approx(P.float_voltage)


def test_losing_contact_ends_the_session_and_the_next_contact_charges_again():
    b = Battery(soc=0.99)
    b.update(0.0, contact=True)
    assert b.update(HOUR).status is SupplyStatus.FULL
    r = b.update(HOUR, contact=False)
    assert r.status is SupplyStatus.DISCHARGING and r.current == -P.load_current
    b.update(HOUR + 2 * HOUR)
    b.set_soc(3 * HOUR, 0.7)
    r = b.update(3 * HOUR, contact=True)
    assert r.status is SupplyStatus.CHARGING and r.phase is ChargerPhase.CONSTANT_VOLTAGE
    assert r.current > P.end_current


def test_contact_without_charger_does_not_charge():
    b = Battery(soc=0.5)
    r = b.update(0.0, contact=True, charger_enabled=False)
    assert r.status is SupplyStatus.NOT_CHARGING and r.current == -P.load_current
    assert b.update(HOUR).soc == pytest.approx(0.5 - soc_per(P.load_current, HOUR))
    r = b.update(HOUR, charger_enabled=True)
    assert r.status is SupplyStatus.CHARGING and r.current == pytest.approx(CC)


def test_inputs_apply_from_the_time_they_are_given():
    b = Battery(soc=0.3)
    b.update(0.0)
    b.update(100.0, contact=True)       # 100 s discharging, then charging
    r = b.update(200.0)
    assert r.soc == pytest.approx(0.3 - soc_per(P.load_current, 100.0) + soc_per(CC, 100.0))


def test_time_going_backwards_is_an_error():
    b = Battery()
    b.update(10.0)
    with pytest.raises(ValueError, match="backwards"):
        b.update(9.0)


def test_the_same_calls_give_the_same_results_and_the_step_hardly_matters():
    def run(times):
        b = Battery(soc=0.55)
        b.update(0.0, contact=True)
        for t in times:
            r = b.update(t)
        return r

    fine = [0.2 * i for i in range(1, 5 * 3600 * 5 + 1)]      # 0.2 s steps over 5 h
    coarse = [5 * HOUR]                                        # one call: max_step substeps
    assert run(coarse) == run(coarse)
    a, c = run(fine), run(coarse)
    assert a.phase is c.phase
    assert a.soc == pytest.approx(c.soc, abs=1e-4)
    assert a.current == pytest.approx(c.current, rel=1e-3)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.lists(st.tuples(st.floats(0.0, 3000.0), st.booleans(),
                                               st.booleans()), min_size=1, max_size=30))
def test_invariants_under_any_inputs(soc, steps):
    b = Battery(soc=soc)
    t = 0.0
    for dt, contact, enabled in steps:
        t += dt
        r = b.update(t, contact, enabled)
        assert 0.0 <= r.soc <= 1.0
        assert r.current <= CC + 1e-9
        if contact and enabled:
            assert r.status in (SupplyStatus.CHARGING, SupplyStatus.FULL)
            assert r.current >= 0.0
            assert r.voltage <= P.charge_voltage + 1e-9
        else:
            assert r.current == -P.load_current
            assert r.status is (SupplyStatus.NOT_CHARGING if contact else SupplyStatus.DISCHARGING)
        assert math.isfinite(r.voltage)
