"""The robot's side of a station reservation: which station its docking core keeps leased.

The station manager (nodes/station_manager) grants a lease that lapses unless it is renewed.
leela_dock reserves the station and renews the lease while it drives there; the docking core
renews it from the moment a DOCK goal names the station until an UNDOCK leaves it, so the lease
lives as long as the robot is on its way, docked or charging, and only there:

- DOCK goal for station S: hold S (renew now, then every ``renew_period``).
- DOCK ends in success: keep holding S (the robot stands in it).
- DOCK ends otherwise: stop renewing, release nothing (leela_dock may try again under its own
  renewals; with no client left, the lease lapses on the manager's clock).
- UNDOCK ends in success: release S.

Time is an argument (s, the caller's clock); nothing here calls the manager.
"""
from __future__ import annotations

import math
from typing import Optional

from ..core.errors import DockingCommand, DockingResult


class RobotLease:
    """The station held and when its next renewal is due."""

    def __init__(self, renew_period: float):
        if not math.isfinite(renew_period) or renew_period <= 0:
            raise ValueError(f"renew_period must be a positive number of seconds, got {renew_period!r}")
        self.renew_period = renew_period
        self.station: Optional[str] = None
        self._next = math.inf

    def goal_started(self, command: int, station: str, now: float) -> None:
        """A goal began; ``station`` is the one the core docks to (its current one when the goal
        named none)."""
        if command == DockingCommand.DOCK and station:
            self.station = station
            self._next = now

    def goal_ended(self, command: int, result: int) -> Optional[str]:
        """A goal ended with ``result``; the station to release now, if any."""
        success = result == DockingResult.SUCCESS
        if command == DockingCommand.DOCK and not success:
            self.station, self._next = None, math.inf
        elif command == DockingCommand.UNDOCK and success and self.station is not None:
            released, self.station, self._next = self.station, None, math.inf
            return released
        return None

    def renewal_due(self, now: float) -> Optional[str]:
        """The station to renew now (None when nothing is held or it is not yet time); the next
        renewal is then one ``renew_period`` later."""
        if self.station is None or now < self._next:
            return None
        self._next = now + self.renew_period
        return self.station

    def forget(self) -> None:
        """The manager says the lease is gone (NOT_HOLDER): stop renewing it."""
        self.station, self._next = None, math.inf
