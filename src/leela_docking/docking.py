"""The docking state machine of thesis 7.3.1 as a pure object: inputs in, command out.

SEARCHING_STATION -> DOCKING_STATION -> MATING -> done (dock goal), UNDOCKING -> done (undock
goal, and the back-off after a failed mating). It owns no clock, topic or thread: the caller
passes the time and the latest sensor data in ``DockingInputs`` at every control period and sends
the returned ``DockingOutput.command`` to the robot. Every transition, limit and timeout is
therefore a unit test that runs in microseconds.

Time limits count the time the robot is allowed to move: while it waits for an obstacle to
clear, only the obstacle wait runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional, Tuple

from .config import dataclass_from_params, non_negative, positive, reject_unknown
from .control import STOP, HeadingControllerParams, Twist2D, VelocityLimiter, heading_control
from .errors import (DockingCommand, DockingError, DockingResult, DockingState, InvalidCommandError,
                     MarkersLostError, MatingTimeoutError, ObstacleTimeoutError, OdometryLostError,
                     StationNotFoundError, UndockTimeoutError, DockingTimeoutError)
from .geometry import TWO_PI, Pose2D, wrap_angle
from .guidance import VARIANTS, distance_to_mating, make_guidance
from .station import Station

# Bits of /obstacle_detected (thesis table 7.1): 1 dock zone, 2 undock zone, 3 both.
DOCK_ZONE = 1
UNDOCK_ZONE = 2
UNDOCK_SLOWDOWN = 0.10   # m before the undock distance where the robot starts to slow down


@dataclass
class DockingParams:
    """Parameters of the state machine. Units: m, s, rad, m/s, rad/s. Defaults: config/docking.yaml."""

    guidance: str = "2a"                  # guidance variant, one of guidance.VARIANTS
    target_tolerance: float = 0.05        # m, variants 2a-3b: this near T starts the final leg
    guidance_view_angle: float = 0.4      # rad, 2b/3b: max angle driving direction vs centre marker
    robot_connector_x: float = 0.18       # m, robot contact plates ahead of base_link
    search_angular_speed: float = 0.15    # rad/s, turn rate while searching (<= 0.15, SPEC 3)
    search_turns: float = 2.0             # full turns before STATION_NOT_FOUND
    search_timeout: float = 100.0         # s of searching before STATION_NOT_FOUND
    centre_marker_max_age: float = 0.5    # s, the centre marker counts as seen this long
    markers_lost_timeout: float = 1.5     # s without any station marker -> MARKERS_LOST
    docking_timeout: float = 90.0         # s for the approach to the mating start
    mating_start_distance: float = 0.06   # m before contact where the approach becomes MATING
    mating_speed: float = 0.04            # m/s forward while mating
    mating_timeout: float = 15.0          # s of mating before the back-off and MATING_TIMEOUT
    undock_distance: float = 0.50         # m to drive back when undocking
    undock_speed: float = 0.10            # m/s backward
    undock_timeout: float = 20.0          # s for the undock distance
    obstacle_timeout: float = 30.0        # s of waiting for an obstacle to clear
    odometry_timeout: float = 1.0         # s without odometry -> ODOMETRY_LOST
    cruise_speed: float = 0.10            # m/s forward speed of the approach
    min_speed: float = 0.03               # m/s slowest forward speed while approaching
    slowdown_distance: float = 0.25       # m before the mating start where the approach slows
    heading_gain: float = 1.5             # 1/s
    max_angular_speed: float = 0.5        # rad/s
    turn_in_place_error: float = 0.35     # rad
    max_linear_accel: float = 0.4         # m/s^2
    max_angular_accel: float = 1.5        # rad/s^2

    @staticmethod
    def from_params(source, prefix: str = "") -> "DockingParams":
        positive_fields = ("target_tolerance", "guidance_view_angle", "search_angular_speed", "search_turns", "search_timeout",
                           "centre_marker_max_age", "markers_lost_timeout", "docking_timeout",
                           "mating_speed", "mating_timeout", "undock_distance", "undock_speed",
                           "undock_timeout", "obstacle_timeout", "odometry_timeout", "cruise_speed",
                           "heading_gain", "max_angular_speed", "turn_in_place_error",
                           "max_linear_accel", "max_angular_accel")
        checks = {name: positive for name in positive_fields}
        checks.update({"robot_connector_x": non_negative, "mating_start_distance": non_negative,
                       "min_speed": non_negative, "slowdown_distance": non_negative,
                       "guidance": lambda v: None if v in VARIANTS else f"must be one of {list(VARIANTS)}",
                       "search_angular_speed": lambda v: None if 0 < v <= 0.15 else
                       "must be in (0, 0.15] rad/s: detection degrades above 0.15 rad/s (SPEC 3)"})
        if isinstance(source.get("guidance"), (int, float)) and not isinstance(source.get("guidance"), bool):
            source = dict(source, guidance=str(source["guidance"]))  # YAML reads `guidance: 1` as int
        return dataclass_from_params(DockingParams, source, prefix, checks)

    def heading_params(self) -> HeadingControllerParams:
        return HeadingControllerParams(self.cruise_speed, self.min_speed, self.slowdown_distance,
                                       self.heading_gain, self.max_angular_speed, self.turn_in_place_error)


@dataclass
class CoreNodeParams:
    """leela_docking_core's own parameters; the state machine's (DockingParams) share its namespace."""

    stations_file: str = ""               # default: config/stations.yaml of this package
    station: str = "room301"              # name of the station to dock to
    base_frame: str = "base_link"
    control_rate: float = 10.0            # Hz (thesis 7.3.4: 10 Hz)
    use_mux: bool = True                  # select our input on the mux while driving
    mux_service: str = "mux_cmdvel/select"
    mux_timeout: float = 5.0              # s to wait for the mux service at a goal's start
    mux_fallback_input: str = "cmd_vel_nav"  # handed back if the mux's previous input was ours
    camera_tf_timeout: float = 1.0        # s to wait for base_link <- camera frame
    tracker_smoothing: float = 0.4
    tracker_reset_distance: float = 0.25  # m
    tracker_reset_angle: float = 0.35     # rad

    @staticmethod
    def split(source, prefix: str = "") -> "Tuple[CoreNodeParams, DockingParams]":
        """Read one parameter namespace holding both the node's and the state machine's keys."""
        own = set(CoreNodeParams.__dataclass_fields__)
        reject_unknown(source, own | set(DockingParams.__dataclass_fields__), prefix)
        node = dataclass_from_params(CoreNodeParams, {k: v for k, v in source.items() if k in own}, prefix,
                                     {"control_rate": positive, "mux_timeout": positive,
                                      "camera_tf_timeout": positive, "tracker_smoothing": positive})
        machine = DockingParams.from_params({k: v for k, v in source.items() if k not in own}, prefix)
        return node, machine


class DockingInputs(NamedTuple):
    """What the state machine knows at one control period. Times in s on one clock."""

    now: float
    odom_pose: Optional[Pose2D]           # odom_T_base, None before the first odometry
    odom_stamp: float                     # time of odom_pose
    station_pose: Optional[Pose2D]        # station_T_base (filtered + odometry), None if never seen
    last_marker_seen: float               # time of the last detection of any station marker
    last_centre_marker_seen: float        # time of the last detection of the centre marker
    markers_visible: int                  # station markers in the latest camera frame
    obstacle: int                         # /obstacle_detected code 0..3
    endstop: bool                         # connector contact


class DockingOutput(NamedTuple):
    command: Twist2D
    state: DockingState
    result: Optional[DockingResult]       # set on the period the goal ends
    message: str
    waiting_for_obstacle: bool
    distance_to_mating_point: float       # m, NaN while unknown


class DockingStateMachine:
    """One goal at a time: ``start`` it, call ``step`` each period until ``result`` is set."""

    def __init__(self, params: DockingParams, station: Station):
        self.params = params
        self.station = station
        self.mating_pose = station.mating_pose(params.robot_connector_x)
        self.guidance = make_guidance(params.guidance, station.target_distance, params.target_tolerance,
                                      params.guidance_view_angle)
        self.heading_params = params.heading_params()
        self.limiter = VelocityLimiter(max(params.cruise_speed, params.undock_speed, params.mating_speed),
                                       max(params.max_angular_speed, params.search_angular_speed),
                                       params.max_linear_accel, params.max_angular_accel)
        self.state = DockingState.IDLE
        self.result: Optional[DockingResult] = None
        self.message = ""
        self._pending_failure: Optional[DockingError] = None

    # -- goal life cycle -------------------------------------------------------------------
    def start(self, command: int, now: float) -> None:
        """Begin a goal. Raises InvalidCommandError for an unknown ``docking_command``."""
        if command not in (DockingCommand.DOCK, DockingCommand.UNDOCK):
            raise InvalidCommandError(f"docking_command {command} is neither DOCK (0) nor UNDOCK (2)")
        self.result = None
        self.message = ""
        self._pending_failure = None
        self.limiter.stop()
        self.guidance.reset()
        self._last_now = now
        self._enter(DockingState.SEARCHING_STATION if command == DockingCommand.DOCK
                    else DockingState.UNDOCKING)

    def cancel(self, result: DockingResult = DockingResult.PREEMPTED, message: str = "goal cancelled") -> DockingOutput:
        """End the goal at once with ``result``; the command is zero."""
        self._finish(result, message)
        return self._output(self.limiter.stop(), waiting=False, station_pose=None)

    @property
    def active(self) -> bool:
        return self.state != DockingState.IDLE

    def _enter(self, state: DockingState) -> None:
        self.state = state
        self._active_time = 0.0          # time spent moving in this state
        self._obstacle_since: Optional[float] = None
        self._turned = 0.0               # searching: |yaw| turned, rad
        self._last_yaw: Optional[float] = None
        self._undock_start: Optional[Pose2D] = None

    def _finish(self, result: DockingResult, message: str) -> None:
        self.result = DockingResult(result)
        self.message = message or self.result.name
        self.state = DockingState.IDLE

    # -- one control period --------------------------------------------------------------
    def step(self, inputs: DockingInputs) -> DockingOutput:
        """Advance by one control period and return the command for the robot."""
        if not self.active:
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        dt = max(0.0, inputs.now - self._last_now)
        self._last_now = inputs.now
        try:
            if self.state == DockingState.SEARCHING_STATION and inputs.endstop:
                self._finish(DockingResult.SUCCESS, "already docked: endstop closed")
                return self._output(self.limiter.stop(), False, inputs.station_pose)
            if inputs.odom_pose is None or inputs.now - inputs.odom_stamp > self.params.odometry_timeout:
                raise OdometryLostError(f"no odometry for more than {self.params.odometry_timeout} s")
            if self._blocked_by_obstacle(inputs):
                return self._output(self.limiter.stop(), True, inputs.station_pose)
            self._active_time += dt
            handler = {DockingState.SEARCHING_STATION: self._searching,
                       DockingState.DOCKING_STATION: self._docking,
                       DockingState.MATING: self._mating,
                       DockingState.UNDOCKING: self._undocking}[self.state]
            command = handler(inputs)
        except DockingError as error:
            if self.state == DockingState.MATING and isinstance(error, MatingTimeoutError):
                # Back off: move_base cannot plan out of the tight spot in front of the station.
                self._pending_failure = error
                self._enter(DockingState.UNDOCKING)
                return self._output(self.limiter.stop(), False, inputs.station_pose)
            message = str(error)
            if self._pending_failure is not None:
                message = f"{self._pending_failure}; then the back-off failed: {error}"
            self._finish(error.result, message)
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        if command is None:  # the goal ended in this period
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        return self._output(self.limiter.limit(command, dt), False, inputs.station_pose)

    def _blocked_by_obstacle(self, inputs: DockingInputs) -> bool:
        zone = UNDOCK_ZONE if self.state == DockingState.UNDOCKING else DOCK_ZONE
        if not inputs.obstacle & zone:
            self._obstacle_since = None
            return False
        if self._obstacle_since is None:
            self._obstacle_since = inputs.now
        if inputs.now - self._obstacle_since > self.params.obstacle_timeout:
            raise ObstacleTimeoutError(f"obstacle in the {'undock' if zone == UNDOCK_ZONE else 'dock'} "
                                       f"zone for more than {self.params.obstacle_timeout} s")
        return True

    def _searching(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if inputs.now - inputs.last_centre_marker_seen <= p.centre_marker_max_age:
            self._enter(DockingState.DOCKING_STATION)
            return STOP
        yaw = inputs.odom_pose.yaw
        if self._last_yaw is not None:
            self._turned += abs(wrap_angle(yaw - self._last_yaw))
        self._last_yaw = yaw
        if self._turned >= p.search_turns * TWO_PI:
            raise StationNotFoundError(f"centre marker not seen in {p.search_turns:g} turns")
        if self._active_time > p.search_timeout:
            raise StationNotFoundError(f"centre marker not seen in {p.search_timeout:g} s of searching")
        return Twist2D(0.0, p.search_angular_speed)

    def _docking(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if inputs.now - inputs.last_marker_seen > p.markers_lost_timeout or inputs.station_pose is None:
            raise MarkersLostError(f"no station marker seen for more than {p.markers_lost_timeout} s")
        if self._active_time > p.docking_timeout:
            raise DockingTimeoutError(f"mating point not reached in {p.docking_timeout:g} s")
        robot = inputs.station_pose
        if distance_to_mating(robot, self.mating_pose) <= p.mating_start_distance:
            self._enter(DockingState.MATING)
            return self._mating(inputs)
        aim = self.guidance.aim(robot, self.mating_pose)
        return heading_control(aim.heading_error, aim.distance - p.mating_start_distance, self.heading_params,
                               curvature=aim.curvature)

    def _mating(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if inputs.endstop:
            self._finish(DockingResult.SUCCESS, "docked: endstop closed")
            return None
        if self._active_time > p.mating_timeout:
            raise MatingTimeoutError(f"no endstop contact within {p.mating_timeout:g} s of mating")
        robot = inputs.station_pose
        aim = self.guidance.aim(robot, self.mating_pose)
        # Keep the heading but never turn in place here: the plates are centimetres from the face.
        command = heading_control(aim.heading_error, math.inf, self.heading_params, speed=p.mating_speed)
        return Twist2D(p.mating_speed, command.angular)

    def _undocking(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        pose = inputs.odom_pose
        if self._undock_start is None:
            self._undock_start = pose
        start = self._undock_start
        if start.distance_to(pose.x, pose.y) >= p.undock_distance:
            if self._pending_failure is not None:
                self._finish(self._pending_failure.result, f"{self._pending_failure}; backed off "
                             f"{p.undock_distance:g} m")
            else:
                self._finish(DockingResult.SUCCESS, f"undocked: {p.undock_distance:g} m from the station")
            return None
        if self._active_time > p.undock_timeout:
            raise UndockTimeoutError(f"undock distance {p.undock_distance:g} m not covered in "
                                     f"{p.undock_timeout:g} s")
        # Straight back: hold the heading the robot had in the station; slow down for the last
        # centimetres so the motor lag does not carry the robot far past the distance.
        heading_error = wrap_angle(start.yaw - pose.yaw)
        angular = max(-p.max_angular_speed, min(p.max_angular_speed, p.heading_gain * heading_error))
        remaining = p.undock_distance - start.distance_to(pose.x, pose.y)
        speed = max(min(p.min_speed, p.undock_speed), p.undock_speed * min(1.0, remaining / UNDOCK_SLOWDOWN))
        return Twist2D(-speed, angular)

    def _output(self, command: Twist2D, waiting: bool, station_pose: Optional[Pose2D]) -> DockingOutput:
        distance = (distance_to_mating(station_pose, self.mating_pose) if station_pose is not None
                    else math.nan)
        return DockingOutput(command, self.state, self.result, self.message, waiting, distance)
