"""The docking state machine of thesis 7.3.1 as a pure object: inputs in, command out.

SEARCHING_STATION -> DOCKING_STATION -> MATING -> done (dock goal), UNDOCKING -> done (undock
goal, and the back-off after a failed mating). It owns no clock, topic or thread: the caller
passes the time and the latest sensor data in ``DockingInputs`` at every control period and sends
the returned ``DockingOutput.command`` to the robot. Every transition, limit and timeout is
therefore a unit test that runs in microseconds.

Time limits count the time the robot is allowed to move: while it waits for an obstacle to
clear, only the obstacle wait runs.

No false success: an endstop closure counts as contact only where the station estimate puts the
plates at the station's (or, with no recent estimate, after ``contact_debounce``); after contact
the robot stands still until the battery shows charging (current or charger voltage), else
NOT_CHARGING; an unknown endstop while mating stops the robot, then CONNECTOR_UNAVAILABLE; an
UNDOCK goal away from the station is refused (NOT_DOCKED).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import NamedTuple, Optional, Tuple

from .config import dataclass_from_params, in_range, non_negative, one_of, positive
from .control import (STOP, HeadingControllerParams, Twist2D, VelocityLimiter, floor_wheel_speeds,
                      heading_control)
from .errors import (ApproachBlockedError, ConfigError, ConnectorUnavailableError, DockingCommand,
                     DockingError, DockingResult, DockingState, DockingTimeoutError, InvalidCommandError,
                     MarkersLostError, MatingTimeoutError, NotChargingError, NotDockedError,
                     ObstacleTimeoutError, OdometryLostError, StationNotFoundError, StationOccludedError,
                     StillDockedError, UndockTimeoutError)
from .geometry import TWO_PI, Pose2D, wrap_angle
from .guidance import VARIANTS, GracefulParams, distance_to_mating, make_guidance
from .robot_model import (CONNECTOR_X_HOME, TURN_RADIUS_HOME, RobotGeometry, default_connector_x,
                          default_turn_radius)
from .obstacle_code import DOCK_ZONE, TURN_ZONE, UNDOCK_ZONE, UNKNOWN
from .station import Station

BACK_OFF_LIMIT = 2.0     # a retry's back-off ends after this many retry_distance driven at most
UNDOCK_SLOWDOWN = 0.10   # m before the undock distance where the robot starts to slow down
REACQUIRE_FACING = 0.05  # rad: a re-acquire turn this near facing the estimated station stops and looks

# Former parameters of leela_docking_core, and where their values live now.
MOVED_PARAMETERS = {"robot_connector_x": CONNECTOR_X_HOME, "robot_turn_radius": TURN_RADIUS_HOME}


@dataclass
class DockingParams:
    """Parameters of the state machine. Units: m, s, rad, m/s, rad/s. Their defaults, units and
    meanings are written to config/docking.yaml from here (leela_docking.params.config_files)."""

    # Thesis 7.3.3 variant: "1" straight at the centre marker; "2a" straight to the target point T
    # on the normal, then "1" (the thesis' choice); "2b" as 2a with T as far out as keeps the centre
    # marker in view; "3a" an arc to T tangent to the normal; "3b" as 3a with T as far out as possible;
    # "graceful" (not the thesis'; the default, chosen by docs/guidance_comparison.md): the smooth
    # control law below, arriving along the normal. The thesis' variants keep their thesis behaviour
    # with blind_time, blind_distance, reacquire_timeout and max_retries at 0.
    guidance: str = "graceful"            # guidance variant, one of guidance.VARIANTS
    target_tolerance: float = 0.05        # m, 2a-3b: this near the target point T starts the final leg
    guidance_view_angle: float = 0.4      # rad, 2b/3b: max angle between driving direction and centre marker
    # guidance graceful: the smooth control law of Park and Kuipers (ICRA 2011), as Nav2's graceful
    # controller and opennav_docking use it, with their default gains.
    graceful_k_phi: float = 3.0           # 1, weight of the target's orientation in the reference heading
    graceful_k_delta: float = 2.0         # 1, gain of the heading toward the reference heading
    graceful_beta: float = 0.2            # 1, how fast the speed falls with the path's curvature ...
                                          #   (opennav: 0.4 at 0.10-0.25 m/s; 0.2 keeps 0.12 m/s on a
                                          #   0.5 m radius at the 0.25 m/s cruise)
    graceful_lambda: float = 2.0          # 1, ... and how sharply: v = cruise / (1 + beta |k|^lambda)
    graceful_final_distance: float = 0.20  # m before the mating point: the staging point on the normal,
                                          #   where the final leg starts ...
    graceful_handover_distance: float = 0.16  # m, ... this near which the final leg starts: a
                                          #   final leg of about 0.2-0.35 m converges onto the
                                          #   normal before contact (bench/verify --suite wide:
                                          #   yaw p99 1.01 deg at 0.10 / 0.12, 0.83 at 0.20 / 0.16)
    graceful_final_lookahead: float = 0.15  # m, the final leg aims at the point of the normal this far
                                          #   ahead of the robot, so it arrives along the normal
                                          #   (0: straight at the centre marker, which arrives
                                          #   turned by lateral / 0.18 m: 1 deg per 3 mm)
    # m, robot contact plates ahead of base_link: not a parameter, the URDF's connector_joint
    # (robot_model; from_params takes it from the robot geometry it is given). It is not written to
    # config/docking.yaml (MOVED_PARAMETERS); the comment below the field is, in its place.
    robot_connector_x: float = field(default_factory=default_connector_x)
    # The robot's contact plates ahead of base_link are not a parameter: the core reads them from the
    # URDF (connector_joint's x in /robot_description, else config/leela.urdf), as the simulator and
    # the test loop do; setting robot_connector_x here stops the node with that message.
    # m, the circle the body's corners sweep turning in place: not a parameter either, the URDF's
    # base_link box (RobotGeometry.radius; from_params takes it from the robot geometry).
    robot_turn_radius: float = field(default_factory=default_turn_radius)
    # No turn in place at the face: a search that starts with the station (its estimate, or the
    # last one before the goal, or the last contact) less than this beyond the turning circle ahead
    # of the robot first moves straight away from it (gated by the zone of that direction).
    face_clearance: float = 0.05          # m between the turning circle and the station's face
    search_angular_speed: float = 0.15    # rad/s, rotation while searching
                                          #   (<= 0.15: detection degrades above, SPEC 3)
    search_turns: float = 2.0             # full turns before STATION_NOT_FOUND
    search_timeout: float = 120.0         # s of searching before STATION_NOT_FOUND
                                          #   (2 turns with their pauses: ~100 s)
    # With the robot localised (map -> base_link), the map says where the station should be: the
    # search turns toward it by the shorter way, and looks while it should be in view.
    map_view_angle: float = 0.35          # rad off the camera axis (half the 60 deg field of view,
                                          #   less amcl's few degrees and the markers' width) ...
    map_view_distance: float = 2.3        # m, ... and this near (50 mm markers: 2.5 m, less amcl's
                                          #   error and the camera ahead of base_link) with the face
                                          #   toward the robot (map_face_angle), the station counts as in
                                          #   view: the search stands and looks ...
    map_face_angle: float = 1.0           # rad, the robot at most this far off the face normal ...
    occluded_timeout: float = 2.0         # s, ... and no marker of it in this long of camera frames
                                          #   -> STATION_OCCLUDED (a body between, or the station moved)
    search_step: float = 0.5              # rad turned between two pauses of the search ...
    search_pause: float = 0.6             # s standing still: the real detector misses far, oblique markers
                                          #   in the motion blur of the turn (0: a steady turn, the thesis);
                                          #   the search looks first, then turns
    camera_frame_max_age: float = 1.0     # s: the search turns only while camera frames (with or without
                                          #   markers) arrive; a camera not started yet or dead: stand still
                                          #   (a turn would sweep past the station unseen)
    centre_marker_max_age: float = 0.5    # s, the centre marker counts as seen for this long
    markers_lost_timeout: float = 1.5     # s without any station marker mid-approach -> MARKERS_LOST ...
    blind_time: float = 8.0               # s, ... unless the approach may go on blind (on the
                                          #   odometry-carried estimate) this long ...
    blind_distance: float = 1.0           # m, ... and this far; 0: the thesis' rule
    reacquire_timeout: float = 10.0       # s of turning toward the estimated station before
                                          #   MARKERS_LOST (0: none, the thesis)
    docking_timeout: float = 90.0         # s for the approach to the mating start -> DOCKING_TIMEOUT
    mating_start_distance: float = 0.06   # m before contact where the approach turns into MATING
    mating_speed: float = 0.06            # m/s, forward speed while mating (the plates' springs take
                                          #   it; the motor model's lag stops the robot in 1 cm)
    mating_timeout: float = 15.0          # s of mating without contact -> back off, MATING_TIMEOUT
    max_retries: int = 2                  # re-approaches after a bad alignment at the mating start or
                                          #   a mating timeout, before a failure is reported
                                          #   (0: none, the thesis)
    precontact_margin: float = 0.8        # 1: mating starts only if the plates are predicted within
                                          #   this share of the station's contact tolerances
                                          #   (else a retry, if any is left) ...
    precontact_yaw: float = 0.03          # rad, ... and the heading within this (0: precontact_margin x
                                          #   the station's contact_yaw_tolerance). On the final leg
                                          #   the estimate's heading is off the true one by the
                                          #   camera's mount yaw, which a retry cannot mend: 0.02
                                          #   retried a camera 1.5 deg off on most approaches
    retry_distance: float = 0.40          # m from the mating point the robot backs off to before it retries
                                          #   (room for the approach to line up again at its speed)
    undock_distance: float = 0.50         # m to drive back when undocking
    undock_speed: float = 0.10            # m/s, backward speed
    undock_timeout: float = 20.0          # s for the undock distance -> UNDOCK_TIMEOUT
    undock_max_angular_speed: float = 0.1  # rad/s, heading correction while backing out: the undock
                                          #   zone (6 cm beside the body) does not hold the corners'
                                          #   sweep of a faster turn
    undock_estimate_tolerance: float = 0.2  # m: an undock succeeds only with the endstop open (or
                                          #   unknown) and, where the markers are seen at the end, the
                                          #   plates at least undock_distance minus this from the
                                          #   station's (wheels slipping against the connector, or
                                          #   odometry restarting, drive no distance) -> else STILL_DOCKED
    # Each command is gated by the lidar zone of its motion: forward by the dock zone, backward by
    # the undock zone, a turn in place by the turning circle (obstacle_detected bit 4).
    lidar_turn_zone: bool = True          # false: turns in place are gated by the dock zone (a
                                          #   lidarSafety that publishes only the thesis' 0..3)
    turn_backoff_distance: float = 0.30   # m a robot too near something to turn backs away (straight,
                                          #   undock zone clear) per goal, then turns ...
    turn_blocked_timeout: float = 5.0     # s, ... and with no room to turn nor to back away, waits this
                                          #   long -> APPROACH_BLOCKED
    approach_blocked_timeout: float = 5.0  # s a body in the way stops the approach (DOCKING_STATION:
                                          #   the dock zone, or the undock zone backing off for a retry)
                                          #   -> APPROACH_BLOCKED: leela_dock then has move_base plan
                                          #   round it (0: wait obstacle_timeout instead)
    obstacle_timeout: float = 30.0        # s of waiting for an obstacle to clear -> OBSTACLE_TIMEOUT ...
    obstacle_window: float = 60.0         # s, ... counted as blocked time within this window: an
                                          #   obstacle at the edge of the zone that flickers on and off
                                          #   times out too
    goal_timeout: float = 600.0           # s from a goal's start to its end, whatever it waits for
                                          #   (obstacles, odometry, the endstop) -> DOCKING_TIMEOUT, or
                                          #   UNDOCK_TIMEOUT for an UNDOCK goal
    odometry_timeout: float = 1.0         # s without odometry while active -> ODOMETRY_LOST
    odometry_wait: float = 5.0            # s a goal stands still waiting for a first odometry message
                                          #   (none since the node started or the clock stepped back)
                                          #   -> ODOMETRY_LOST: a goal sent as the graph comes up
    cruise_speed: float = 0.25            # m/s, forward speed of the approach (Leela cruises at 0.5,
                                          #   SPEC 1; opennav's graceful docking at 0.10-0.25)
    min_speed: float = 0.05               # m/s, slowest approach speed (weak motors stall below; above
                                          #   min_wheel_speed so that a straight crawl needs no floor)
    slowdown_distance: float = 0.40       # m before the mating start where the approach slows down
                                          #   (from the cruise speed to min_speed: 1.6 s at 0.25 m/s, and
                                          #   the estimate settles at the slow end)
    heading_gain: float = 1.5             # 1/s, P gain on the heading error
    max_angular_speed: float = 0.8        # rad/s (the motor model allows 2.0)
    turn_in_place_error: float = 0.10     # rad, turn without driving above this heading error (the
                                          #   final leg: a larger one driven off sweeps the plates
                                          #   aside and arrives turned, 0.35 gave yaw p99 1.5 deg)
    max_linear_accel: float = 0.4         # m/s^2
    # Weak motors: a standing wheel commanded slower than its breakaway does not start, a turning one
    # slower than its deadband stops. No command asks a wheel for a speed between zero and this: a
    # slower one is scaled up to it (the same path) or, nearer zero, stopped; turns in place (search,
    # re-acquire) turn in bursts at least this fast and pause to look. 0.045 breaks away a wheel with
    # a 3 cm/s deadband and 30 % more static friction (0.039 m/s) with 15 % to spare for a wheel's
    # gain error; Leela's own breakaway is below the 1.8 cm/s its wheels get from the thesis' 0.15
    # rad/s search turn.
    min_wheel_speed: float = 0.045        # m/s per wheel (0: no floor, the thesis)
    wheel_separation: float = 0.24        # m between the drive wheels (the body is 0.28 m wide)
    max_angular_accel: float = 1.5        # rad/s^2

    # Contact and charging, no false success: contact must be plausible, charging confirmed.
    contact_tolerance: float = 0.06       # m, plates this near the station's (by the station estimate)
                                          #   for a contact to count
    contact_heading_tolerance: float = 0.5  # rad, heading this near facing the station for a contact to count
    contact_debounce: float = 2.0         # s closed without a break for a contact to count with no recent
                                          #   station estimate
    endstop_wait_timeout: float = 2.0     # s of an unknown (stale) endstop while mating (robot stopped)
                                          #   -> CONNECTOR_UNAVAILABLE
    require_charging: bool = True         # docked = contact + charging current (false: contact alone)
    charging_current_threshold: float = 0.1  # A into the battery that counts as charging
                                          #   (dock_connector's threshold too)
    charging_voltage_threshold: float = 13.2  # V only a charger gives the 12 V battery (a full one draws
                                          #   little current); 0 = off (charging current only)
    charge_timeout: float = 10.0          # s from contact to charging current -> NOT_CHARGING (robot stays)
    charge_confirm_time: float = 0.5      # s the battery readings must show charging without a break
                                          #   (0: one reading): not one sample
    discharge_tolerance: float = 0.05     # A: a charger's voltage counts only while the current is above
                                          #   minus this (13.3 V while discharging at -1.5 A is surface
                                          #   charge or an ADC reference off, not a charger)
    undock_when_not_docked: bool = False  # true: UNDOCK drives back even with no contact, away from a station
    undock_docked_distance: float = 0.15  # m, with the endstop open (no contact): plates this near the
                                          #   station's count as docked

    @staticmethod
    def from_params(source, prefix: str = "", robot: Optional[RobotGeometry] = None) -> "DockingParams":
        """The state machine's parameters from ``source``; ``robot_connector_x`` from ``robot``
        (default: the package's URDF), never from ``source``."""
        positive_fields = ("goal_timeout", "obstacle_window", "undock_max_angular_speed",
                           "target_tolerance", "guidance_view_angle", "graceful_k_phi",
                           "graceful_k_delta", "graceful_beta", "graceful_lambda",
                           "graceful_final_distance", "graceful_handover_distance", "search_angular_speed",
                           "search_turns", "search_timeout",
                           "centre_marker_max_age", "markers_lost_timeout", "docking_timeout", "search_step",
                           "mating_speed", "mating_timeout", "undock_distance", "undock_speed",
                           "undock_timeout", "obstacle_timeout", "odometry_timeout", "odometry_wait", "cruise_speed",
                           "heading_gain", "max_angular_speed", "turn_in_place_error",
                           "max_linear_accel", "max_angular_accel", "contact_tolerance",
                           "contact_heading_tolerance", "endstop_wait_timeout", "charge_timeout",
                           "undock_docked_distance")
        checks = {name: positive for name in positive_fields}
        checks.update({"robot_connector_x": non_negative, "robot_turn_radius": non_negative,
                       "face_clearance": non_negative, "turn_backoff_distance": non_negative,
                       "graceful_final_lookahead": non_negative,
                       "map_view_angle": in_range(0, math.pi / 2, low_open=True),
                       "map_view_distance": positive, "map_face_angle": in_range(0, math.pi / 2, low_open=True),
                       "occluded_timeout": positive,
                       "turn_blocked_timeout": positive, "approach_blocked_timeout": non_negative,
                       "undock_estimate_tolerance": non_negative,
                       "charge_confirm_time": non_negative, "discharge_tolerance": non_negative,
                       "min_wheel_speed": non_negative, "wheel_separation": positive,
                       "camera_frame_max_age": positive,
                       "search_pause": non_negative, "mating_start_distance": non_negative,
                       "blind_time": non_negative, "blind_distance": non_negative,
                       "max_retries": non_negative, "precontact_yaw": non_negative,
                       "precontact_margin": in_range(0, 1, low_open=True),
                       "retry_distance": positive,
                       "reacquire_timeout": non_negative,
                       "min_speed": non_negative, "slowdown_distance": non_negative,
                       "contact_debounce": non_negative, "charging_current_threshold": non_negative,
                       "charging_voltage_threshold": non_negative,
                       "guidance": one_of(VARIANTS),
                       "search_angular_speed": in_range(
                           0, 0.15, low_open=True,
                           note="rad/s: detection degrades above 0.15 rad/s (SPEC 3)")})
        if isinstance(source.get("guidance"), (int, float)) and not isinstance(source.get("guidance"), bool):
            source = dict(source, guidance=str(source["guidance"]))  # YAML reads `guidance: 1` as int
        params = dataclass_from_params(DockingParams, source, prefix, checks, MOVED_PARAMETERS)
        fastest = max(params.cruise_speed, params.undock_speed, params.mating_speed)
        if not params.min_wheel_speed <= fastest:
            raise ConfigError(prefix + "min_wheel_speed", f"must be <= the fastest speed limit "
                              f"({fastest:g} m/s: cruise, undock, mating), got {params.min_wheel_speed:g}")
        if params.obstacle_window < params.obstacle_timeout:
            raise ConfigError(prefix + "obstacle_window", f"must be >= obstacle_timeout "
                              f"({params.obstacle_timeout:g} s), got {params.obstacle_window:g}")
        if robot is None:
            return params
        return replace(params, robot_connector_x=robot.connector_x, robot_turn_radius=robot.radius)

    def graceful_params(self) -> GracefulParams:
        return GracefulParams(self.graceful_k_phi, self.graceful_k_delta, self.graceful_beta,
                              self.graceful_lambda, self.graceful_final_distance,
                              self.graceful_handover_distance, self.cruise_speed,
                              self.min_speed, self.max_angular_speed, self.graceful_final_lookahead)

    def heading_params(self) -> HeadingControllerParams:
        min_turn_rate = 2.0 * self.min_wheel_speed / self.wheel_separation
        return HeadingControllerParams(self.cruise_speed, self.min_speed, self.slowdown_distance,
                                       self.heading_gain, self.max_angular_speed, self.turn_in_place_error,
                                       min_turn_rate)


class DockingInputs(NamedTuple):
    """What the state machine knows at one control period. Times in s on one clock.

    The caller (``session.DockingSession``) has already applied the freshness rules: a stale
    obstacle code arrives here as 3 (both zones), a stale endstop as None (unknown) and a stale
    battery as a NaN current.
    """

    now: float
    odom_pose: Optional[Pose2D]           # odom_T_base, None before the first odometry
    odom_stamp: float                     # time of odom_pose
    station_pose: Optional[Pose2D]        # station_T_base (filtered + odometry), None if never seen
    last_marker_seen: float               # time of the last detection of any station marker
    last_centre_marker_seen: float        # time of the last detection of the centre marker
    markers_visible: int                  # station markers in the latest camera frame
    obstacle: int                         # /obstacle_detected code 0..3 (3 when stale)
    endstop: Optional[bool]               # connector contact; None = unknown (stale or never read)
    endstop_closed_for: float = 0.0       # s the endstop has been closed without a break
    charging_current: float = math.nan    # A into the battery, NaN = unknown (stale or never read)
    battery_voltage: float = math.nan     # V, NaN = unknown
    obstacle_note: str = ""               # why the obstacle code is what it is, when not measured
    endstop_note: str = ""                # why the endstop is unknown, when it is
    battery_time: float = -math.inf       # arrival time of the battery reading (-inf: not given, use now)
    last_camera_frame: float = math.inf   # arrival time of the last camera frame, markers or not
                                          #   (inf: not given, frames count as arriving)
    prior_station_pose: Optional[Pose2D] = None  # station_T_base from before the goal (the last
                                          #   estimate or contact), for the no-turn-at-the-face rule only
    map_station_pose: Optional[Pose2D] = None  # station_T_base by the localisation and the stations
                                          #   file (None: unknown or stale), for the search only
    absent: float = 0.0                   # s since the previous step the caller was not running (a
                                          #   late step of a stalled process): odometry's silence
                                          #   does not count it, nothing could arrive meanwhile


class DockingOutput(NamedTuple):
    command: Twist2D
    state: DockingState
    result: Optional[DockingResult]       # set on the period the goal ends
    message: str
    waiting_for_obstacle: bool
    distance_to_mating_point: float       # m, NaN while unknown
    notice: str = ""                      # something the operator should know (an ignored contact)
    retries: int = 0                      # re-approaches in this goal so far


class DockingStateMachine:
    """One goal at a time: ``start`` it, call ``step`` each period until ``result`` is set.

    Contact counts only when it is plausible (``contact_plausible``): the endstop closed while a
    recent station estimate puts the robot's plates at the station's, or, with no recent estimate,
    closed without a break for ``contact_debounce``. A closure that is not plausible is ignored and
    reported in ``DockingOutput.notice``. After contact the robot stands still in MATING until the
    battery current shows charging (``require_charging``): only then is the dock a SUCCESS.
    """

    def __init__(self, params: DockingParams, station: Station):
        self.params = params
        self.state = DockingState.IDLE
        self.set_station(station)
        self.heading_params = params.heading_params()
        self.limiter = VelocityLimiter(max(params.cruise_speed, params.undock_speed, params.mating_speed),
                                       max(params.max_angular_speed, self.turn_rate(params.search_angular_speed)),
                                       params.max_linear_accel, params.max_angular_accel)
        self.result: Optional[DockingResult] = None
        self.message = ""
        self.ignored_contacts = 0          # endstop closures ignored as implausible, since start-up
        self.retries = 0                   # re-approaches in the current goal
        self.guidance_leg = ""             # the guidance's active leg (Aim.phase), "" before it steers
        self._pending_failure: Optional[DockingError] = None
        self._notice = ""

    def set_station(self, station: Station) -> None:
        """Dock to ``station`` from the next goal on (between goals only)."""
        if self.active:
            raise RuntimeError("the station can change only between goals")
        p = self.params
        self.station = station
        self.mating_pose = station.mating_pose(p.robot_connector_x)
        self.guidance = make_guidance(p.guidance, station.target_distance, p.target_tolerance,
                                      p.guidance_view_angle, p.graceful_params())

    # -- goal life cycle -------------------------------------------------------------------
    def start(self, command: int, now: float) -> None:
        """Begin a goal. Raises InvalidCommandError for an unknown ``docking_command``."""
        if command not in (DockingCommand.DOCK, DockingCommand.UNDOCK):
            raise InvalidCommandError(f"docking_command {command} is neither DOCK (0) nor UNDOCK (2)")
        self.result = None
        self.message = ""
        self._pending_failure = None
        self._undock_checked = False
        self.limiter.stop()
        self.guidance.reset()
        self.retries = 0
        self.guidance_leg = ""
        self._last_now = now
        self._command = int(command)
        self._goal_started = now
        self._odom_heard: Optional[float] = None  # odom_stamp of the newest odometry stepped with
        self._odom_silence = 0.0                    # s odometry has been silent, absences left out
        self._blocked_log: deque = deque()  # (time, s blocked) of the periods the goal waited
        self._blocked_total = 0.0
        self._room_backed = 0.0             # m backed away to make room for a turn, this goal
        self._enter(DockingState.SEARCHING_STATION if command == DockingCommand.DOCK
                    else DockingState.UNDOCKING)

    def cancel(self, result: DockingResult = DockingResult.PREEMPTED, message: str = "goal cancelled") -> DockingOutput:
        """End the goal at once with ``result``; the command is zero."""
        self._finish(result, message)
        return self._output(self.limiter.stop(), waiting=False, station_pose=None)

    @property
    def active(self) -> bool:
        return self.state != DockingState.IDLE

    @property
    def in_contact(self) -> bool:
        """Contact counted in this goal (its charge check runs or ended the goal)."""
        return getattr(self, "_contact_at", None) is not None

    def _enter(self, state: DockingState) -> None:
        self.state = state
        self._active_time = 0.0          # time spent moving in this state
        self._obstacle_since: Optional[float] = None
        self._turned = 0.0               # searching: |yaw| turned, rad
        # searching: _turned when the current step began; below 0: the search looks first
        self._step_from = -self.params.search_step
        self._pause_until: Optional[float] = None   # searching: standing still until then
        self._last_yaw: Optional[float] = None
        self._undock_start: Optional[Pose2D] = None
        self._contact_at: Optional[float] = None        # time contact counted (charge check runs)
        self._contact_kind = "docked"
        self._debouncing = False                         # endstop closed, not yet counted
        self._halt = False                               # this period's stop is immediate
        self._endstop_unknown_since: Optional[float] = None
        self._blind_seen = -math.inf                     # last_marker_seen the blind leg counts from
        self._blind_path = 0.0                           # m driven since then (odometry)
        self._blind_last_pose: Optional[Pose2D] = None
        self._reacquire_since: Optional[float] = None    # re-acquire turn started
        self._backing_off = False                        # DOCKING: backing off for a retry
        self._back_off_from: Optional[Pose2D] = None     # odom pose the back-off started at
        self._charging_since: Optional[float] = None     # battery time charging was first shown
        self._release_wait_since: Optional[float] = None  # undock driven, waiting for the endstop to open
        self._clearing_face: Optional[Pose2D] = None     # searching: odom pose the move off the face began
        self._face_given_up = False                      # searching: moved off the face as far as allowed
        self._face_away_sign = -1.0                      # searching: -1 back off the face, +1 forward
        self._face_estimate: Optional[Pose2D] = None     # searching: station_T_base the move is judged by
        self._turn_blocked_since: Optional[float] = None  # a turn in place blocked, no room to back away
        self._approach_blocked_since: Optional[float] = None  # the approach's dock zone blocked
        self._room_from: Optional[Pose2D] = None         # odom pose the current back-away began at
        self._in_view_since: Optional[float] = None      # searching: the map's station in view, unseen
        self._search_direction: Optional[float] = None   # searching: +1 left, -1 right, once chosen

    # Times the machine keeps, shifted with the clock when it steps back (``_rebase``).
    _TIMES = ("_last_now", "_goal_started", "_obstacle_since", "_pause_until",
              "_contact_at", "_endstop_unknown_since", "_reacquire_since", "_charging_since",
              "_release_wait_since", "_turn_blocked_since", "_approach_blocked_since", "_in_view_since")

    def _rebase(self, shift: float) -> None:
        """The caller's clock stepped by ``shift`` s (< 0: back): keep every duration the machine
        counts (its limits) as it was, instead of letting an old time stamp lie in the future."""
        for name in self._TIMES:
            value = getattr(self, name, None)
            if value is not None:
                setattr(self, name, value + shift)
        self._blocked_log = deque((t + shift, d) for t, d in self._blocked_log)

    def _lasting(self, since: str, now: float) -> float:
        """s a condition has held, timed by the attribute named ``since`` (one of ``_TIMES``):
        0 when it begins now (the attribute is set), else the time since it began. Its caller
        clears the attribute when the condition ends."""
        began = getattr(self, since)
        if began is None:
            setattr(self, since, now)
            return 0.0
        return now - began

    @staticmethod
    def _no_odometry_yet(inputs: DockingInputs) -> bool:
        """No odometry ever received (not one forgotten at a clock step: its time is known)."""
        return inputs.odom_pose is None and inputs.odom_stamp == -math.inf

    def _odometry_silent_for(self, inputs: DockingInputs, dt: float) -> float:
        """s odometry has been silent: the newest message's age when it is new, then every step's
        time except what the caller was absent (``inputs.absent``). On regular steps that is the
        age itself; a stalled process that wakes before its odometry thread does is not a loss.
        Without any odometry yet (none ever received), the silence counts from the goal's start."""
        stamp = self._goal_started if self._no_odometry_yet(inputs) else inputs.odom_stamp
        if stamp != self._odom_heard:
            self._odom_heard = stamp
            self._odom_silence = inputs.now - stamp
        else:
            self._odom_silence += max(0.0, dt - inputs.absent)
        return self._odom_silence

    def turn_rate(self, wanted: float) -> float:
        """rad/s of a turn in place at ``wanted`` rad/s that the weak motors can do: at least the
        rate that gives each wheel ``min_wheel_speed``."""
        p = self.params
        return max(abs(wanted), 2.0 * p.min_wheel_speed / p.wheel_separation) if p.min_wheel_speed > 0 else abs(wanted)

    def _finish(self, result: DockingResult, message: str) -> None:
        self.result = DockingResult(result)
        self.message = message or self.result.name
        self.state = DockingState.IDLE

    # -- contact ---------------------------------------------------------------------------
    def _plates(self, station_pose: Pose2D) -> Tuple[float, float]:
        """(x, y) m of the robot's contact plates in the station frame."""
        x = self.params.robot_connector_x
        return station_pose.x + x * math.cos(station_pose.yaw), station_pose.y + x * math.sin(station_pose.yaw)

    def contact_offset(self, station_pose: Pose2D) -> Tuple[float, float]:
        """(m, rad): distance of the robot's plates from the station's, and the heading error
        from facing the station, for the robot at ``station_pose`` (station_T_base)."""
        cx, cy = self._plates(station_pose)
        return (math.hypot(cx - self.station.connector_offset, cy),
                abs(wrap_angle(station_pose.yaw - math.pi)))

    def contact_plausible(self, inputs: DockingInputs) -> Tuple[bool, str]:
        """Does a closed endstop count as contact now? (answer, why not)."""
        p = self.params
        if inputs.endstop is not True:
            return False, "endstop open or unknown"
        recent = inputs.now - inputs.last_marker_seen <= max(p.markers_lost_timeout, p.contact_debounce)
        if inputs.station_pose is not None and recent:
            distance, heading = self.contact_offset(inputs.station_pose)
            if distance <= p.contact_tolerance and heading <= p.contact_heading_tolerance:
                return True, ""
            return False, (f"endstop closed {distance:.2f} m from the station's plates, heading "
                           f"{math.degrees(heading):.0f} deg off (tolerance {p.contact_tolerance:g} m, "
                           f"{math.degrees(p.contact_heading_tolerance):.0f} deg): ignored as a false contact")
        if inputs.endstop_closed_for >= p.contact_debounce:
            return True, ""
        return False, (f"endstop closed for {inputs.endstop_closed_for:.1f} s with no recent station "
                       f"estimate: counts as contact after {p.contact_debounce:g} s")

    def _check_contact(self, inputs: DockingInputs) -> bool:
        """True (and the charge check started) when the endstop counts as contact now."""
        self._debouncing = False
        if inputs.endstop is not True:
            return False
        plausible, why = self.contact_plausible(inputs)
        if plausible:
            kind = "already docked" if self.state == DockingState.SEARCHING_STATION else "docked"
            if self.state != DockingState.MATING:
                self._enter(DockingState.MATING)
            self._contact_kind = kind
            self._contact_at = inputs.now
            return True
        if "false contact" in why:
            self.ignored_contacts += 1
        else:
            self._debouncing = True
        self._notice = why
        return False

    # -- one control period --------------------------------------------------------------
    def step(self, inputs: DockingInputs) -> DockingOutput:
        """Advance by one control period and return the command for the robot."""
        if not self.active:
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        if inputs.now < self._last_now:
            self._rebase(inputs.now - self._last_now)
        dt = max(0.0, inputs.now - self._last_now)
        self._last_now = inputs.now
        self._notice = ""
        odometry_silence = self._odometry_silent_for(inputs, dt)
        try:
            if inputs.now - self._goal_started > self.params.goal_timeout:
                error = UndockTimeoutError if self._command == DockingCommand.UNDOCK else DockingTimeoutError
                raise error(f"goal deadline: not done {self.params.goal_timeout:g} s after the goal "
                            f"started (in {self.state.name})")
            if self._contact_at is not None or (
                    self.state in (DockingState.SEARCHING_STATION, DockingState.DOCKING_STATION,
                                   DockingState.MATING) and self._check_contact(inputs)):
                self._confirm_charge(inputs)  # in contact the robot stands still
                return self._output(self.limiter.stop(), False, inputs.station_pose)
            no_odometry_yet = self._no_odometry_yet(inputs)
            if no_odometry_yet and odometry_silence > self.params.odometry_wait:
                raise OdometryLostError(f"no odometry within {self.params.odometry_wait:g} s of the goal's "
                                        f"start (none received yet)")
            if not no_odometry_yet and odometry_silence > self.params.odometry_timeout:
                raise OdometryLostError(f"no odometry for more than {self.params.odometry_timeout} s")
            if inputs.odom_pose is None:
                # None yet, or forgotten at a clock step (odom_stamp: when): stand still, wait for one.
                self._notice = ("no odometry received yet: waiting for a first message" if no_odometry_yet else
                                "odometry forgotten at a clock step: waiting for a new message")
                return self._output(self.limiter.stop(), False, inputs.station_pose)
            if self.state == DockingState.UNDOCKING and not self._undock_checked:
                self._check_docked_for_undock(inputs)
            if self.state == DockingState.SEARCHING_STATION and not self._debouncing:
                self._clear_face_first(inputs)
            self._active_time += dt
            handler = {DockingState.SEARCHING_STATION: self._searching,
                       DockingState.DOCKING_STATION: self._docking,
                       DockingState.MATING: self._mating,
                       DockingState.UNDOCKING: self._undocking}[self.state]
            self._halt = False
            command = handler(inputs)
            if command is not None and not self._halt:
                before = self.limiter.last
                wanted = self._motion_zone(command)     # the motion asked for, even while ramping
                shaped = self._shape(command, dt)
                command = self._gate(inputs, shaped, wanted, dt)
                if command is None:           # blocked: wait, and the wait is no time moving
                    self._active_time -= dt
                    return self._output(self.limiter.stop(), True, inputs.station_pose)
                if command is not shaped:     # a move back to make room for the turn instead
                    self.limiter.last = before
                    command = self._shape(command, dt)
        except DockingError as error:
            if self.state == DockingState.MATING and isinstance(error, MatingTimeoutError):
                if self.retries < self.params.max_retries and inputs.station_pose is not None:
                    self._retry(f"{error}: backing off to try again")
                    return self._output(self.limiter.stop(), False, inputs.station_pose)
                # Back off: move_base cannot plan out of the tight spot in front of the station.
                self._pending_failure = error
                self._undock_checked = True
                self._enter(DockingState.UNDOCKING)
                return self._output(self.limiter.stop(), False, inputs.station_pose)
            message = str(error)
            if self._pending_failure is not None:
                message = f"{self._pending_failure}; then the back-off failed: {error}"
            self._finish(error.result, message)
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        if command is None or self._halt:  # the goal ended, or a stop that must not ramp
            return self._output(self.limiter.stop(), False, inputs.station_pose)
        return self._output(command, False, inputs.station_pose)

    def _confirm_charge(self, inputs: DockingInputs) -> None:
        """In contact, standing still: succeed once the battery current shows charging."""
        p = self.params
        if inputs.endstop is False:
            # The plates parted (a bounce, or the robot slid back): push on within the mating limit.
            self._contact_at = None
            self._notice = "contact lost while waiting for the charging current: mating again"
            return
        if not p.require_charging:
            self._finish(DockingResult.SUCCESS, f"{self._contact_kind}: endstop closed (charging not checked)")
            return
        current, voltage = inputs.charging_current, inputs.battery_voltage
        by_current = current >= p.charging_current_threshold  # False for NaN (no fresh battery reading)
        # A charger's voltage counts only while the battery is not discharging.
        by_voltage = (p.charging_voltage_threshold > 0 and voltage >= p.charging_voltage_threshold
                      and current >= -p.discharge_tolerance)
        reading_time = inputs.battery_time if math.isfinite(inputs.battery_time) else inputs.now
        if by_current or by_voltage:
            if self._charging_since is None:
                self._charging_since = reading_time
            if reading_time - self._charging_since >= p.charge_confirm_time:
                if by_current:
                    self._finish(DockingResult.SUCCESS, f"{self._contact_kind} and charging: {current:.2f} A")
                else:
                    self._finish(DockingResult.SUCCESS, f"{self._contact_kind} and charging: charger voltage "
                                 f"{voltage:.2f} V at {current:.2f} A (battery nearly full)")
                return
        else:
            self._charging_since = None   # a reading without charge: the hold starts again
        if inputs.now - self._contact_at > p.charge_timeout:
            if math.isnan(current):
                reading = "no battery reading"
            elif voltage >= p.charging_voltage_threshold > 0 and current < -p.discharge_tolerance:
                reading = (f"{voltage:.2f} V but discharging at {current:.2f} A: not a charger's voltage")
            else:
                reading = f"{current:.2f} A, {voltage:.2f} V"
            raise NotChargingError(f"contact, but no charging current above {p.charging_current_threshold:g} A "
                                   f"nor charger voltage above {p.charging_voltage_threshold:g} V "
                                   f"held for {p.charge_confirm_time:g} s within {p.charge_timeout:g} s "
                                   f"({reading}); the robot stays in the station")

    def _check_docked_for_undock(self, inputs: DockingInputs) -> None:
        """UNDOCK only from the station: contact, or the plates near the station's by the estimate."""
        p = self.params
        self._undock_checked = True
        if p.undock_when_not_docked or inputs.endstop is True:
            return
        if inputs.station_pose is not None:
            distance, heading = self.contact_offset(inputs.station_pose)
            if distance <= p.undock_docked_distance and heading <= p.contact_heading_tolerance:
                return
            where = f"the plates are {distance:.2f} m from the station's"
        else:
            where = "no station estimate"
        endstop = "unknown" if inputs.endstop is None else "open"
        raise NotDockedError(f"not docked (endstop {endstop}, {where}): undock refused; set "
                             f"undock_when_not_docked to drive back anyway")

    def _shape(self, command: Twist2D, dt: float) -> Twist2D:
        """``command`` within the speed and acceleration limits, no wheel below its floor."""
        p = self.params
        return floor_wheel_speeds(self.limiter.limit(command, dt), p.min_wheel_speed, p.wheel_separation,
                                  self.limiter.max_linear_speed, self.limiter.max_angular_speed)

    def _motion_zone(self, command: Twist2D) -> int:
        """The lidar zone of the motion ``command`` asks for (0: none, standing still)."""
        if command.linear > 1e-9:
            return DOCK_ZONE
        if command.linear < -1e-9:
            return UNDOCK_ZONE
        if command.angular != 0.0:
            return TURN_ZONE if self.params.lidar_turn_zone else DOCK_ZONE
        return 0

    def _gate(self, inputs: DockingInputs, command: Twist2D, wanted: int, dt: float) -> Optional[Twist2D]:
        """``command`` if the lidar zone of its motion is clear; a straight move back instead of a
        turn in place too near something (``_make_room``); None while the robot must wait.
        APPROACH_BLOCKED once the approach or a turn with no room is blocked past its short limit,
        OBSTACLE_TIMEOUT once the goal has waited ``obstacle_timeout`` in all within the last
        ``obstacle_window`` (a flickering obstacle does not restart the count)."""
        p = self.params
        zones = wanted | self._motion_zone(command)   # a ramp still carries the previous motion
        log = self._blocked_log
        while log and log[0][0] < inputs.now - p.obstacle_window:
            self._blocked_total -= log.popleft()[1]
        blocked = inputs.obstacle & zones
        if not blocked:
            self._obstacle_since = self._turn_blocked_since = self._approach_blocked_since = None
            if zones != UNDOCK_ZONE:
                self._room_from = None
            return command
        note = f" ({inputs.obstacle_note})" if inputs.obstacle_note else ""
        zone = DOCK_ZONE if blocked & DOCK_ZONE else (UNDOCK_ZONE if blocked & UNDOCK_ZONE else TURN_ZONE)
        # An unknown lidar (silent, blind, stale: fail safe) is not a body in the way: no short
        # limit, no back-away; the goal waits obstacle_timeout.
        unknown = bool(inputs.obstacle & UNKNOWN) or bool(inputs.obstacle_note)
        if unknown:
            pass
        elif zone == TURN_ZONE:
            room = self._make_room(inputs)
            if room is not None:
                return room
            if self._lasting("_turn_blocked_since", inputs.now) > p.turn_blocked_timeout:
                raise ApproachBlockedError(
                    f"no room to turn in place: something within {p.robot_turn_radius:.2f} m of base_link "
                    f"(the turning circle) for {p.turn_blocked_timeout:g} s, and no way back "
                    f"({self._room_backed:.2f} m of {p.turn_backoff_distance:g} m backed away){note}")
        elif self.state == DockingState.DOCKING_STATION and p.approach_blocked_timeout > 0.0:
            if self._lasting("_approach_blocked_since", inputs.now) > p.approach_blocked_timeout:
                way = "backing off for a retry: a body in the undock zone" if zone == UNDOCK_ZONE \
                    else "a body in the dock zone"
                raise ApproachBlockedError(f"approach blocked ({way}) for {p.approach_blocked_timeout:g} s{note}")
        if self._obstacle_since is None:
            self._obstacle_since = inputs.now
        else:
            log.append((inputs.now, dt))
            self._blocked_total += dt
        if self._blocked_total > p.obstacle_timeout + 1e-9:
            name = {DOCK_ZONE: "dock zone", UNDOCK_ZONE: "undock zone", TURN_ZONE: "turning circle"}[zone]
            raise ObstacleTimeoutError(f"obstacle in the {name} for more than {p.obstacle_timeout:g} s "
                                       f"within {p.obstacle_window:g} s{note}")
        return None

    def _make_room(self, inputs: DockingInputs) -> Optional[Twist2D]:
        """Straight back (undock zone clear) to make room for a blocked turn in place, up to
        ``turn_backoff_distance`` per goal; None when that cannot be."""
        p = self.params
        odom = inputs.odom_pose
        if self._room_from is not None:
            self._room_backed += self._room_from.distance_to(odom.x, odom.y)
        self._room_from = odom
        if inputs.obstacle & UNDOCK_ZONE or self._room_backed >= p.turn_backoff_distance:
            self._room_from = None
            return None
        self._notice = (f"too near something to turn in place: backing away "
                        f"({self._room_backed:.2f} of {p.turn_backoff_distance:g} m)")
        return Twist2D(-max(p.undock_speed, p.min_wheel_speed), 0.0)

    def _searching(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if self._debouncing:
            self._halt = True  # a closure that may still count as contact: never turn in the station
            return STOP
        if inputs.now - inputs.last_centre_marker_seen <= p.centre_marker_max_age:
            self._enter(DockingState.DOCKING_STATION)
            return STOP
        if self._clearing_face is not None:
            gap = self.face_gap(self._face_estimate)
            self._notice = (f"{-min(gap, 0.0) + p.face_clearance:.2f} m too near the station's face to "
                            f"turn: moving straight {'back' if self._face_away_sign < 0 else 'forward'} first")
            return Twist2D(self._face_away_sign * p.undock_speed, 0.0)
        self._count_turn(inputs.odom_pose)
        if self._turned >= p.search_turns * TWO_PI:
            raise StationNotFoundError(f"centre marker not seen in {p.search_turns:g} turns")
        if self._active_time > p.search_timeout:
            raise StationNotFoundError(f"centre marker not seen in {p.search_timeout:g} s of searching")
        if not inputs.now - inputs.last_camera_frame <= p.camera_frame_max_age:
            self._notice = "searching: no camera frame for more than " \
                           f"{p.camera_frame_max_age:g} s: standing still until the camera delivers"
            self._in_view_since = None     # no frames: nothing is learnt about the view
            return STOP
        if self._map_view(inputs):
            return STOP                # the map says it is in view: stand and look
        if self._looking(inputs.now):
            return STOP
        return Twist2D(0.0, self._search_sense(inputs) * self.turn_rate(p.search_angular_speed))

    def map_view(self, station_pose: Pose2D) -> Tuple[bool, float, float]:
        """(in view, bearing rad off the robot's heading, distance m) of the station's centre for
        the robot at ``station_pose`` (station_T_base, from the map)."""
        p = self.params
        distance = math.hypot(station_pose.x, station_pose.y)
        bearing = wrap_angle(station_pose.bearing_to(0.0, 0.0) - station_pose.yaw)
        off_normal = abs(math.atan2(station_pose.y, station_pose.x))
        return (abs(bearing) <= p.map_view_angle and distance <= p.map_view_distance
                and station_pose.x > 0.0 and off_normal <= p.map_face_angle), bearing, distance

    def _map_view(self, inputs: DockingInputs) -> bool:
        """True while the map puts the station in view and the robot stands looking for it;
        STATION_OCCLUDED after ``occluded_timeout`` of camera frames without a marker of it."""
        p = self.params
        mapped = inputs.map_station_pose
        seen_lately = inputs.now - inputs.last_marker_seen <= p.centre_marker_max_age
        if mapped is None or seen_lately:
            self._in_view_since = None
            return False
        in_view, bearing, distance = self.map_view(mapped)
        if not in_view:
            self._in_view_since = None
            return False
        if self._lasting("_in_view_since", inputs.now) > p.occluded_timeout:
            raise StationOccludedError(
                f"the map puts station '{self.station.name}' in view ({distance:.1f} m ahead, "
                f"{math.degrees(bearing):+.0f} deg off the camera axis), but no marker of it was seen in "
                f"{p.occluded_timeout:g} s of camera frames: a body between, or the station is not "
                f"where the stations file says")
        self._notice = f"searching: the map puts the station {distance:.1f} m ahead: looking"
        return True

    def _search_sense(self, inputs: DockingInputs) -> float:
        """+1 (left) or -1, chosen at the search's first turn: toward the map's station by the
        shorter way, else left."""
        if self._search_direction is None:
            mapped = inputs.map_station_pose
            bearing = wrap_angle(mapped.bearing_to(0.0, 0.0) - mapped.yaw) if mapped is not None else 0.0
            self._search_direction = -1.0 if bearing < 0.0 else 1.0
        return self._search_direction

    def _count_turn(self, odom: Pose2D) -> None:
        """Add the yaw turned since the last period to ``_turned``."""
        if self._last_yaw is not None:
            self._turned += abs(wrap_angle(odom.yaw - self._last_yaw))
        self._last_yaw = odom.yaw

    def _looking(self, now: float) -> bool:
        """Stop and look: True while the turn pauses, ``search_pause`` after every
        ``search_step`` turned (never with search_pause 0: a steady turn)."""
        p = self.params
        if p.search_pause <= 0.0:
            return False
        if self._pause_until is None and self._turned - self._step_from >= p.search_step:
            self._pause_until = now + p.search_pause
        if self._pause_until is not None:
            if now < self._pause_until:
                return True
            self._pause_until, self._step_from = None, self._turned
        return False

    def _blind(self, inputs: DockingInputs) -> Optional[Twist2D]:
        """None while the approach may go on: markers seen within ``markers_lost_timeout``, or a
        blind leg on the odometry-carried estimate within ``blind_time`` and ``blind_distance``.
        Beyond, the re-acquire turn toward where the station should be (``reacquire_timeout``),
        then MarkersLostError."""
        p = self.params
        if inputs.station_pose is None:
            raise MarkersLostError("no station estimate: the station was never seen")
        pose = inputs.odom_pose
        if inputs.last_marker_seen != self._blind_seen:     # a new detection: no longer blind
            self._blind_seen = inputs.last_marker_seen
            self._blind_path = 0.0
            self._reacquire_since = None
        elif self._blind_last_pose is not None:
            self._blind_path += math.hypot(pose.x - self._blind_last_pose.x, pose.y - self._blind_last_pose.y)
        self._blind_last_pose = pose
        blind_for = inputs.now - inputs.last_marker_seen
        if blind_for <= p.markers_lost_timeout or (blind_for <= p.blind_time
                                                   and self._blind_path <= p.blind_distance):
            return None
        lost = f"no station marker seen for more than {p.markers_lost_timeout} s"
        if p.blind_time > 0.0:
            lost += (f" ({blind_for:.1f} s and {self._blind_path:.2f} m blind; limits {p.blind_time:g} s, "
                     f"{p.blind_distance:g} m)")
        if p.reacquire_timeout <= 0.0:
            raise MarkersLostError(lost)
        if self._lasting("_reacquire_since", inputs.now) > p.reacquire_timeout:
            raise MarkersLostError(f"{lost}, and a {p.reacquire_timeout:g} s re-acquire turn toward the "
                                   f"estimated station found nothing")
        # Turn in place toward the station's centre, as estimated, at the searching rate (in
        # bursts the weak motors can do, stopping to look as the search does).
        robot = inputs.station_pose
        error = wrap_angle(robot.bearing_to(0.0, 0.0) - robot.yaw)
        self._notice = f"markers lost: turning {math.degrees(error):.0f} deg toward the estimated station"
        self._count_turn(pose)
        if abs(error) < REACQUIRE_FACING or self._looking(inputs.now):
            return STOP
        rate = max(-p.search_angular_speed, min(p.search_angular_speed, p.heading_gain * error))
        return Twist2D(0.0, math.copysign(self.turn_rate(rate), error))

    def _docking(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if self._backing_off and inputs.station_pose is not None:
            # Straight back on the estimate (odometry carries it: the markers may be too near to
            # be seen just off the face).
            return self._back_off(inputs.station_pose, inputs.odom_pose)
        turn = self._blind(inputs)
        if turn is not None:
            return turn
        if self._active_time > p.docking_timeout:
            raise DockingTimeoutError(f"mating point not reached in {p.docking_timeout:g} s")
        robot = inputs.station_pose
        plates_y = self._plates(robot)[1]
        # At the face's depth: the mating start, unless beside the face altogether or turned away
        # from it (a start beside the station): then the guidance curves out and back first.
        half_face = self.station.face_width / 2.0
        if (distance_to_mating(robot, self.mating_pose) <= p.mating_start_distance
                and abs(plates_y) <= half_face and abs(robot.y) <= half_face
                and abs(wrap_angle(robot.yaw - math.pi)) <= math.pi / 2.0):
            heading_off = wrap_angle(robot.yaw - math.pi)
            # At the face's depth, but beside it, or turned so far that the plates cannot meet.
            if abs(plates_y) > p.contact_tolerance:
                beside = f"plates {plates_y:+.2f} m beside the station's"
            elif abs(heading_off) > p.contact_heading_tolerance:
                beside = f"heading {math.degrees(heading_off):+.0f} deg off facing the station"
            else:
                beside = ""
            misaligned = beside or self.misalignment(robot)
            if misaligned and self.retries < p.max_retries:
                self._retry(f"{misaligned} at the mating start: backing off to try again")
                return STOP
            if not beside:
                self._enter(DockingState.MATING)
                return self._mating(inputs)
            # Beside the face with no retry left: never mate here; the guidance goes on.
        aim = self.guidance.aim(robot, self.mating_pose)
        self.guidance_leg = aim.phase
        return heading_control(aim.heading_error, aim.distance - p.mating_start_distance, self.heading_params,
                               speed=aim.speed, curvature=aim.curvature)

    def misalignment(self, station_pose: Pose2D) -> str:
        """Why the plates would meet out of the station's contact tolerances (times
        ``precontact_margin``), predicted from ``station_pose`` (station_T_base) driving straight
        on to the face; "" when they would meet within them."""
        p, s = self.params, self.station
        heading_error = wrap_angle(station_pose.yaw - math.pi)
        plates_x, plates_y = self._plates(station_pose)
        # Straight on along the heading until the plates reach the face (station x = offset).
        to_go = max(0.0, plates_x - s.connector_offset)
        lateral = plates_y - to_go * math.tan(heading_error) if abs(heading_error) < 1.2 else math.inf
        if abs(lateral) > p.precontact_margin * s.contact_lateral_tolerance:
            return f"plates predicted {lateral * 1e3:.0f} mm off the station's at contact"
        if abs(heading_error) > (p.precontact_yaw or p.precontact_margin * s.contact_yaw_tolerance):
            return f"heading {math.degrees(heading_error):.1f} deg off facing the station"
        return ""

    def _retry(self, why: str) -> None:
        """Back off to ``retry_distance`` from the mating point and approach again."""
        self.retries += 1
        self._enter(DockingState.DOCKING_STATION)
        self._backing_off = True
        self.guidance.reset()
        self._notice = f"retry {self.retries} of {self.params.max_retries}: {why}"

    def _back_off(self, robot: Pose2D, odom: Pose2D) -> Twist2D:
        """Straight back (holding the heading) until ``retry_distance`` from the mating point, or
        BACK_OFF_LIMIT times that driven (backing off at an angle), within ``undock_timeout``."""
        p = self.params
        if self._active_time > p.undock_timeout:
            raise UndockTimeoutError(f"retry {self.retries}: the back-off to {p.retry_distance:g} m from "
                                     f"the mating point took more than {p.undock_timeout:g} s")
        if self._back_off_from is None:
            self._back_off_from = odom
        if (distance_to_mating(robot, self.mating_pose) >= p.retry_distance
                or self._back_off_from.distance_to(odom.x, odom.y) >= BACK_OFF_LIMIT * p.retry_distance):
            self._backing_off = False
            return STOP
        self._notice = f"retry {self.retries} of {p.max_retries}: backing off"
        return Twist2D(-p.undock_speed, 0.0)

    def _mating(self, inputs: DockingInputs) -> Optional[Twist2D]:
        p = self.params
        if inputs.endstop is None:
            # Contact could not be seen: pushing on blind would end against the station.
            reason = inputs.endstop_note or "no fresh dock_endstop; is dock_connector running?"
            if self._lasting("_endstop_unknown_since", inputs.now) > p.endstop_wait_timeout:
                raise ConnectorUnavailableError(f"endstop reading unknown for more than {p.endstop_wait_timeout:g} s "
                                                f"while mating, contact cannot be seen: {reason}")
            self._notice = f"endstop reading unknown, mating paused: {reason}"
            self._halt = True  # at once, not ramped: pushing on blind would end against the station
            return STOP
        self._endstop_unknown_since = None
        if self._active_time > p.mating_timeout:
            raise MatingTimeoutError(f"no endstop contact within {p.mating_timeout:g} s of mating")
        robot = inputs.station_pose
        if robot is None:  # contact was counted on the endstop alone, then the plates parted
            raise MarkersLostError("mating without a station estimate: contact lost and no marker seen")
        aim = self.guidance.aim(robot, self.mating_pose)
        self.guidance_leg = aim.phase
        # Keep the heading but never turn in place here: the plates are centimetres from the face.
        command = heading_control(aim.heading_error, math.inf, self.heading_params, speed=p.mating_speed,
                                  curvature=aim.curvature)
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
                return None
            still = self._still_docked(inputs)
            if not still:
                self._finish(DockingResult.SUCCESS, f"undocked: {p.undock_distance:g} m from the station")
                return None
            # Driven by odometry, but not away: wait a moment for the endstop to open, never drive on.
            if self._lasting("_release_wait_since", inputs.now) > p.endstop_wait_timeout:
                raise StillDockedError(f"drove back {p.undock_distance:g} m by odometry, but {still}: "
                                       f"the robot may still be in the station (wheels slipping, "
                                       f"odometry restarted?)")
            self._notice = f"undock distance driven, but {still}: waiting"
            self._halt = True
            return STOP
        if self._active_time > p.undock_timeout:
            raise UndockTimeoutError(f"undock distance {p.undock_distance:g} m not covered in "
                                     f"{p.undock_timeout:g} s")
        # Straight back: hold the heading the robot had in the station; slow down for the last
        # centimetres so the motor lag does not carry the robot far past the distance.
        heading_error = wrap_angle(start.yaw - pose.yaw)
        limit = min(p.max_angular_speed, p.undock_max_angular_speed)
        angular = max(-limit, min(limit, p.heading_gain * heading_error))
        remaining = p.undock_distance - start.distance_to(pose.x, pose.y)
        speed = max(min(p.min_speed, p.undock_speed), p.undock_speed * min(1.0, remaining / UNDOCK_SLOWDOWN))
        return Twist2D(-speed, angular)

    def _still_docked(self, inputs: DockingInputs) -> str:
        """Why the robot is still at the station after driving the undock distance ("" if not):
        the endstop closed, or a recent detection putting the plates near the station's."""
        p = self.params
        if inputs.endstop is True:
            return "the endstop is still closed"
        recent = inputs.now - inputs.last_marker_seen <= p.markers_lost_timeout
        if recent and inputs.station_pose is not None:
            distance, _ = self.contact_offset(inputs.station_pose)
            if distance < p.undock_distance - p.undock_estimate_tolerance:
                return f"the markers put the plates only {distance:.2f} m from the station's"
        return ""

    # -- no turn in place at the face -------------------------------------------------------
    def face_gap(self, station_pose: Pose2D) -> float:
        """m between the robot's turning circle and the station's body (negative: a turn in place
        would sweep into it), for the robot at ``station_pose`` (station_T_base)."""
        x_min, x_max, y_min, y_max = self.station.body()
        dx = max(x_min - station_pose.x, station_pose.x - x_max, 0.0)
        dy = max(y_min - station_pose.y, station_pose.y - y_max, 0.0)
        return math.hypot(dx, dy) - self.params.robot_turn_radius

    def _clear_face_first(self, inputs: DockingInputs) -> None:
        """Searching: decide whether the robot must first move straight off the station's face
        (sets ``_clearing_face`` and the direction, ``_face_away_sign``), before any turn."""
        p = self.params
        robot = inputs.station_pose if inputs.station_pose is not None else inputs.prior_station_pose
        if robot is None or self._face_given_up or self.face_gap(robot) >= p.face_clearance:
            self._clearing_face = None
            return
        # Straight along the robot's axis, in the direction that leaves the face: back when it
        # faces the station (docked), forward when its back is to it.
        facing = math.cos(wrap_angle(robot.yaw - math.pi))
        if abs(facing) < 0.3:
            self._clearing_face = None   # parallel to the face: straight motion does not leave it
            return
        if self._clearing_face is None:
            self._clearing_face = inputs.odom_pose
            self._face_away_sign = -1.0 if facing > 0 else 1.0
        limit = BACK_OFF_LIMIT * (p.robot_turn_radius + p.face_clearance)
        if self._clearing_face.distance_to(inputs.odom_pose.x, inputs.odom_pose.y) >= limit:
            self._clearing_face = None   # moved as far as it may (the estimate was off): search
            self._face_given_up = True
            return
        self._face_estimate = robot

    def _output(self, command: Twist2D, waiting: bool, station_pose: Optional[Pose2D]) -> DockingOutput:
        distance = (distance_to_mating(station_pose, self.mating_pose) if station_pose is not None
                    else math.nan)
        return DockingOutput(command, self.state, self.result, self.message, waiting, distance, self._notice,
                             self.retries)
