"""Result codes of the leela_docking action and one exception per failure.

The numbers are the constants of ``action/leela_docking.action`` (a unit test keeps both equal).
``docs/result_codes.md`` tells an operator what each one means and what to do.
"""
from __future__ import annotations

from enum import IntEnum


class DockingCommand(IntEnum):
    """Goal ``docking_command`` values (thesis 7.3.1)."""

    DOCK = 0
    UNDOCK = 2


class DockingState(IntEnum):
    """Feedback ``docking_state`` values: the state machine's states (thesis 7.3.1)."""

    IDLE = 0
    SEARCHING_STATION = 1
    DOCKING_STATION = 2
    MATING = 3
    UNDOCKING = 4


class DockingResult(IntEnum):
    """Result ``docking_result`` values: 0 success, each other value one named failure."""

    SUCCESS = 0
    INVALID_COMMAND = 1      # the goal's docking_command is neither DOCK nor UNDOCK, or its station unknown
    STATION_NOT_FOUND = 2    # two search turns or the search time limit without the centre marker
    MARKERS_LOST = 3         # every station marker out of sight for longer than allowed mid-approach
    OBSTACLE_TIMEOUT = 4     # an obstacle stayed in the active lidar zone past the wait limit
    DOCKING_TIMEOUT = 5      # the approach to the mating point took longer than its limit
    MATING_TIMEOUT = 6       # no endstop contact within the mating limit (robot backed off)
    UNDOCK_TIMEOUT = 7       # the undock distance was not covered within its limit
    PREEMPTED = 8            # the goal was cancelled or replaced by a new one
    ODOMETRY_LOST = 9        # no odometry for longer than allowed while driving
    MUX_UNAVAILABLE = 10     # the cmd_vel mux could not be switched to, or was lost from, the docking input
    NOT_CHARGING = 11        # contact, but no charging current within the charge timeout (robot stays)
    CONNECTOR_UNAVAILABLE = 12  # the endstop reading went stale while it decided the outcome
    NOT_DOCKED = 13          # UNDOCK refused: no contact and not in front of the station
    STILL_DOCKED = 14        # UNDOCK drove its distance by odometry, but the endstop or the markers say
                             #   the robot is still at the station
    TIME_STOPPED = 15        # ROS time stopped advancing mid-goal (use_sim_time true without /clock?)
    APPROACH_BLOCKED = 16    # no way on: a body in the dock zone of the approach, or in the turning
                             #   circle with no room to back away, past a short limit
    STATION_OCCLUDED = 17    # the map puts the station in the camera's view, yet no marker is seen
                             #   (a body between, or the station not where the stations file says)


class DockingError(Exception):
    """A failure that ends a goal; ``result`` is the code reported to the client."""

    result = DockingResult.SUCCESS  # overridden by every subclass

    def __init__(self, message: str = ""):
        super().__init__(message or self.result.name)


def _error_class(result: DockingResult) -> type:
    name = "".join(part.capitalize() for part in result.name.split("_")) + "Error"
    return type(name, (DockingError,), {"result": result, "__doc__": f"Result {result.name}."})


InvalidCommandError = _error_class(DockingResult.INVALID_COMMAND)
StationNotFoundError = _error_class(DockingResult.STATION_NOT_FOUND)
MarkersLostError = _error_class(DockingResult.MARKERS_LOST)
ObstacleTimeoutError = _error_class(DockingResult.OBSTACLE_TIMEOUT)
DockingTimeoutError = _error_class(DockingResult.DOCKING_TIMEOUT)
MatingTimeoutError = _error_class(DockingResult.MATING_TIMEOUT)
UndockTimeoutError = _error_class(DockingResult.UNDOCK_TIMEOUT)
OdometryLostError = _error_class(DockingResult.ODOMETRY_LOST)
MuxUnavailableError = _error_class(DockingResult.MUX_UNAVAILABLE)
NotChargingError = _error_class(DockingResult.NOT_CHARGING)
ConnectorUnavailableError = _error_class(DockingResult.CONNECTOR_UNAVAILABLE)
NotDockedError = _error_class(DockingResult.NOT_DOCKED)
StillDockedError = _error_class(DockingResult.STILL_DOCKED)
TimeStoppedError = _error_class(DockingResult.TIME_STOPPED)
ApproachBlockedError = _error_class(DockingResult.APPROACH_BLOCKED)
StationOccludedError = _error_class(DockingResult.STATION_OCCLUDED)


class ConfigError(ValueError):
    """A missing or invalid parameter; the message names the parameter."""

    def __init__(self, name: str, problem: str):
        super().__init__(f"parameter '{name}': {problem}")
        self.name = name
