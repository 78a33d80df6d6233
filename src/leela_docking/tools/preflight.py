"""The preflight check's judgements: measured facts of a running bring-up in, one CheckResult per
check out (nodes/preflight gathers the facts and prints the table; docs/preflight.md).

Every function here is pure: no rospy, no clock. Times are seconds on the clock the caller
measured them with (ROS time for the topics, so rates are the publishers' own Hz in a simulation
too). A result's ``status`` is PASS, WARN (something to know, no failure: e.g. no station in view),
SKIP (does not apply now: e.g. the lidar mask while not docked) or FAIL; ``fix`` is one concrete
line (a launch arg, parameter, topic or cable) for a WARN or FAIL.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..camera.detector import MarkerDetectorNodeParams
from ..core.config import in_range, positive
from ..hardware.connector import ConnectorParams
from ..core.docking import DockingParams, DockingStateMachine
from ..core.errors import ConfigError
from ..core.geometry import Pose2D, Transform3D
from ..safety.zones import DOCK_ZONE, LidarMount, LidarSafetyCore, LidarSafetyParams
from ..core.session import SessionParams
from ..core.station import Station, StationDatabase

PASS, WARN, SKIP, FAIL = "pass", "warn", "skip", "FAIL"
STATUSES = (PASS, WARN, SKIP, FAIL)

# Exit codes of nodes/preflight.
EXIT_OK = 0          # no check failed (warnings and skips allowed)
EXIT_FAILED = 1      # at least one check failed (or preflight's own parameters are wrong)
EXIT_NO_MASTER = 2   # no ROS master: nothing to check


@dataclass(frozen=True)
class CheckResult:
    """One line of the table: the check, its status, what was measured and, unless it passed,
    the one-line fix."""

    name: str
    status: str
    value: str
    fix: str = ""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")


@dataclass
class PreflightParams:
    """Parameters of nodes/preflight (private namespace). The defaults, with their units and
    reasons, are written to config/preflight.yaml from here (leela_docking.params.config_files)."""

    window: float = 3.0                   # s of wall time listening to the graph: 3 periods of the
                                          #   slowest input (dock_connector's 1 Hz) and 2 diagnostics
    rate_fraction: float = 0.5            # 1, a topic passes at this fraction of its expected rate or
                                          #   more: a short window jitters, and the RPLidar A1 runs at
                                          #   5.5-10 Hz; half the rate is a driver in trouble
    max_age_periods: float = 3.0          # 1, a topic whose last message is older than this many
                                          #   expected periods at the window's end is stale (the core's
                                          #   endstop_max_age: 3 polls of the connector at 1 Hz)
    max_stamp_age: float = DockingParams.camera_frame_max_age  # s, header stamps all this far from
                                          #   ROS time at their arrival are on another clock (the core's
                                          #   camera_frame_max_age: an older frame counts as none)
    max_tf_age: float = SessionParams.localisation_max_age  # s, an older map -> base_link: not
                                          #   localised (the core's localisation_max_age)
    ping_timeout: float = 1.0             # s for a node's XML-RPC answer (a hung node gives none)
    # Expected rates (Hz, on ROS time: the simulated clock in simulation), from the package's
    # configs: the robot's where this package configures the driver, else the simulator's.
    odom_rate: float = SessionParams.control_rate  # Hz, the docking core's step rate: it
                                          #   reads the latest odometry each step (the simulator
                                          #   sends 50 Hz; Leela's odometry node is the driver's)
    scan_rate: float = 10.0               # Hz, the RPLidar A1's nominal (the simulator's); the real one
                                          #   runs at 5.5-10 Hz
    image_rate: float = 14.0              # Hz, cv_camera's in leela_docking_301.launch (the thesis'
                                          #   webcam) and the simulated camera's
    camera_info_rate: float = 14.0        # Hz, cv_camera sends one with each image
    detections_rate: float = 14.0         # Hz, one ArMarkers per camera frame
    endstop_rate: float = ConnectorParams.slow_rate  # Hz, dock_connector's slow polling
                                          #   (20 Hz while docking; the simulator's 20 Hz)
    battery_rate: float = ConnectorParams.slow_rate  # Hz, one battery_state per connector
                                          #   frame (the simulator's 5 Hz)
    # Topics (relative: under the robot's namespace with robot:=NAME).
    odom_topic: str = "odom"
    scan_topic: str = "scan"
    image_topic: str = MarkerDetectorNodeParams.image_topic
    camera_info_topic: str = MarkerDetectorNodeParams.camera_info_topic
    detections_topic: str = MarkerDetectorNodeParams.output_topic
    endstop_topic: str = "dock_endstop"
    battery_topic: str = "battery_state"
    cmd_vel_topic: str = "cmd_vel"        # the motor driver's input
    # false: no camera images to check (the simulation's camera:=fake: fake_marker stands in for
    # the camera and the detector)
    camera: bool = True
    # false: no dock_connector (the simulator publishes dock_endstop and battery_state): its
    # check is skipped
    connector: bool = True
    # Ask an idle marker_detector (detect: while_docking, no docking goal) to search during the
    # window through its ~enable_detections service, and hand it back to automatic after: else an
    # idle detector leaves the detections and the markers unchecked (a warning)
    enable_detections: bool = True
    # Nodes (relative names).
    core_node: str = "leela_docking_core"
    lidar_node: str = "lidarSafety"
    mux_node: str = "mux_cmdvel"
    watchdog_node: str = "cmd_vel_watchdog"
    standby_node: str = "cmd_vel_standby"
    connector_node: str = "dock_connector"
    # Frames (base_frame, camera_frame, laser_frame under the robot's tf_prefix). The camera's and
    # the laser's are taken from the camera_info and scan messages when they arrive.
    base_frame: str = "base_link"
    map_frame: str = "map"
    camera_frame: str = "camera_optical_frame"
    laser_frame: str = "laser"
    stations_file: str = ""               # "" = the core's ~stations_file, else this package's
    charging_current_threshold: float = DockingParams.charging_current_threshold  # A into
                                          #   the battery when docked (the core's threshold)


PREFLIGHT_CHECKS = {
    "window": in_range(0.5, 60.0, note="s"),
    "rate_fraction": in_range(0.0, 1.0, low_open=True),
    "max_age_periods": in_range(1.0, note="periods"),
    "max_stamp_age": positive,
    "max_tf_age": positive,
    "ping_timeout": positive,
    "charging_current_threshold": in_range(0.0),
    **{name: positive for name in ("odom_rate", "scan_rate", "image_rate", "camera_info_rate",
                                   "detections_rate", "endstop_rate", "battery_rate")},
}


# -- topics ---------------------------------------------------------------------------------
class TopicSpec(NamedTuple):
    """What one input topic must do, and the fixes for each way it fails."""

    role: str            # the check's name after "topic "
    rate: float          # Hz expected
    stamped: bool        # the message has a header stamp to check
    fix_missing: str     # nothing publishes it
    fix_silent: str      # published, but no (fresh) message


FIX_SLOW = ("the publisher is overloaded or its rate set too low; if this robot's driver is slower by design, "
            "set preflight's ~{role}_rate")
FIX_STAMP = ("the publisher stamps with another clock: /use_sim_time must match (true only in simulation), "
             "and the robot's machines need NTP")


def topic_specs(p: PreflightParams) -> Dict[str, TopicSpec]:
    """The input topics' specs, by role."""
    return {
        "odom": TopicSpec("odom", p.odom_rate, True,
                          "start the odometry node (leela_docking_301.launch driver_pkg:=, odometry_type:=) or the simulator",
                          "odometry registered but silent: check the motor board's USB cable (/dev/usbLeela) and leela_USB"),
        "scan": TopicSpec("scan", p.scan_rate, True,
                          "start rplidarNode (leela_docking_301.launch) and plug in the lidar's USB cable (/dev/usbLidar)",
                          "lidar silent: check its USB cable (/dev/usbLidar, scripts/install_udev_rules.sh) "
                          "and that its motor spins"),
        "image": TopicSpec("image", p.image_rate, True,
                           "start cv_camera (leela_docking_301.launch camera_device:=N) with the webcam plugged in",
                           "camera silent: check the webcam's USB cable and cv_camera's device_id (camera_device:=N)"),
        "camera_info": TopicSpec("camera_info", p.camera_info_rate, True,
                                 "cv_camera publishes camera_info: start it with camera_info_url file://.../config/camera_info.yaml",
                                 "camera_info silent: cv_camera sends one per image, check the camera first"),
        "detections": TopicSpec("detections", p.detections_rate, True,
                                "start marker_detector (leela_docking_301.launch; fake_marker or camera:=rendered in simulation)",
                                "marker_detector silent: it needs images and camera_info (see those lines); "
                                "check its image_topic"),
        "dock_endstop": TopicSpec("dock_endstop", p.endstop_rate, False,
                                  "start dock_connector (leela_docking_nodes.launch connector:=true)",
                                  "dock_connector silent: restart it (it sends dock_endstop at slow_rate even with no port)"),
        "battery_state": TopicSpec("battery_state", p.battery_rate, True,
                                   "start dock_connector (leela_docking_nodes.launch connector:=true)",
                                   "dock_connector silent: restart it (it sends battery_state at slow_rate even with no port)"),
    }


@dataclass(frozen=True)
class TopicFacts:
    """What was heard on one topic during the window (ROS time, s)."""

    topic: str                                # resolved name
    publishers: Tuple[str, ...] = ()          # nodes registered at the master as its publishers
    count: int = 0                            # messages received
    first: float = math.nan                   # arrival of the first
    last: float = math.nan                    # arrival of the last
    end: float = math.nan                     # the window's end
    stamp_offset: float = 0.0                 # the smallest |arrival - header.stamp| (s) of a stamped
                                              #   topic: a publisher on another clock is off by more


def measured_rate(facts: TopicFacts) -> float:
    """Messages per second between the first and the last arrival (0 with fewer than two)."""
    if facts.count < 2 or not facts.last > facts.first:
        return 0.0
    return (facts.count - 1) / (facts.last - facts.first)


def judge_topic(spec: TopicSpec, facts: TopicFacts, p: PreflightParams, idle: str = "") -> CheckResult:
    """Alive (a publisher, messages), at >= rate_fraction of its rate, fresh (the last message
    within max_age_periods periods, stamps within max_stamp_age). ``idle``: the publisher's own
    word that it is idle (the detector without a docking goal): silence is then a WARN."""
    name = f"topic {spec.role}"
    minimum = p.rate_fraction * spec.rate
    if not facts.publishers:
        return CheckResult(name, FAIL, f"{facts.topic}: no publisher", spec.fix_missing)
    who = ", ".join(facts.publishers)
    if facts.count == 0:
        if idle:
            return CheckResult(name, WARN, f"{facts.topic}: silent, {who} idle ({idle})",
                               "expected without a docking goal; send one (leela_Dock.launch) to see detections")
        return CheckResult(name, FAIL, f"{facts.topic}: {who} registered, no message in the window", spec.fix_silent)
    rate = measured_rate(facts)
    if rate < minimum:
        heard = f"{rate:.1f} Hz ({facts.count} messages)" if facts.count >= 2 else "1 message"
        return CheckResult(name, FAIL, f"{facts.topic}: {heard} < {minimum:.1f} Hz (expected {spec.rate:g})",
                           FIX_SLOW.format(role=spec.role))
    age = facts.end - facts.last
    if age > p.max_age_periods / spec.rate:
        return CheckResult(name, FAIL, f"{facts.topic}: stale, last message {age:.2f} s ago at {rate:.1f} Hz",
                           spec.fix_silent)
    if spec.stamped and facts.stamp_offset > p.max_stamp_age:
        return CheckResult(name, FAIL, f"{facts.topic}: stamps {facts.stamp_offset:.2f} s or more off ROS time "
                           f"(> {p.max_stamp_age:g})", FIX_STAMP)
    return CheckResult(name, PASS, f"{facts.topic}: {rate:.1f} Hz (>= {minimum:.1f}), {facts.count} messages, "
                       f"last {age:.2f} s ago")


IDLE_START = re.compile(r"\s*idle\b", re.IGNORECASE)


class Status(NamedTuple):
    """One diagnostic_msgs/DiagnosticStatus as heard: name ("node: task"), level, message, the
    values and the ROS time of its arrival."""

    name: str
    level: int
    message: str
    values: Tuple[Tuple[str, str], ...] = ()
    time: float = math.nan


def statuses_of(node: str, statuses: Iterable[Status]) -> List[Status]:
    """The statuses a node published (diagnostic_updater names them "<node without the leading
    slash>: <task>")."""
    prefix = node.lstrip("/") + ":"
    return [s for s in statuses if s.name.startswith(prefix)]


def idle_note(publishers: Sequence[str], statuses: Iterable[Status]) -> str:
    """The idle message of a detections publisher ("" if none is idle): the latest status of one
    of ``publishers`` whose message starts with the word "idle" or whose value "detecting" is
    false (marker_detector's ``detect: while_docking`` without a docking goal)."""
    statuses = list(statuses)
    for node in publishers:
        mine = statuses_of(node, statuses)
        if not mine:
            continue
        last = mine[-1]
        values = {k.strip().lower(): v.strip().lower() for k, v in last.values}
        if IDLE_START.match(last.message) or values.get("detecting") in ("false", "no", "0"):
            return last.message or "detecting: false"
    return ""


# -- clock ----------------------------------------------------------------------------------
def judge_clock(wall_window: float, ros_advance: float, use_sim_time: bool) -> CheckResult:
    """ROS time must advance while the window's wall time passes."""
    if not ros_advance > 0.0:
        if use_sim_time:
            return CheckResult("clock", FAIL, f"ROS time stood still for {wall_window:.1f} s (use_sim_time true, no /clock)",
                               "start the simulator (it publishes /clock), or set /use_sim_time false on the robot "
                               "(leela_docking_301.launch does)")
        return CheckResult("clock", FAIL, f"ROS time stood still for {wall_window:.1f} s", "restart the ROS master")
    if not use_sim_time:
        return CheckResult("clock", PASS, "wall time (use_sim_time false), advancing")
    factor = ros_advance / wall_window if wall_window > 0 else math.inf
    return CheckResult("clock", PASS, f"simulated (use_sim_time true), x{factor:.2f} of wall time")


# -- tf -------------------------------------------------------------------------------------
FIX_TF_CAMERA = ("run robot_state_publisher with robot_description (config/leela.urdf); the camera_info frame_id "
                 "(cv_camera's frame_id) must be its camera_optical_frame")
FIX_TF_LASER = ("run robot_state_publisher with robot_description (config/leela.urdf); rplidarNode's frame_id "
                "must be its laser frame")
FIX_TF_MAP = ("start amcl (leela_docking_301.launch) and localise it: initial_x:=, initial_y:=, initial_a:= or "
              "rviz's 2D Pose Estimate")


class TfFacts(NamedTuple):
    """A lookup of parent -> child (latest): found, the transform's age (s, ROS time; 0 for a
    static one) and the lookup's error."""

    parent: str
    child: str
    found: bool
    age: float = 0.0
    error: str = ""


def judge_tf(name: str, facts: TfFacts, fix: str, max_age: Optional[float] = None) -> CheckResult:
    """The transform exists (and, with ``max_age``, is no older)."""
    what = f"{facts.parent} -> {facts.child}"
    if not facts.found:
        error = facts.error.split("\n")[0][:120]
        return CheckResult(name, FAIL, f"{what}: not available ({error})" if error else f"{what}: not available", fix)
    if max_age is not None and facts.age > max_age:
        return CheckResult(name, FAIL, f"{what}: {facts.age:.2f} s old (> {max_age:g}: localisation stalled)", fix)
    return CheckResult(name, PASS, f"{what}" + (f", {facts.age:.2f} s old" if max_age is not None else ""))


# -- camera_info ----------------------------------------------------------------------------
FIX_CAMERA_INFO = ("cv_camera's camera_info_url must name this camera's calibration (config/camera_info.yaml), "
                   "recalibrate with camera_calibration if it is not")
FIX_CAMERA_SIZE = ("cv_camera's image_width/image_height (leela_docking_301.launch) must equal the calibration's "
                   "size (config/camera_info.yaml image_width/image_height)")


class CameraInfoFacts(NamedTuple):
    """The last sensor_msgs/CameraInfo."""

    K: Tuple[float, ...]
    D: Tuple[float, ...]
    distortion_model: str
    width: int
    height: int
    frame_id: str = ""


NO_CAMERA = "camera false: no images (fake_marker stands in for camera and detector)"


def camera_skipped(name: str) -> CheckResult:
    """The line of a camera check with ``camera`` false."""
    return CheckResult(name, SKIP, NO_CAMERA)


def judge_camera_info(info: Optional[CameraInfoFacts], image_size: Optional[Tuple[int, int]],
                      camera: bool = True) -> CheckResult:
    """Non-zero focal lengths and a supported distortion model (the detector's own reading of it,
    CameraModel), and the size of the images."""
    name = "camera_info"
    if not camera:
        return camera_skipped(name)
    if info is None:
        return CheckResult(name, FAIL, "no camera_info received", FIX_CAMERA_INFO)
    from ..camera.model import CameraInfoError, CameraModel   # cv2: only when a camera is checked
    try:
        model = CameraModel.from_camera_info(info.K, info.D, info.distortion_model, info.width, info.height)
    except CameraInfoError as error:
        return CheckResult(name, FAIL, f"unusable: {error}", FIX_CAMERA_INFO)
    fx, fy = model.matrix[0, 0], model.matrix[1, 1]
    what = f"{info.width}x{info.height}, fx {fx:.0f} fy {fy:.0f} px, {info.distortion_model or 'no distortion'}"
    if image_size is None:
        return CheckResult(name, WARN, f"{what}; size not compared: no image", "see the image line")
    if (info.width, info.height) != tuple(image_size):
        return CheckResult(name, FAIL, f"calibrated for {info.width}x{info.height}, images are "
                           f"{image_size[0]}x{image_size[1]}", FIX_CAMERA_SIZE)
    return CheckResult(name, PASS, what + ", images the same size")


# -- stations -------------------------------------------------------------------------------
FIX_STATIONS = "correct {path}: {problem}"


def load_stations(path: str) -> Tuple[CheckResult, Optional[StationDatabase]]:
    """The stations file loaded as every node loads it (StationDatabase: each station, unique
    names and marker ids across stations, bodies apart)."""
    name = "stations"
    try:
        import yaml
        errors: tuple = (ConfigError, OSError, yaml.YAMLError)
    except ImportError:        # pragma: no cover - PyYAML ships with ROS
        errors = (ConfigError, OSError)
    try:
        database = StationDatabase.from_yaml_file(path)
    except errors as error:
        problem = str(error).replace("\n", " ")
        return CheckResult(name, FAIL, f"{path}: invalid", FIX_STATIONS.format(path=path, problem=problem)), None
    names = ", ".join(s.name for s in database.stations)
    return CheckResult(name, PASS, f"{path}: {len(database.stations)} valid ({names})"), database


def judge_core_station(result: CheckResult, database: Optional[StationDatabase], station: str) -> CheckResult:
    """The stations line, also failing when the core's ~station is not in the file."""
    if database is None or not station or result.status != PASS:
        return result
    try:
        database.get(station)
    except ConfigError:
        return CheckResult(result.name, FAIL, f"{result.value}; no station '{station}' (the core's ~station)",
                           "set leela_docking_core's station:= to one of the file's stations")
    return replace(result, value=f"{result.value}; the core docks to {station}")


# -- markers --------------------------------------------------------------------------------
FIX_MARKERS = ("clear the line of sight and light the markers; check the camera's focus and that marker_detector "
               "reads the same stations_file (dictionary, ids)")
FIX_NO_STATION = "drive the robot to a station's approach point (leela_dock x:=, y:=, a:=) to check its markers"


class InView(NamedTuple):
    station: Station
    distance: float       # m, base_link to the centre marker
    bearing: float        # rad off the robot's heading


def station_in_view(database: StationDatabase, map_T_base: Pose2D, params: DockingParams) -> Optional[InView]:
    """The nearest station the docking core would count as in view from ``map_T_base``
    (DockingStateMachine.map_view: off the camera axis, distance, off the face normal)."""
    best = None
    for station in database.stations:
        in_view, bearing, distance = DockingStateMachine(params, station).map_view(map_T_base.relative_to(station.pose))
        if in_view and (best is None or distance < best.distance):
            best = InView(station, distance, bearing)
    return best


def nearest_station(database: StationDatabase, map_T_base: Pose2D) -> Tuple[Station, float]:
    """The station whose centre marker is nearest base_link, and that distance (m)."""
    return min(((s, map_T_base.distance_to(s.pose.x, s.pose.y)) for s in database.stations), key=lambda t: t[1])


def judge_markers(database: Optional[StationDatabase], map_T_base: Optional[Pose2D], frames: int,
                  seen: Mapping[int, int], params: DockingParams, docked: Optional[bool] = False,
                  idle: str = "") -> CheckResult:
    """With a station in view (by the map), its centre marker must be in at least one of the
    window's ``frames`` detection messages (``seen``: marker id -> messages it was in)."""
    name = "markers"
    if database is None:
        return CheckResult(name, SKIP, "no valid stations file")
    if docked:
        return CheckResult(name, SKIP, "docked: the camera is too near the face to see the markers")
    def centre_seen(station: Station) -> int:
        return int(seen.get(station.centre_marker_id, 0))
    if map_T_base is None:
        hits = [(s, centre_seen(s)) for s in database.stations if centre_seen(s)]
        if hits:
            s, n = hits[0]
            return CheckResult(name, PASS,
                               f"not localised; centre marker {s.centre_marker_id} of {s.name} in {n} of {frames} frames")
        return CheckResult(name, WARN, "not localised: no station known to be in view", FIX_TF_MAP)
    view = station_in_view(database, map_T_base, params)
    if view is None:
        station, distance = nearest_station(database, map_T_base)
        return CheckResult(name, WARN, f"no station in view (nearest: {station.name} at {distance:.2f} m)", FIX_NO_STATION)
    s = view.station
    where = f"{s.name} in view at {view.distance:.2f} m, {math.degrees(view.bearing):+.0f} deg"
    if centre_seen(s):
        return CheckResult(name, PASS, f"{where}: centre marker {s.centre_marker_id} in {centre_seen(s)} of {frames} frames")
    if frames == 0:
        if idle:
            return CheckResult(name, WARN, f"{where}: detector idle ({idle})",
                               "send a docking goal (leela_Dock.launch) to see the markers")
        return CheckResult(name, FAIL, f"{where}: no detection message in the window", "see the detections line")
    others = sorted(i for i, n in seen.items() if n)
    return CheckResult(name, FAIL, f"{where}: centre marker {s.centre_marker_id} in none of {frames} frames "
                       f"(seen: {others or 'none'})", FIX_MARKERS)


# -- lidar mask at the docked pose ----------------------------------------------------------
FIX_MASK_LOCALISE = ("localise the robot (amcl, initial_x:=, initial_y:=, initial_a:=): without map -> laser "
                     "lidarSafety masks nothing")
FIX_MASK_POSE = ("measure the station's pose into the stations file (pose: x, y, yaw), or re-localise amcl: the "
                 "lidar does not see the station where they put it")
FIX_MASK_BLOCKED = ("clear the floor beside the station, or give the station's real face_width/depth in the "
                    "stations file (lidarSafety masks only its body plus station_mask_margin)")


class ScanFacts(NamedTuple):
    """One sensor_msgs/LaserScan."""

    ranges: Tuple[float, ...]
    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    frame_id: str = ""


def docked_station(database: StationDatabase, map_T_base: Optional[Pose2D], named: str = "") -> Optional[Station]:
    """The station the robot is docked to: the core's docking_station when it names one, else the
    nearest to base_link (None without a pose)."""
    if named:
        for s in database.stations:
            if s.name == named:
                return s
    if map_T_base is None:
        return None
    return nearest_station(database, map_T_base)[0]


def judge_lidar_mask(docked: Optional[bool], database: Optional[StationDatabase], station: Optional[Station],
                     scan: Optional[ScanFacts], mount: Optional[LidarMount],
                     map_T_lidar: Optional[Transform3D], params: LidarSafetyParams) -> CheckResult:
    """Docked: lidarSafety's own logic (LidarSafetyCore, masking ``station`` only, as while the
    core docks to it) on the last scan must mask some returns of the station's body and leave
    nothing in the dock zone."""
    name = "lidar mask"
    if not docked:
        return CheckResult(name, SKIP, "not docked: checked at the docked pose" if docked is False
                           else "endstop unknown: checked at the docked pose")
    if database is None:
        return CheckResult(name, SKIP, "no valid stations file")
    if not params.mask_stations:
        return CheckResult(name, FAIL, "lidarSafety's mask_stations is false: the station blocks the dock zone",
                           "set lidarSafety's mask_stations true (config/lidar_safety.yaml)")
    if scan is None:
        return CheckResult(name, FAIL, "docked, no scan to check", "see the scan line")
    if mount is None:
        return CheckResult(name, FAIL, "docked, no base_link -> laser transform", FIX_TF_LASER)
    if station is None or map_T_lidar is None:
        return CheckResult(name, FAIL, "docked, no map -> laser transform", FIX_MASK_LOCALISE)
    core = LidarSafetyCore(params, database.stations)
    core.mask_only(station.name)
    verdict = core.on_scan(0.0, scan.ranges, scan.angle_min, scan.angle_max, scan.angle_increment,
                           scan.range_min, scan.range_max, mount, map_T_lidar)
    if verdict.code is None:
        return CheckResult(name, FAIL, f"scan rejected: {verdict.problem}", "see the scan line")
    if verdict.masked <= 0:
        return CheckResult(name, FAIL, f"docked at {station.name}: no return of its body masked", FIX_MASK_POSE)
    if verdict.code & DOCK_ZONE:
        if verdict.warning:
            return CheckResult(name, FAIL, f"docked at {station.name}: {verdict.warning}",
                               "see the scan line: the lidar sees nothing there")
        limits = core.classifier.dock_limits
        nearest = verdict.resampled.nearest
        inside = np.flatnonzero(nearest < limits)
        first = int(inside[np.argmin(nearest[inside])]) if inside.size else 0
        return CheckResult(name, FAIL, f"docked at {station.name}: {verdict.masked} returns masked, but {inside.size} "
                           f"deg of the dock zone blocked (nearest {nearest[first]:.2f} m at {first} deg)",
                           FIX_MASK_BLOCKED)
    return CheckResult(name, PASS, f"docked at {station.name}: {verdict.masked} returns of its body masked, dock zone clear")


# -- command path ---------------------------------------------------------------------------
class NodeFacts(NamedTuple):
    """A node at the master: registered, answering its XML-RPC API (not hung), and what it said."""

    name: str
    registered: bool = False
    answering: bool = False
    note: str = ""

    @property
    def alive(self) -> bool:
        return self.registered and self.answering


def _dead(node: NodeFacts) -> str:
    if not node.registered:
        return f"{node.name} not running" + (f" ({node.note})" if node.note else "")
    return f"{node.name} registered but not answering ({node.note or 'hung?'})"


FIX_MUX = "start mux_cmdvel (leela_docking_nodes.launch, included by the bring-up; topic_tools must be installed)"
FIX_WATCHDOG = "start cmd_vel_watchdog (leela_docking_nodes.launch); a hung one: kill it, roslaunch respawns it"


def judge_mux(node: NodeFacts, service: bool, selected: str = "") -> CheckResult:
    """mux_cmdvel alive with its select service (the core takes the motors over through it)."""
    name = "mux"
    if not node.alive:
        return CheckResult(name, FAIL, _dead(node), FIX_MUX)
    if not service:
        return CheckResult(name, FAIL, f"{node.name} alive, no select service", FIX_MUX)
    return CheckResult(name, PASS, f"{node.name} alive, select service up" + (f", selects {selected}" if selected else ""))


def judge_watchdog(node: NodeFacts, heartbeats: int, mux_output: str, listens: bool) -> CheckResult:
    """cmd_vel_watchdog alive, subscribed to the mux's output and beating (one heartbeat per
    check: none in the window is a hung watchdog)."""
    name = "watchdog"
    if not node.alive:
        return CheckResult(name, FAIL, _dead(node), FIX_WATCHDOG)
    if not listens:
        return CheckResult(name, FAIL, f"{node.name} does not subscribe {mux_output}",
                           "the watchdog's input must be the mux's output cmd_vel_mux (leela_docking_nodes.launch)")
    if heartbeats == 0:
        return CheckResult(name, FAIL, f"{node.name}: no heartbeat in the window (hung?)", FIX_WATCHDOG)
    return CheckResult(name, PASS, f"{node.name} alive, reads {mux_output}, {heartbeats} heartbeats")


def judge_cmd_vel(topic: str, publishers: Sequence[str], watchdog: str, standby: str,
                  senders: Mapping[str, int]) -> CheckResult:
    """The watchdog is the only publisher of the motors' cmd_vel. Precisely: the registered
    publishers are the watchdog and at most the standby (registered, but it publishes only while
    the watchdog is dead or hung), and every message heard in the window came from the watchdog
    (``senders``: caller id -> messages; the watchdog sends at least its 20 Hz zeros, so none
    from it is a watchdog that does not command)."""
    name = "cmd_vel publishers"
    others = sorted(set(publishers) - {watchdog, standby})
    if others:
        return CheckResult(name, FAIL, f"{topic}: also published by {', '.join(others)}",
                           f"remap {', '.join(others)}'s output to cmd_vel_nav (a mux input): "
                           f"only {watchdog} may drive the motors")
    if watchdog not in publishers:
        return CheckResult(name, FAIL, f"{topic}: {watchdog} does not publish it", FIX_WATCHDOG)
    strangers = {k: v for k, v in senders.items() if k != watchdog and v}
    if strangers.get(standby):
        return CheckResult(name, FAIL, f"{topic}: {standby} stands in ({strangers[standby]} zeros): the watchdog is silent",
                           FIX_WATCHDOG)
    if strangers:
        return CheckResult(name, FAIL, f"{topic}: messages from {', '.join(sorted(strangers))}",
                           f"only {watchdog} may publish {topic}")
    if not senders.get(watchdog):
        return CheckResult(name, FAIL, f"{topic}: no message from {watchdog} in the window", FIX_WATCHDOG)
    allowed = f" (+ {standby}, silent)" if standby in publishers else ""
    return CheckResult(name, PASS, f"{topic}: {watchdog} only{allowed}, {senders[watchdog]} messages")


# -- connector and charging -----------------------------------------------------------------
OK, WARN_LEVEL, ERROR = 0, 1, 2     # diagnostic_msgs/DiagnosticStatus levels
FIX_CONNECTOR_START = "start dock_connector (leela_docking_nodes.launch connector:=true, connector_port:=/dev/usbDock)"
FIX_CONNECTOR_PORT = ("plug in the connector's USB cable (udev symlink connector_port:=/dev/usbDock, "
                      "scripts/install_udev_rules.sh)")
FIX_CONNECTOR_SILENT = ("the station's microcontroller does not answer: check the cable to it, its power and "
                        "dock_connector's baud")
FIX_CONNECTOR_ERRORS = "the station's microcontroller reports error bits: see dock_connector's diagnostics"


def judge_connector(enabled: bool, node: NodeFacts, statuses: Sequence[Status]) -> CheckResult:
    """dock_connector alive, its diagnostics heard in the window and saying it gets frames."""
    name = "connector"
    if not enabled:
        return CheckResult(name, SKIP, "connector false: dock_endstop and battery_state come from elsewhere (the simulator)")
    if not node.alive:
        return CheckResult(name, FAIL, _dead(node), FIX_CONNECTOR_START)
    mine = statuses_of(node.name, statuses)
    if not mine:
        return CheckResult(name, FAIL, f"{node.name} alive, no diagnostics in the window (hung?)",
                           "restart dock_connector")
    last = max(mine, key=lambda s: s.time if math.isfinite(s.time) else -math.inf)
    if last.level >= ERROR:
        fix = FIX_CONNECTOR_ERRORS if "error bits" in last.message else FIX_CONNECTOR_PORT
        return CheckResult(name, FAIL, f"{node.name}: {last.message}", fix)
    if last.level == WARN_LEVEL:
        return CheckResult(name, FAIL, f"{node.name}: {last.message}", FIX_CONNECTOR_SILENT)
    return CheckResult(name, PASS, f"{node.name} answering: {last.message}")


class BatteryFacts(NamedTuple):
    """The last sensor_msgs/BatteryState."""

    voltage: float
    current: float            # A, + into the battery
    present: bool = True
    power_supply_status: int = 0


POWER_SUPPLY_STATUS_FULL = 4   # sensor_msgs/BatteryState
FIX_CHARGING = ("switch on the station's charger supply and check the contact plates and the relay "
                "(dock_connector's diagnostics)")


def judge_charging(endstop: Optional[bool], battery: Optional[BatteryFacts], threshold: float,
                   params: DockingParams = DockingParams()) -> CheckResult:
    """Docked (the endstop closed): charging current of at least ``threshold`` (the core's test);
    a full battery's charger voltage (the core's charging_voltage_threshold) is a warning."""
    name = "charging"
    if endstop is None:
        return CheckResult(name, SKIP, "no dock_endstop heard: not checked")
    if not endstop:
        return CheckResult(name, WARN, "not docked: charging not checked", "dock (leela_Dock.launch) to check the charger")
    if battery is None or not battery.present:
        return CheckResult(name, FAIL, "docked, no battery reading", "see the battery_state and connector lines")
    what = f"docked, {battery.current:.2f} A at {battery.voltage:.2f} V"
    if battery.current >= threshold:
        return CheckResult(name, PASS, f"{what} (>= {threshold:g} A)")
    by_voltage = (params.charging_voltage_threshold > 0 and battery.voltage >= params.charging_voltage_threshold
                  and battery.current >= -params.discharge_tolerance)
    if by_voltage or battery.power_supply_status == POWER_SUPPLY_STATUS_FULL:
        return CheckResult(name, WARN, f"{what}: battery full (charger voltage), current below {threshold:g} A",
                           "undock and check again with a partly discharged battery")
    return CheckResult(name, FAIL, f"{what}: no charge (< {threshold:g} A)", FIX_CHARGING)


# -- the table ------------------------------------------------------------------------------
HEADER = ("CHECK", "STATUS", "VALUE", "FIX")


def exit_code(results: Iterable[CheckResult]) -> int:
    """EXIT_FAILED if any check failed, else EXIT_OK."""
    return EXIT_FAILED if any(r.status == FAIL for r in results) else EXIT_OK


def format_table(results: Sequence[CheckResult]) -> str:
    """One table: a line per check (name, status, value, fix or "-"), and a summary line."""
    rows = [HEADER] + [(r.name, r.status, r.value, r.fix or "-") for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    lines = ["  ".join(cell.ljust(widths[i]) if i < 3 else cell for i, cell in enumerate(row)).rstrip()
             for row in rows]
    counts = {s: sum(1 for r in results if r.status == s) for s in STATUSES}
    verdict = "FAILED" if counts[FAIL] else "OK"
    lines.append(f"preflight {verdict}: {counts[PASS]} pass, {counts[WARN]} warn, {counts[SKIP]} skip, "
                 f"{counts[FAIL]} fail")
    return "\n".join(lines)


def parse_table(text: str) -> Dict[str, CheckResult]:
    """The results of a printed table, by check name (for tests and scripts): columns are split
    where the header's are."""
    lines = text.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("CHECK") and "STATUS" in line)
    header = lines[head]
    starts = [header.index(h) for h in HEADER]
    out: Dict[str, CheckResult] = {}
    for line in lines[head + 1:]:
        if line.startswith("preflight ") or not line.strip():
            break
        cells = [line[a:b].strip() for a, b in zip(starts, starts[1:] + [None])]
        out[cells[0]] = CheckResult(cells[0], cells[1], cells[2], "" if cells[3] == "-" else cells[3])
    return out


def with_fields(cls, source: Mapping, base=None):
    """``base`` (default ``cls()``) with the fields of ``cls`` found in ``source`` replaced (a
    node's parameters that it checked itself at start-up)."""
    base = cls() if base is None else base
    known = set(cls.__dataclass_fields__)
    return replace(base, **{k: v for k, v in source.items() if k in known})
