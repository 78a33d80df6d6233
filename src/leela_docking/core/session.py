"""Everything leela_docking_core does between ROS messages, as one pure object.

``DockingSession`` owns the station tracker, the odometry history, the latest endstop, obstacle
code and battery reading with the times they arrived, the mux hand-over watch and the docking
state machine. The node only feeds it (``on_*`` with the ROS clock's time) and reads it
(``step``, ``health``); a verifier or a unit test drives the very same object with its own
clock. Freshness is decided here, once:

- ``obstacle_detected`` older than ``obstacle_max_age`` (or never received) counts as an
  obstacle in every zone, unknown (code 15);
- ``dock_endstop`` older than ``endstop_max_age`` (``endstop_max_age_mating`` while mating) is
  unknown: never "already docked", never "docked"; so is the endstop while the connector's
  battery_state says ``present`` False (dock_connector has no fresh frame: its endstop False is a
  "don't know", not an open contact);
- a battery reading older than ``battery_max_age`` gives no charging current;
- a marker detection is dropped, counted by reason, when its id is unknown, its pose is not
  finite, it lies behind the camera, beyond the detection range of the station's marker size, its
  face is not upright, or its stamp lies outside the odometry history;
- time that steps back (the wall clock set back by NTP, a simulation's /clock restarting) makes
  every input stale until it arrives again: an old arrival time would otherwise lie in the future
  and count as fresh for the length of the step (``clock_steps`` counts them);
- a step that comes more than ``LATE_STEP_PERIODS`` control periods after the previous one finds
  the process was stalled (``late_steps`` counts them): odometry's silence does not count the
  excess, since its messages could not have been read meanwhile. Every other input's age does
  count it (a stale one only stops the robot for a period; a lost odometry ends the goal).

Before each goal the session remembers where the station was (its last estimate, or the pose of
the last contact, carried by odometry): the state machine uses it only to never turn in place at
the station's face (``DockingInputs.prior_station_pose``), not to steer.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from .config import dataclass_from_params, in_range, positive, reject_unknown
from .docking import DockingInputs, DockingOutput, DockingParams, DockingStateMachine
from .errors import ConfigError, DockingResult, DockingState, InvalidCommandError
from .geometry import Pose2D, Transform3D, wrap_angle
from .perception import (PoseHistory, StationTracker, TrackerParams, estimate_station_in_base,
                         observation_from_camera)
from .robot_model import RobotGeometry
from .obstacle_code import UNKNOWN_CODE
from .station import Station, StationDatabase

LATE_STEP_PERIODS = 3.0   # a gap between two steps beyond this many control periods: a stalled process


@dataclass
class CoreNodeParams:
    """leela_docking_core's ROS-side parameters (topics, services, rates). Their defaults, units and
    meanings are written to config/docking.yaml from here (leela_docking.params.config_files)."""

    stations_file: str = ""               # set by the launch file; default: config/stations.yaml here
    station: str = "room301"              # which station of config/stations.yaml to dock to
    base_frame: str = "base_link"
    map_frame: str = "map"                # amcl's frame: map -> base_link tells the search where the
                                          #   station should be (STATION_OCCLUDED); "" = not used
    use_mux: bool = True                  # take the mux_cmdvel input while driving, hand it back after
    mux_service: str = "mux_cmdvel/select"
    mux_timeout: float = 5.0              # s to wait for the mux service at a goal's start -> MUX_UNAVAILABLE;
                                          #   also the longest wait for any call of it (wall clock)
    mux_fallback_input: str = "cmd_vel_nav"  # handed back if the mux's previous input was already ours
    camera_tf_timeout: float = 1.0        # s to wait for the camera mount transform (base_link <- camera)
    clock_stall_timeout: float = 1.0      # s of wall time without ROS time advancing mid-goal -> zero and
                                          #   TIME_STOPPED (use_sim_time true with no /clock, a hung simulator)
    diagnostic_period: float = 1.0        # s between diagnostics (state, input ages, drops, mux owner)
    session_log: str = ""                 # file for every docking-session input and output, as JSON lines,
                                          #   to replay them into the pure core (leela_docking.core.session_log);
                                          #   "" = off
    # The station manager's lease (nodes/station_manager): from a DOCK goal for a station until the
    # UNDOCK that leaves it, the core renews the robot's reservation (docs/several_robots.md).
    robot_name: str = ""                  # the robot's name at the station manager; "" = its tf_prefix,
                                          #   else "leela"
    station_manager: str = "/station_manager"  # the manager's namespace; "" = keep no reservation
    lease_renew_period: float = 2.0       # s between renewals (well inside the manager's lease_timeout)


@dataclass
class SessionParams:
    """Input freshness, plausibility and the station filter. Units: s, m. Their defaults, units and
    meanings are written to config/docking.yaml from here (leela_docking.params.config_files)."""

    control_rate: float = 10.0            # Hz, state machine and command rate (thesis 7.3.4: 10 Hz)
    tracker_smoothing: float = 0.4        # weight of a new detection in the filtered station pose (0..1]
    tracker_reset_distance: float = 0.25  # m, a detection this far off restarts the station estimate
    tracker_reset_angle: float = 0.35     # rad, likewise for its heading
    # Contradicting detections (a reflection, a second sheet with the same ids): once this many
    # agreed, one farther from the estimate than the gate is dropped (dropped: contradicts_estimate)
    # unless such detections go on, none agreeing, for tracker_contradiction_persist.
    tracker_confident_after: int = 5      # detections
    tracker_gate_distance: float = 0.08   # m at the camera ...
    tracker_gate_distance_per_m2: float = 0.02  # m per m^2 of range: ... plus this x range^2
    tracker_gate_angle: float = 0.17      # rad (10 deg), for fits of two or more markers
    tracker_contradiction_persist: float = 3.0  # s: then the station moved, and is re-estimated
    tracker_single_marker_yaw_weight: float = 0.1  # 1, x tracker_smoothing for the heading of a
                                          #   detection of one marker: its face normal alone, a few
                                          #   deg of noise, where two markers' centres fit it to
                                          #   tenths (near the face the camera sees one)
    estimate_max_age: float = 30.0        # s without a detection after which the station estimate
                                          #   is dropped

    # Inputs are fresh or unsafe (ages on the ROS clock, from the message's arrival).
    odometry_history: float = 3.0         # s of odometry kept to place camera frames in time
    marker_stamp_tolerance: float = 0.5   # s a detection's stamp may lie outside the odometry history
                                          #   (else dropped)
    marker_range_per_size: float = 80.0   # detections farther than this x marker side are dropped
                                          #   (50 mm: 4.0 m; Alvar in thesis Table 6.3: 2.5 m)
    obstacle_max_age: float = 0.5         # s, older obstacle_detected -> every zone, unknown (15)
                                          #   (5 scans at 10 Hz)
    endstop_max_age: float = 3.0          # s, older dock_endstop -> unknown
                                          #   (3 slow polls of dock_connector at 1 Hz)
    endstop_max_age_mating: float = 0.5   # s, the same while MATING (10 fast polls at 20 Hz)
    battery_max_age: float = 3.0          # s, older battery_state -> no charging current known
    mux_lost_timeout: float = 0.5         # s the mux may be unreachable while the core drives
                                          #   (holds it) -> MUX_UNAVAILABLE
    rate_window: float = 5.0              # s over which diagnostics count detections per second
    # The station as the markers place it in the map (through the localisation) against its pose
    # in the stations file: further off than this, the core says so (diagnostics, the result's
    # message, docking_station_observed), and lidarSafety's mask follows the markers.
    station_moved_distance: float = 0.10  # m; the localisation's error counts in (amcl: a few cm and
                                          #   1-2 deg, i.e. 2-4 cm more at 1 m), so a smaller limit
                                          #   would cry wolf on every other dock
    station_moved_angle: float = 0.087    # rad (5 deg)
    station_observed_max_age: float = 1.0  # s, the markers' view of the station is used for this long
                                          #   after a detection of two or more of them
    localisation_max_age: float = 0.5     # s, an older map -> base_link (amcl through odometry) is not
                                          #   used: the map's view of the station (where the search
                                          #   looks, STATION_OCCLUDED) is then unknown


def read_core_params(source, prefix: str = "", robot: Optional[RobotGeometry] = None
                     ) -> "Tuple[CoreNodeParams, SessionParams, DockingParams]":
    """Read leela_docking_core's one parameter namespace: node, session and state machine keys;
    the robot's sizes (the connector offset) come from ``robot`` (default: the package's URDF)."""
    node_keys = set(CoreNodeParams.__dataclass_fields__)
    session_keys = set(SessionParams.__dataclass_fields__)
    reject_unknown(source, node_keys | session_keys | set(DockingParams.__dataclass_fields__), prefix)
    node = dataclass_from_params(CoreNodeParams, {k: v for k, v in source.items() if k in node_keys}, prefix,
                                 {"mux_timeout": positive,
                                  "clock_stall_timeout": positive,
                                  "camera_tf_timeout": positive, "diagnostic_period": positive,
                                  "lease_renew_period": positive})
    session = dataclass_from_params(
        SessionParams, {k: v for k, v in source.items() if k in session_keys}, prefix,
        dict({name: positive for name in SessionParams.__dataclass_fields__},
             tracker_smoothing=in_range(0, 1, low_open=True),
             tracker_single_marker_yaw_weight=in_range(0, 1),
             tracker_gate_distance_per_m2=in_range(0)))
    machine = DockingParams.from_params(
        {k: v for k, v in source.items() if k not in node_keys | session_keys}, prefix, robot)
    return node, session, machine


class MarkerSighting(NamedTuple):
    """One marker of a camera frame: its id, base_link <- camera and camera <- marker."""

    marker_id: int
    base_T_camera: Transform3D
    camera_T_marker: Transform3D


class SessionHealth(NamedTuple):
    """What diagnostics report. Ages in s (inf = never received)."""

    level: int                            # 0 OK, 1 WARN, 2 ERROR (diagnostic_msgs/DiagnosticStatus)
    message: str
    state: DockingState
    ages: Dict[str, float]                # input -> age
    detections_per_second: float          # camera frames with a station marker, over rate_window
    dropped: Dict[str, int]               # reason -> count since start-up
    ignored_contacts: int
    mux_selected: str                     # the mux's input as last announced ("" = unknown)
    mux_held: bool
    station_offset: Optional["StationOffset"] = None   # this goal's view of the station, if any


class StationOffset(NamedTuple):
    """Where the markers put the station in the map against its stations file pose."""

    station: str
    observed: Pose2D                      # map_T_station as the markers and the localisation put it
    distance: float                       # m from the file's pose
    angle: float                          # rad, signed, from the file's heading
    moved: bool                           # beyond station_moved_distance or station_moved_angle

    def describe(self) -> str:
        o = self.observed
        return (f"station {self.station} seen {self.distance:.3f} m / {math.degrees(self.angle):+.1f} deg "
                f"from its stations file pose (at x {o.x:.3f} y {o.y:.3f} m, yaw {o.yaw:.3f} rad in the map)")


class _Reading:
    """The latest value of one input and when it arrived (the session's clock)."""

    def __init__(self, value=None):
        self.value = value
        self.time = -math.inf

    def set(self, now: float, value) -> None:
        self.value, self.time = value, now

    def age(self, now: float) -> float:
        return now - self.time

    def fresh(self, now: float, max_age: float) -> bool:
        return self.age(now) <= max_age

    def forget(self) -> None:
        """Stale from now on, until the next ``set``."""
        self.time = -math.inf


class DockingSession:
    """One robot's docking: inputs in (with their arrival time), commands and health out."""

    def __init__(self, machine_params: DockingParams, params: SessionParams, station: Station,
                 stations: Optional[StationDatabase] = None):
        self.params = params
        self.stations = stations or StationDatabase([station])
        self.machine = DockingStateMachine(machine_params, station)
        self.tracker = StationTracker(TrackerParams(params.tracker_smoothing, params.tracker_reset_distance,
                                                    params.tracker_reset_angle,
                                                    params.tracker_single_marker_yaw_weight,
                                                    params.tracker_confident_after, params.tracker_gate_distance,
                                                    params.tracker_gate_distance_per_m2, params.tracker_gate_angle,
                                                    params.tracker_contradiction_persist))
        self.odometry = PoseHistory(horizon=params.odometry_history)
        self.obstacle = _Reading(0)
        self.endstop = _Reading(False)
        self.battery = _Reading((math.nan, math.nan))  # (A into the battery, V); NaN when not present
        self.connector_present = True          # the last battery reading's ``present``
        self._closed_since: Optional[float] = None
        self.dropped: Dict[str, int] = collections.Counter()
        self._detections = collections.deque()
        self.last_camera_frame = -math.inf      # arrival of the last camera frame, markers or not
        self.localisation = _Reading(None)      # map_T_base (amcl), for the map's view of the station
        self.goal_station_offset: Optional[StationOffset] = None   # the latest of this goal
        self.fresh_station_offset: Optional[StationOffset] = None  # this control period's, if fresh
        # The mux hand-over: which input the mux announced last, whether we hold it.
        self.mux_selected = ""
        self._mux_own = ""
        self._mux_held = False
        self._mux_confirmed = False
        self._mux_switched_to = ""
        self._mux_unreachable_since: Optional[float] = None
        self.latest_time = -math.inf            # latest ``now`` seen, to catch the clock stepping back
        self.clock_steps = 0                    # times it did
        self._last_step = math.nan              # ``now`` of the previous step
        self.late_steps = 0                     # steps that came LATE_STEP_PERIODS or more late
        self.last_clock_step = ""               # what the last one was, for diagnostics
        self._odometry_forgotten_at = -math.inf  # when a clock step dropped the odometry history
        self._station_memory: Optional[Pose2D] = None  # odom_T_station: last estimate or contact
        self._prior: Optional[Pose2D] = None     # the memory as the current goal started

    # -- the clock ---------------------------------------------------------------------------
    def _clock(self, now: float) -> None:
        """Note ``now``; when it lies before the latest time seen, forget every input's arrival."""
        if now >= self.latest_time:
            self.latest_time = now
            return
        back = self.latest_time - now
        self.latest_time = now
        self.clock_steps += 1
        self.last_clock_step = (f"time stepped back {back:.3f} s (to {now:.3f} s): every input stale "
                                f"until it arrives again")
        for reading in (self.obstacle, self.endstop, self.battery, self.localisation):
            reading.forget()
        self._closed_since = None
        self.connector_present = True
        self.odometry.clear()
        self._odometry_forgotten_at = now
        self.tracker.last_seen = self.tracker.last_centre_seen = -math.inf
        self.last_camera_frame = -math.inf
        self._detections.clear()
        if self._mux_unreachable_since is not None:
            self._mux_unreachable_since = now

    # -- inputs ------------------------------------------------------------------------------
    def on_odometry(self, stamp: float, pose: Pose2D) -> None:
        self.odometry.add(stamp, pose)

    def on_localisation(self, now: float, map_T_base: Pose2D) -> None:
        """The robot's pose in the map (amcl's map -> base_link); a non-finite one is dropped."""
        self._clock(now)
        if not all(math.isfinite(v) for v in map_T_base):
            self.drop("bad_localisation")
            return
        self.localisation.set(now, map_T_base)

    def on_endstop(self, now: float, closed: bool) -> None:
        self._clock(now)
        closed = bool(closed)
        if closed and (self._closed_since is None or not self.endstop.fresh(now, self.params.endstop_max_age)):
            self._closed_since = now
        elif not closed:
            self._closed_since = None
        self.endstop.set(now, closed)

    def on_obstacle(self, now: float, code: int) -> Optional[str]:
        """Store an obstacle code; a code outside 0..15 counts as 15 (every zone, unknown). Returns a
        warning."""
        self._clock(now)
        warning = None
        if not 0 <= code <= UNKNOWN_CODE:
            self.drop("bad_obstacle_code")
            warning = (f"obstacle_detected {code} is not 0..{UNKNOWN_CODE}: treated as {UNKNOWN_CODE} "
                       f"(every zone, unknown)")
            code = UNKNOWN_CODE
        self.obstacle.set(now, int(code))
        return warning

    def on_battery(self, now: float, current: float, present: bool = True, voltage: float = math.nan) -> None:
        """A battery reading: ``current`` A into the battery, ``voltage`` V (NaN or not
        ``present``: unknown)."""
        self._clock(now)
        known = lambda v: float(v) if present and math.isfinite(v) else math.nan  # noqa: E731
        self.battery.set(now, (known(current), known(voltage)))
        self.connector_present = bool(present)

    def drop(self, reason: str, count: int = 1) -> int:
        """Count a dropped input; returns the count so far for that reason."""
        self.dropped[reason] += count
        return self.dropped[reason]

    def on_markers(self, now: float, stamp: float,
                   detections: Sequence[MarkerSighting]) -> List[Tuple[str, str]]:
        """One camera frame's detections. Returns (reason, text) for each one dropped."""
        self._clock(now)
        self.last_camera_frame = now
        problems: List[Tuple[str, str]] = []

        def reject(reason: str, marker_id: int, text: str) -> None:
            n = self.drop(reason)
            problems.append((reason, f"marker {marker_id}: {text} ({n} dropped so far for this reason)"))

        observations = []
        for d in detections:
            if self.station.marker(d.marker_id) is None:
                if self.stations.by_marker_id(d.marker_id) is None:
                    reject("unknown_id", d.marker_id, "no station has this id")
                continue  # another station's marker: not ours to use
            t = d.camera_T_marker.translation
            if not (np.isfinite(d.camera_T_marker.rotation).all() and np.isfinite(t).all()):
                reject("not_finite", d.marker_id, "pose not finite")
                continue
            if t[2] <= 0.0:
                reject("behind_camera", d.marker_id, f"behind the camera (z = {t[2]:.3g} m)")
                continue
            distance = math.hypot(t[0], t[1], t[2])
            if distance > self.max_marker_range:
                reject("out_of_range", d.marker_id, f"{distance:.3g} m away, beyond the {self.max_marker_range:.2f} m "
                       f"detection range of {self.station.marker_size * 1e3:.0f} mm markers")
                continue
            observation = observation_from_camera(d.marker_id, d.base_T_camera, d.camera_T_marker)
            if observation is None:
                reject("not_upright", d.marker_id, "marker face not upright")
                continue
            observations.append(observation)
        estimate = estimate_station_in_base(self.station, observations)
        if estimate is None:
            self.tracker.no_detection()
            return problems
        if stamp > now + self.params.marker_stamp_tolerance:
            for o in observations:
                reject("stamp_in_future", o.marker_id, f"stamped {stamp - now:.2f} s in the future")
            return problems
        odom_pose = self.odometry.at(stamp, self.params.marker_stamp_tolerance)
        if odom_pose is None:
            for o in observations:
                reject("outside_odometry", o.marker_id, "stamped outside the odometry history")
            return problems
        if not self.tracker.update(stamp, odom_pose, estimate):
            n = self.drop("contradicts_estimate")
            problems.append(("contradicts_estimate",
                             f"markers {list(estimate.marker_ids)}: the station {self._contradiction_text(odom_pose, estimate)} "
                             f"({n} dropped so far for this reason)"))
            return problems
        self._station_memory = self.tracker.odom_T_station
        self._detections.append(now)
        return problems

    def _contradiction_text(self, odom_pose: Pose2D, estimate) -> str:
        measured = odom_pose.compose(estimate.base_T_station)
        current = self.tracker.odom_T_station
        return (f"{math.hypot(measured.x - current.x, measured.y - current.y):.2f} m / "
                f"{math.degrees(abs(wrap_angle(measured.yaw - current.yaw))):.0f} deg from its estimate: "
                f"dropped as a contradiction (a reflection or a second sheet?) unless it persists "
                f"{self.params.tracker_contradiction_persist:g} s")

    # -- the mux hand-over -------------------------------------------------------------------
    def on_mux_selected(self, topic: str) -> None:
        """The mux announced its input (its latched ``selected`` topic)."""
        self.mux_selected = topic
        if not self._mux_held:
            return
        if topic == self._mux_own:
            self._mux_confirmed = True
        elif self._mux_confirmed:
            self._mux_switched_to = topic  # restarted (it comes back on its first input) or taken

    def mux_taken(self, own_input: str) -> None:
        """We selected ``own_input`` on the mux for this goal."""
        self._mux_own, self._mux_held = own_input, True
        self._mux_confirmed = self.mux_selected == own_input
        self._mux_switched_to = ""
        self._mux_unreachable_since = None

    def mux_released(self) -> None:
        self._mux_held = self._mux_confirmed = False

    def mux_reachable(self, now: float, reachable: bool) -> None:
        """Whether the mux is connected to us now (its selected topic has a publisher)."""
        if reachable:
            self._mux_unreachable_since = None
        elif self._mux_unreachable_since is None:
            self._mux_unreachable_since = now

    def mux_problem(self, now: float) -> str:
        """Why our commands no longer reach the robot through the mux ("" when they do)."""
        if not self._mux_held:
            return ""
        if self._mux_switched_to:
            return (f"mux_cmdvel switched to {self._mux_switched_to} while the docking core held it "
                    f"(did it restart?): our commands no longer reach the robot")
        if (self._mux_unreachable_since is not None
                and now - self._mux_unreachable_since > self.params.mux_lost_timeout):
            return f"mux_cmdvel unreachable for more than {self.params.mux_lost_timeout:g} s"
        return ""

    # -- goals -------------------------------------------------------------------------------
    @property
    def station(self) -> Station:
        """The station docked to (the state machine's: ``start`` may switch it)."""
        return self.machine.station

    @property
    def max_marker_range(self) -> float:
        """m beyond which a detection of the station's markers is rejected (out_of_range)."""
        return self.station.marker_size * self.params.marker_range_per_size

    def start(self, command: int, now: float, station: str = "") -> None:
        """Begin a goal, from a clean station estimate: what the camera saw before the goal (the
        robot may have been carried, teleported or relocalised since) is not used. ``station``
        (a name in the database) is the one to dock to from now on; "" keeps the current one.
        Raises InvalidCommandError for an unknown command or station."""
        same_station = station in ("", self.station.name)
        if station and station != self.station.name:
            try:
                chosen = self.stations.get(station)
            except ConfigError:
                raise InvalidCommandError(f"station '{station}' is not in the stations file "
                                          f"(have {sorted(s.name for s in self.stations)})")
            self.machine.set_station(chosen)
        self._clock(now)
        self.machine.start(command, now)
        self._prior = self._station_memory if same_station else None
        self.tracker.reset()
        self.goal_station_offset = None

    def cancel(self, result: DockingResult = DockingResult.PREEMPTED, message: str = "goal cancelled") -> DockingOutput:
        return self._noted(self.machine.cancel(result, message))

    @property
    def active(self) -> bool:
        return self.machine.active

    def inputs(self, now: float) -> DockingInputs:
        """What the state machine sees now, with the freshness rules applied."""
        p = self.params
        latest = self.odometry.latest
        odom_stamp, odom_pose = latest if latest else (self._odometry_forgotten_at, None)
        if self.tracker.odom_T_station is not None and now - self.tracker.last_seen > p.estimate_max_age:
            self.tracker.reset()        # odometry drift makes an estimate this old worthless
        station_pose = self.tracker.station_T_base(odom_pose) if odom_pose is not None else None
        if self.obstacle.fresh(now, p.obstacle_max_age):
            obstacle, note = self.obstacle.value, ""
        else:
            obstacle = UNKNOWN_CODE
            note = ("no obstacle_detected received yet" if math.isinf(self.obstacle.time) else
                    f"obstacle_detected {self.obstacle.age(now):.1f} s old: every zone treated as blocked")
        max_age = p.endstop_max_age_mating if self.machine.state == DockingState.MATING else p.endstop_max_age
        connector_in_doubt = not self.connector_present and self.battery.fresh(now, p.battery_max_age)
        if connector_in_doubt:
            endstop, endstop_note = None, ("dock_connector has no fresh frame from the connector "
                                           "(battery_state present=False); is its USB cable plugged in?")
        elif self.endstop.fresh(now, max_age):
            endstop, endstop_note = self.endstop.value, ""
        else:
            endstop = None
            endstop_note = ("no dock_endstop received yet" if math.isinf(self.endstop.time) else
                            f"dock_endstop {self.endstop.age(now):.1f} s old (limit {max_age:g} s); "
                            f"is dock_connector running?")
        closed_for = now - self._closed_since if endstop is True and self._closed_since is not None else 0.0
        current, voltage = (self.battery.value if self.battery.fresh(now, p.battery_max_age)
                            else (math.nan, math.nan))
        prior = (self._prior.inverse().compose(odom_pose)
                 if self._prior is not None and odom_pose is not None else None)
        mapped = (self.localisation.value.relative_to(self.machine.station.pose)
                  if self.localisation.fresh(now, p.localisation_max_age) else None)
        return DockingInputs(now, odom_pose, odom_stamp, station_pose, self.tracker.last_seen,
                             self.tracker.last_centre_seen, self.tracker.markers_visible,
                             obstacle, endstop, closed_for, current, voltage, note, endstop_note,
                             battery_time=self.battery.time, prior_station_pose=prior,
                             last_camera_frame=self.last_camera_frame, map_station_pose=mapped)

    def step(self, now: float) -> DockingOutput:
        """One control period: the state machine's output (zero and a result on a lost mux). A
        result ends with a note when this goal saw the station off its stations file pose."""
        self._clock(now)
        problem = self.mux_problem(now) if self.machine.active else ""
        if problem:
            return self._noted(self.machine.cancel(DockingResult.MUX_UNAVAILABLE, problem))
        inputs = self.inputs(now)._replace(absent=self._absent_before(now))
        was_active = self.machine.active
        out = self.machine.step(inputs)
        if (self.machine.active or out.result is not None) and self.machine.in_contact \
                and inputs.odom_pose is not None:
            # Where the station is when the plates touch: the mating pose, carried by odometry.
            self._station_memory = inputs.odom_pose.compose(self.machine.mating_pose.inverse())
        self.fresh_station_offset = self.station_offset(now) if was_active else None
        if self.fresh_station_offset is not None:
            self.goal_station_offset = self.fresh_station_offset
        return self._noted(out)

    def _absent_before(self, now: float) -> float:
        """s of the time since the previous step that this session was not running: what a gap
        between steps holds beyond LATE_STEP_PERIODS control periods (the process stalled, by
        machine load; a simulation's fast clock magnifies such a stall by its real-time factor)."""
        gap, self._last_step = now - self._last_step, now
        allowed = LATE_STEP_PERIODS / self.params.control_rate
        if not gap > allowed:           # regular, the first step (NaN) or the clock stepped back
            return 0.0
        self.late_steps += 1
        return gap - allowed

    def _noted(self, out: DockingOutput) -> DockingOutput:
        offset = self.goal_station_offset
        if out.result is None or offset is None or not offset.moved:
            return out
        return out._replace(message=f"{out.message}; {offset.describe()}: update the stations file "
                                    f"(leela_teach_station.launch)")

    def station_offset(self, now: float) -> Optional[StationOffset]:
        """The station as the markers (two or more, within ``station_observed_max_age``) and the
        localisation (fresh) put it in the map, against its stations file pose; None when either
        is missing. The localisation's own error is in it."""
        p = self.params
        latest = self.odometry.latest
        if (self.tracker.odom_T_station is None or latest is None
                or not now - self.tracker.last_fit_seen <= p.station_observed_max_age
                or not self.localisation.fresh(now, p.localisation_max_age)):
            return None
        map_T_odom = self.localisation.value.compose(latest[1].inverse())
        observed = map_T_odom.compose(self.tracker.odom_T_station)
        station = self.machine.station
        off = station.pose.inverse().compose(observed)
        distance, angle = math.hypot(off.x, off.y), wrap_angle(off.yaw)
        return StationOffset(station.name, observed, distance, angle,
                             distance > p.station_moved_distance or abs(angle) > p.station_moved_angle)

    # -- health ------------------------------------------------------------------------------
    def detections_per_second(self, now: float) -> float:
        window = self.params.rate_window
        while self._detections and self._detections[0] < now - window:
            self._detections.popleft()
        return len(self._detections) / window

    def health(self, now: float) -> SessionHealth:
        p = self.params
        latest = self.odometry.latest
        ages = {"odom": now - latest[0] if latest else math.inf,
                "markers": now - self.tracker.last_seen,
                "obstacle_detected": self.obstacle.age(now),
                "dock_endstop": self.endstop.age(now),
                "battery_state": self.battery.age(now)}
        stale = [name for name, limit in (("odom", self.machine.params.odometry_timeout),
                                          ("obstacle_detected", p.obstacle_max_age),
                                          ("dock_endstop", p.endstop_max_age),
                                          ("battery_state", p.battery_max_age))
                 if not ages[name] <= limit
                 and (name != "battery_state" or self.machine.params.require_charging)]
        problem = self.mux_problem(now)
        if problem:
            level, message = 2, problem
        elif stale:
            level = 2 if self.machine.active else 1
            message = "stale or missing: " + ", ".join(stale)
        else:
            level, message = 0, "inputs fresh"
        offset = self.goal_station_offset
        if offset is not None and offset.moved:
            level, message = max(level, 1), f"{message}; {offset.describe()}"
        return SessionHealth(level, message, self.machine.state, ages, self.detections_per_second(now),
                             dict(self.dropped), self.machine.ignored_contacts, self.mux_selected,
                             self._mux_held, self.goal_station_offset)
