"""The charging station model and the database of stations loaded from YAML.

Station frame (REP-103, metres): origin on the floor under the centre marker, in the plane of the
marker face; x is the face normal pointing out into the room, z up, y to the left of the normal
(the right-hand side of a viewer who faces the station). A robot docked to the station faces it:
its heading in the station frame is pi.

A station owns its body's geometry (``face_width``, ``depth``, ``height``) and says what stands
behind it (``wall_gap``: the distance from the face back to a wall, or None for a free-standing
station). Every consumer reads them here: the simulator's face that blocks the robot, the
simulated lidar's box, the rendered camera's box and wall, lidarSafety's station mask, the room
checks (``room.py``) and the verifier.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Dict, Iterable, Mapping, NamedTuple, Optional, Tuple

import numpy as np

from .config import read_number, read_string, reject_unknown
from .errors import ConfigError
from .geometry import Pose2D, Transform3D, wrap_angle

# A marker's axes (msg/ArMarker.msg: x right and y up for a viewer facing it, z out of the face)
# as columns in the station frame: x_m = y_s, y_m = z_s, z_m = x_s.
STATION_R_MARKER = np.array([[0.0, 0.0, 1.0],
                             [1.0, 0.0, 0.0],
                             [0.0, 1.0, 0.0]])

# What a parameter that used to hold a station's size is told (config.reject_moved).
def body_home(field: str) -> str:
    return f"each station's {field} in config/stations.yaml (the station's own geometry)"


@dataclass(frozen=True)
class StationMarker:
    """One marker on the station face: its id and the position of its centre (station frame)."""

    id: int
    y: float
    z: float

    def station_T_marker(self) -> Transform3D:
        """The marker frame in the station frame (it sits in the face plane x = 0)."""
        return Transform3D(STATION_R_MARKER, np.array([0.0, self.y, self.z]))


@dataclass(frozen=True)
class Station:
    """A charging station: where it is, what markers it carries, and where a robot stops.

    ``face_width``, ``depth`` and ``height`` (m, > 0) give the station's body in its own frame,
    the box x in [-depth, max(0, connector_offset)], y in [-face_width / 2, face_width / 2]
    (``body``), z in [0, height]: the simulator's face blocks the robot across ``face_width``, the
    simulated lidar and the renderer draw that box, and lidarSafety masks the lidar returns of it
    (inflated by its margin) out of its zones. ``wall_gap`` (m, >= depth) is how far behind the
    face the wall stands (``wall_pose``); None: a free-standing station, nothing behind it.
    """

    name: str
    pose: Pose2D                          # map_T_station
    markers: Tuple[StationMarker, ...]
    centre_marker_id: int
    marker_size: float                    # side of the black square, m
    approach_distance: float              # approach point on the normal, m from the face
    target_distance: float                # guidance 2a: target T on the normal, m from the face
    connector_offset: float = 0.0         # station contact plates ahead of the face, m
    contact_lateral_tolerance: float = 0.025  # |lateral offset| that still closes the endstop, m
    contact_yaw_tolerance: float = 0.14   # |heading error| that still closes the endstop, rad
    dictionary: str = "DICT_APRILTAG_36h11"  # cv2.aruco dictionary the markers are printed from
    face_width: float = 0.40              # width of the station's front across its face (y), m
    depth: float = 0.20                   # how far the station's body reaches behind its face, m
    height: float = 0.30                  # top of the station's body above the floor, m
    wall_gap: Optional[float] = None      # face to the wall behind it, m; None = free-standing

    def marker(self, marker_id: int) -> Optional[StationMarker]:
        for m in self.markers:
            if m.id == marker_id:
                return m
        return None

    @property
    def centre_marker(self) -> StationMarker:
        return self.marker(self.centre_marker_id)

    @property
    def marker_ids(self) -> Tuple[int, ...]:
        return tuple(m.id for m in self.markers)

    def approach_pose(self) -> Pose2D:
        """Approach point in the map, heading toward the station (what leela_dock's x, y, a are)."""
        return self.pose.compose(Pose2D(self.approach_distance, 0.0, math.pi))

    def mating_pose(self, robot_connector_x: float) -> Pose2D:
        """base_link in the station frame at contact, for a robot whose plates are at
        ``robot_connector_x`` (m, ahead of base_link)."""
        return Pose2D(self.connector_offset + robot_connector_x, 0.0, math.pi)

    def wall_pose(self) -> Optional[Pose2D]:
        """The wall behind the station, in the map: a point on it behind the centre marker, x
        its normal into the room (the station's x); None for a free-standing station."""
        if self.wall_gap is None:
            return None
        return self.pose.compose(Pose2D(-self.wall_gap, 0.0, 0.0))

    def body(self) -> Tuple[float, float, float, float]:
        """The station's body in the station frame: (x_min, x_max, y_min, y_max), m. From the
        back (``-depth``) to the face, or to the contact plates where they stand out of it."""
        half = self.face_width / 2.0
        return (-self.depth, max(0.0, self.connector_offset), -half, half)

    @staticmethod
    def from_dict(data: Mapping[str, Any], prefix: str = "stations[?].") -> "Station":
        known = ("name", "pose", "markers", "centre_marker_id", "marker_size", "approach_distance",
                 "target_distance", "connector_offset", "contact_lateral_tolerance",
                 "contact_yaw_tolerance", "dictionary", "face_width", "depth", "height", "wall_gap")
        if not isinstance(data, Mapping):
            raise ConfigError(prefix.rstrip("."), f"must be a mapping, got {data!r}")
        reject_unknown(data, known, prefix)
        name = read_string(data, "name", prefix=prefix)
        prefix = prefix.replace("?", name)
        pose_data = data.get("pose")
        if not isinstance(pose_data, Mapping):
            raise ConfigError(prefix + "pose", "must be a mapping {x, y, yaw}")
        reject_unknown(pose_data, ("x", "y", "yaw"), prefix + "pose.")
        pose = Pose2D(*(read_number(pose_data, k, prefix=prefix + "pose.") for k in ("x", "y", "yaw")))
        markers_data = data.get("markers")
        if not isinstance(markers_data, list) or not markers_data:
            raise ConfigError(prefix + "markers", "must be a non-empty list of {id, y, z}")
        markers = []
        for i, m in enumerate(markers_data):
            p = f"{prefix}markers[{i}]."
            if not isinstance(m, Mapping):
                raise ConfigError(p.rstrip("."), "must be a mapping {id, y, z}")
            reject_unknown(m, ("id", "y", "z"), p)
            markers.append(StationMarker(read_number(m, "id", prefix=p, integer=True, minimum=0),
                                         read_number(m, "y", prefix=p),
                                         read_number(m, "z", prefix=p, minimum=0.0)))
        ids = [m.id for m in markers]
        if len(set(ids)) != len(ids):
            raise ConfigError(prefix + "markers", f"marker ids must be unique, got {ids}")
        centre = read_number(data, "centre_marker_id", prefix=prefix, integer=True)
        if centre not in ids:
            raise ConfigError(prefix + "centre_marker_id", f"must be one of the marker ids {ids}, got {centre}")
        station = Station(
            name=name, pose=pose, markers=tuple(markers), centre_marker_id=centre,
            marker_size=read_number(data, "marker_size", prefix=prefix, minimum=0.0, strict_minimum=True),
            approach_distance=read_number(data, "approach_distance", prefix=prefix, minimum=0.0, strict_minimum=True),
            target_distance=read_number(data, "target_distance", prefix=prefix, minimum=0.0, strict_minimum=True),
            connector_offset=read_number(data, "connector_offset", 0.0, prefix=prefix),
            contact_lateral_tolerance=read_number(data, "contact_lateral_tolerance", 0.025, prefix=prefix,
                                                  minimum=0.0, strict_minimum=True),
            contact_yaw_tolerance=read_number(data, "contact_yaw_tolerance", 0.14, prefix=prefix,
                                              minimum=0.0, strict_minimum=True),
            dictionary=read_string(data, "dictionary", "DICT_APRILTAG_36h11", prefix=prefix),
            face_width=read_number(data, "face_width", 0.40, prefix=prefix, minimum=0.0,
                                   strict_minimum=True),
            depth=read_number(data, "depth", 0.20, prefix=prefix, minimum=0.0, strict_minimum=True),
            height=read_number(data, "height", 0.30, prefix=prefix, minimum=0.0, strict_minimum=True),
            wall_gap=(None if data.get("wall_gap") is None
                      else read_number(data, "wall_gap", prefix=prefix, minimum=0.0)),
        )
        if station.wall_gap is not None and station.wall_gap < station.depth:
            raise ConfigError(prefix + "wall_gap",
                              f"must be >= depth ({station.depth}): the body stands in front of "
                              f"the wall; null for a free-standing station, got {station.wall_gap}")
        if not station.dictionary.startswith("DICT_"):
            raise ConfigError(prefix + "dictionary", "must name a cv2.aruco predefined dictionary "
                              f"such as DICT_APRILTAG_36h11, got {station.dictionary!r}")
        if station.target_distance >= station.approach_distance:
            raise ConfigError(prefix + "target_distance",
                              f"must be < approach_distance ({station.approach_distance}), "
                              f"got {station.target_distance}")
        return station


class PerStation:
    """Values computed once per Station object (Stations are frozen, so a value computed from
    one stays right), by ``compute(station, *extra)``; at most ``size`` kept."""

    def __init__(self, compute, size: int = 256):
        self.compute = compute
        self.size = size
        self._known: Dict[tuple, Tuple[Any, Any]] = {}

    def __call__(self, station: "Station", *extra):
        key = (id(station),) + extra
        known = self._known.get(key)
        if known is None or known[0] is not station:      # an id reused by a new object
            if len(self._known) > self.size:
                self._known.clear()
            known = self._known[key] = (station, self.compute(station, *extra))
        return known[1]


# Two stations' bodies (or faces) nearer than this (m) touch.
TOUCH_TOLERANCE = 1e-6


def _outline(station: Station, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """(4, 2) map corners of the station-frame rectangle [x0, x1] x [y0, y1] (a segment if flat)."""
    return np.array([station.pose.transform_point(x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))])


def body_corners(station: Station) -> np.ndarray:
    """(4, 2) map corners of the station's body (``Station.body()``)."""
    return _outline(station, *station.body())


def _separation(a: np.ndarray, b: np.ndarray, axes: Iterable[np.ndarray]) -> float:
    """The widest gap (m) between the projections of the point sets ``a`` and ``b`` on ``axes``
    (separating axes): > 0 when the convex shapes are apart, <= 0 when they overlap or touch."""
    gap = -math.inf
    for axis in axes:
        pa, pb = a @ axis, b @ axis
        gap = max(gap, pb.min() - pa.max(), pa.min() - pb.max())
    return gap


def check_apart(a: Station, b: Station) -> None:
    """ConfigError naming both stations when their faces overlap or their bodies (``body``)
    overlap or touch (closer than TOUCH_TOLERANCE)."""
    # A rectangle's edge normals, which for a face (a segment) are its normal and its direction.
    axes = [np.array(v) for s in (a, b) for v in ((math.cos(s.pose.yaw), math.sin(s.pose.yaw)),
                                                  (-math.sin(s.pose.yaw), math.cos(s.pose.yaw)))]
    faces = [_outline(s, 0.0, 0.0, -s.face_width / 2.0, s.face_width / 2.0) for s in (a, b)]
    if _separation(faces[0], faces[1], axes) <= TOUCH_TOLERANCE:
        raise ConfigError(f"stations.{b.name}.pose", f"puts the face of station '{b.name}' onto "
                          f"the face of station '{a.name}' (they overlap or touch)")
    if _separation(body_corners(a), body_corners(b), axes) <= TOUCH_TOLERANCE:
        raise ConfigError(f"stations.{b.name}.pose", f"puts the body of station '{b.name}' onto "
                          f"the body of station '{a.name}' (they overlap or touch)")


class StationDatabase:
    """All configured stations; marker ids are unique across stations, and no two stations'
    bodies overlap or touch (``check_apart``)."""

    def __init__(self, stations: Iterable[Station]):
        self.stations: Tuple[Station, ...] = tuple(stations)
        if not self.stations:
            raise ConfigError("stations", "must list at least one station")
        self._by_name: Dict[str, Station] = {}
        self._by_marker: Dict[int, Station] = {}
        for s in self.stations:
            if s.name in self._by_name:
                raise ConfigError("stations", f"station name '{s.name}' is used twice")
            self._by_name[s.name] = s
            for m in s.markers:
                if m.id in self._by_marker:
                    raise ConfigError(f"stations.{s.name}.markers",
                                      f"marker id {m.id} is also used by station "
                                      f"'{self._by_marker[m.id].name}'")
                self._by_marker[m.id] = s
        for i, s in enumerate(self.stations):
            for other in self.stations[:i]:
                check_apart(other, s)

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> "StationDatabase":
        """Parse ``{stations: [...]}`` as in config/stations.yaml."""
        if not isinstance(data, Mapping) or not isinstance(data.get("stations"), list):
            raise ConfigError("stations", "must be a list of stations")
        return StationDatabase(Station.from_dict(s) for s in data["stations"])

    @staticmethod
    def from_yaml_file(path: str) -> "StationDatabase":
        import yaml  # PyYAML ships with ROS; imported here so the core loads without it
        with open(path) as f:
            return StationDatabase.from_dict(yaml.safe_load(f))

    def get(self, name: str) -> Station:
        try:
            return self._by_name[name]
        except KeyError:
            raise ConfigError("station", f"no station named '{name}' (have {sorted(self._by_name)})")

    def by_marker_id(self, marker_id: int) -> Optional[Station]:
        return self._by_marker.get(marker_id)

    def moved(self, offsets: Mapping[str, Pose2D]) -> "StationDatabase":
        """This database with each station named in ``offsets`` moved by its offset (a pose in
        that station's own frame): the world after someone bumped a station. ConfigError for an
        unknown name, or stations that then overlap."""
        for name in offsets:
            self.get(name)
        return StationDatabase(replace(s, pose=s.pose.compose(offsets[s.name])) if s.name in offsets else s
                               for s in self.stations)

    def __iter__(self):
        return iter(self.stations)

    def __len__(self):
        return len(self.stations)


class ConnectorAlignment(NamedTuple):
    """The robot's plates relative to a station's plates (station frame, SI units)."""

    distance_m: float      # along the normal: robot plates minus station face (> 0 in front)
    lateral_m: float       # robot plates off the station normal (station y, + to the left)
    yaw_error_rad: float   # robot heading minus facing the station (pi), wrapped to [-pi, pi)


def connector_alignment(station: Station, map_T_base: Pose2D,
                        robot_connector_x: float) -> ConnectorAlignment:
    """Where the robot's plates are with respect to ``station``'s, for a ground-truth pose."""
    station_T_base = map_T_base.relative_to(station.pose)
    px, py = station_T_base.transform_point(robot_connector_x, 0.0)
    return ConnectorAlignment(px - station.connector_offset, py,
                              wrap_angle(station_T_base.yaw - math.pi))
