"""The core's SupplyStatus and SupplyHealth numbers are sensor_msgs/BatteryState's
power_supply_status and power_supply_health values."""
import pytest

BatteryState = pytest.importorskip("sensor_msgs.msg").BatteryState

from leela_docking.hardware.connector import SupplyHealth  # noqa: E402
from leela_docking.hardware.connector import SupplyStatus  # noqa: E402


@pytest.mark.parametrize("status", list(SupplyStatus))
def test_supply_status_matches_battery_state(status):
    assert getattr(BatteryState, f"POWER_SUPPLY_STATUS_{status.name}") == int(status)


@pytest.mark.parametrize("health", list(SupplyHealth))
def test_supply_health_matches_battery_state(health):
    assert getattr(BatteryState, f"POWER_SUPPLY_HEALTH_{health.name}") == int(health)
