"""Node-level parameters of the simulation nodes (rates, frames, seeds, limits).

Kept in the core, next to the model parameters, so a unit test can check config/simulation.yaml
against them without ROS. Each node reads its private namespace into one of these, and its
sub-namespaces (motor, world, lidar, camera, navigation) into the model dataclasses.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

from ..core.config import at_least, in_range, non_negative, positive
from ..core.errors import ConfigError
from ..core.geometry import Pose2D
from .battery import BATTERY_CHECKS, BatteryParams
from .fake_marker import CAMERA_CHECKS, CameraParams
from .diff_drive import MOTOR_CHECKS, MotorParams
from .lidar import LIDAR_CHECKS, LIDAR_MOVED, LidarParams
from .navigation_standin import NAVIGATION_CHECKS, NavigationParams
from .world import WORLD_CHECKS, WORLD_MOVED, WorldParams

NAN = float("nan")


@dataclass
class SimulatorNodeParams:
    """Step, rates, frames, seed and charger switch of leela_simulator (its private namespace); its
    sub-namespaces are the model dataclasses (``NODES``). The defaults are written to
    config/simulation.yaml from here (``leela_docking.params.config_files``)."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    # initial_station: name of the station whose approach point is the initial pose (default: the
    #   first one in stations_file). initial_x, initial_y (m, map) and initial_yaw (rad, map)
    #   override it when given (the launch file passes its x, y, yaw args when they are not empty).
    # rooms_file, room: the room the robot and the stations are in (default: this package's
    #   config/rooms.yaml, its first room), checked against the stations at start.
    sim_step: float = 0.02           # sim s, physics step
    real_time_factor: float = 4.0    # 1, sim seconds per wall second (at most: a busy machine slows it)
    odom_rate: float = 50.0          # Hz (sim), /odom, /base_pose_ground_truth and tf
    endstop_rate: float = 20.0       # Hz (sim), /dock_endstop
    seed: int = 0                    # 1, random seed of the motor noise
    initial_x: float = NAN           # m, map; NaN (unset) = the approach point of initial_station
    initial_y: float = NAN           # m, map
    initial_yaw: float = NAN         # rad, map
    map_frame: str = "map"
    odom_frame: str = "odom"
    base_frame: str = "base_link"
    scan_rate: float = 10.0          # Hz (sim), /scan of the simulated RPLidar A1 (0 = no lidar)
    laser_frame: str = "laser"       # frame_id of /scan; its mounting in base_frame is read once from
                                     #   /robot_description (config/leela.urdf: laser_joint)
    battery_rate: float = 5.0        # Hz (sim), /battery_state (sensor_msgs/BatteryState; 0 = none)
    battery_frame: str = "base_link" # frame_id of /battery_state (as dock_connector's battery_frame)
    charger_enabled: bool = True     # the station's charger delivers at contact (at start; the topic
                                     #   simulator/charger_enabled, std_msgs/Bool, changes it at run time)

ROBOT_KEYS = ("name", "station", "x", "y", "yaw")


def start_pose(stations, station_name: Any, overrides: Sequence[Optional[float]], where: str) -> Pose2D:
    """A robot's start: the approach point of ``station_name`` (empty: the first of ``stations``), its
    x, y, yaw (m, rad, map) replaced by those of ``overrides`` (x, y, yaw) that are not None.
    ConfigError at ``where`` for a station name that is not a string or not a station's."""
    if not isinstance(station_name, str):
        raise ConfigError(where, f"must be a station name, got {station_name!r}")
    try:
        station = stations.get(station_name) if station_name else stations.stations[0]
    except ConfigError as error:
        raise ConfigError(where, str(error).split(": ", 1)[-1])
    return Pose2D(*(d if o is None else float(o) for o, d in zip(overrides, station.approach_pose())))


def robot_starts(entries: Sequence[Mapping[str, Any]], stations,
                 prefix: str = "robots") -> "OrderedDict[str, Pose2D]":
    """The simulator's ``~robots`` (several robots in one world): each ``{name, station, x, y,
    yaw}``, starting at ``station``'s approach point (default: the first station) or at x, y, yaw
    (m, rad, map) where given; name -> start, in order. ConfigError naming the entry."""
    if not isinstance(entries, (list, tuple)):
        raise ConfigError(prefix, f"must be a list of {{name, station, x, y, yaw}}, got {entries!r}")
    starts: "OrderedDict[str, Pose2D]" = OrderedDict()
    for i, entry in enumerate(entries):
        where = f"{prefix}[{i}]"
        if not isinstance(entry, Mapping):
            raise ConfigError(where, f"must be a mapping {{name, station, x, y, yaw}}, got {entry!r}")
        unknown = sorted(set(entry) - set(ROBOT_KEYS))
        if unknown:
            raise ConfigError(where, f"unknown keys {unknown} (have {list(ROBOT_KEYS)})")
        name = entry.get("name")
        if not isinstance(name, str) or not name or "/" in name.strip("/"):
            raise ConfigError(where + ".name", f"must be a robot name (a namespace), got {name!r}")
        if name in starts:
            raise ConfigError(where + ".name", f"'{name}' is listed twice")
        for key in ("x", "y", "yaw"):
            value = entry.get(key)
            if key in entry and (isinstance(value, bool) or not isinstance(value, (int, float))
                                 or not math.isfinite(value)):
                raise ConfigError(f"{where}.{key}", f"must be a finite number, got {value!r}")
        starts[name] = start_pose(stations, entry.get("station", ""),
                                  [entry.get(key) for key in ("x", "y", "yaw")], where + ".station")
    return starts


SIMULATOR_CHECKS = {
    "sim_step": in_range(0, 0.1, low_open=True),
    "real_time_factor": positive,
    "odom_rate": positive,
    "endstop_rate": positive,
    "scan_rate": at_least(0, "(0: no scans)"),
    "battery_rate": at_least(0, "(0: no battery_state)"),
}


@dataclass
class FakeMarkerNodeParams:
    """Rate, seed and frames of fake_marker (its private namespace); defaults are written to
    config/simulation.yaml from here."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    rate: float = 14.0               # Hz (sim), camera frame rate (thesis: 14 Hz webcam)
    seed: int = 0                    # 1, random seed of the detection noise and dropouts
    map_frame: str = "map"
    base_frame: str = "base_link"
    camera_frame: str = "camera_optical_frame"


FAKE_MARKER_CHECKS = {"rate": in_range(0, 100, low_open=True)}


@dataclass
class FakeMoveBaseNodeParams:
    """Rate, time limit, seed and frames of fake_move_base (its private namespace); defaults are
    written to config/simulation.yaml from here."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    # rooms_file, room: the room (default: this package's config/rooms.yaml, its first room), as
    #   leela_simulator's: the planner keeps the robot off the stations' bodies and the walls.
    control_rate: float = 10.0     # Hz (sim), cmd_vel_nav while a goal is active
    time_limit: float = 60.0       # sim s, abort a goal not reached by then
    fail_first_goals: int = 0      # 1, abort this many goals first (tests of retries)
    seed: int = 0                  # 1, random seed of the aim offsets
    map_frame: str = "map"
    base_frame: str = "base_link"


FAKE_MOVE_BASE_CHECKS = {
    "control_rate": in_range(0, 100, low_open=True),
    "time_limit": positive,
    "fail_first_goals": non_negative,
}

# Former parameters, by namespace (node/sub-namespace), and where their values live now: the
# nodes refuse them with that message (config.reject_moved).
MOVED = {"leela_simulator/world": WORLD_MOVED, "leela_simulator/lidar": LIDAR_MOVED}

# Per node: (node parameters, checks, {sub-namespace: (model parameters, checks)}, parameters
# read outside the dataclasses).
NODES = {
    "leela_simulator": (SimulatorNodeParams, SIMULATOR_CHECKS,
                        {"motor": (MotorParams, MOTOR_CHECKS), "world": (WorldParams, WORLD_CHECKS),
                         "lidar": (LidarParams, LIDAR_CHECKS),
                         "battery": (BatteryParams, BATTERY_CHECKS)},
                        ("stations_file", "initial_station", "rooms_file", "room")),
    "fake_marker": (FakeMarkerNodeParams, FAKE_MARKER_CHECKS,
                    {"camera": (CameraParams, CAMERA_CHECKS)}, ("stations_file",)),
    "fake_move_base": (FakeMoveBaseNodeParams, FAKE_MOVE_BASE_CHECKS,
                       {"navigation": (NavigationParams, NAVIGATION_CHECKS)},
                       ("stations_file", "rooms_file", "room")),
}
