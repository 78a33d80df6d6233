"""RobotLease: when the docking core renews or releases its station's lease."""
import math

import pytest

from leela_docking.core.errors import DockingCommand, DockingResult
from leela_docking.site.robot_lease import RobotLease

DOCK, UNDOCK = DockingCommand.DOCK, DockingCommand.UNDOCK


def test_a_dock_goal_holds_its_station_and_renews_it_every_period():
    lease = RobotLease(5.0)
    assert lease.renewal_due(0.0) is None
    lease.goal_started(DOCK, "room301", 10.0)
    assert lease.renewal_due(10.0) == "room301"
    assert lease.renewal_due(14.9) is None
    assert lease.renewal_due(15.0) == "room301"


def test_docked_it_keeps_renewing_and_the_undock_releases():
    lease = RobotLease(5.0)
    lease.goal_started(DOCK, "room301", 0.0)
    assert lease.goal_ended(DOCK, DockingResult.SUCCESS) is None
    assert lease.renewal_due(100.0) == "room301"
    lease.goal_started(UNDOCK, "room301", 200.0)
    assert lease.renewal_due(200.0) == "room301"            # still in the station while it backs out
    assert lease.goal_ended(UNDOCK, DockingResult.SUCCESS) == "room301"
    assert lease.station is None and lease.renewal_due(1e9) is None


def test_a_failed_dock_stops_renewing_without_releasing():
    lease = RobotLease(5.0)
    lease.goal_started(DOCK, "room301", 0.0)
    assert lease.goal_ended(DOCK, DockingResult.MARKERS_LOST) is None
    assert lease.station is None and lease.renewal_due(10.0) is None


def test_a_failed_undock_keeps_the_station():
    lease = RobotLease(5.0)
    lease.goal_started(DOCK, "room301", 0.0)
    lease.goal_ended(DOCK, DockingResult.SUCCESS)
    assert lease.goal_ended(UNDOCK, DockingResult.OBSTACLE_TIMEOUT) is None
    assert lease.station == "room301"


def test_forget_drops_a_lease_the_manager_no_longer_has():
    lease = RobotLease(5.0)
    lease.goal_started(DOCK, "room301", 0.0)
    lease.forget()
    assert lease.renewal_due(10.0) is None


@pytest.mark.parametrize("period", [0.0, -1.0, math.nan, math.inf])
def test_the_renew_period_must_be_a_positive_time(period):
    with pytest.raises(ValueError, match="renew_period"):
        RobotLease(period)
