"""The core's SupplyStatus numbers are sensor_msgs/BatteryState's power_supply_status values."""
import pytest

BatteryState = pytest.importorskip("sensor_msgs.msg").BatteryState

from leela_docking.sim.battery import SupplyStatus  # noqa: E402


@pytest.mark.parametrize("status", list(SupplyStatus))
def test_supply_status_matches_battery_state(status):
    assert getattr(BatteryState, f"POWER_SUPPLY_STATUS_{status.name}") == int(status)
