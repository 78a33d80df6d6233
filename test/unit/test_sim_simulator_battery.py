"""The simulator's battery: charging while the endstop is closed, on the simulated clock."""
import pytest

from leela_docking.hardware.connector import SupplyStatus
from leela_docking.sim.battery import BatteryParams
from leela_docking.sim.simulator import Simulator
from leela_docking.sim.world import WorldParams

from test_sim_world import IDEAL, RCX, STATION, robot_at

P = BatteryParams()


def simulator(pose, **kwargs):
    return Simulator([STATION], pose, IDEAL, WorldParams(robot_connector_x=RCX), **kwargs)


def run(sim, seconds, dt=0.02):
    for _ in range(int(round(seconds / dt))):
        sim.step(dt)
    return sim.battery_reading


def test_away_from_the_station_the_battery_discharges():
    sim = simulator(robot_at(0.5))
    r = run(sim, 60.0)
    assert r.status is SupplyStatus.DISCHARGING and r.current == -P.load_current
    assert r.soc == pytest.approx(P.initial_soc - P.load_current * 60.0 / 3600.0 / P.capacity)
    assert r.time == pytest.approx(sim.time)


def test_driving_into_the_station_starts_the_charge_at_contact():
    sim = simulator(robot_at(0.3), battery=BatteryParams(initial_soc=0.3))
    sim.set_command(0.2, 0.0)
    readings = []
    for _ in range(250):
        sim.step(0.02)
        readings.append((sim.endstop, sim.battery_reading))
    assert sim.endstop
    for closed, r in readings:
        assert r.status is (SupplyStatus.CHARGING if closed else SupplyStatus.DISCHARGING)
    r = readings[-1][1]
    assert r.current == pytest.approx(P.charge_current - P.load_current)
    assert r.voltage > P.full_voltage
    soc = r.soc
    assert run(sim, 60.0).soc > soc


def test_the_charger_can_be_disabled_at_contact():
    sim = simulator(robot_at(0.0), charger_enabled=False)
    assert sim.endstop
    r = run(sim, 1.0)
    assert r.status is SupplyStatus.NOT_CHARGING and r.current < 0
    sim.set_charger_enabled(True)
    assert sim.battery_reading.status is SupplyStatus.CHARGING
    assert run(sim, 1.0).current > 0


def test_teleporting_away_ends_the_charge():
    sim = simulator(robot_at(0.0))
    assert run(sim, 1.0).status is SupplyStatus.CHARGING
    sim.teleport(robot_at(1.0))
    assert sim.battery_reading.status is SupplyStatus.DISCHARGING
