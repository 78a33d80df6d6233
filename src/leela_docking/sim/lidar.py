"""A simulated 2D lidar like Leela's RPLidar A1 (SPEC 6: the simulation stands in for Stage).

The world is a set of line segments in the map (metres): the walls of the room (``room.Room``,
config/rooms.yaml), one box
per charging station (its body, ``Station.body()``: the front side in the marker face, the station
frame's x = 0 plane, ``face_width`` wide and ``depth`` deep behind it, as config/stations.yaml
gives each station), extra boxes from the parameters and boxes or polylines added and removed at
run time by name (a person's legs in a test).

A scan is cast from the lidar's pose in the map (the robot's ground truth composed with the
lidar's mounting in base_link, ``LaserMount``) and returned as ``sensor_msgs/LaserScan`` would
carry it, in the lidar's own frame: ``n`` beams from angle_min = -pi to angle_max = +pi,
angle_increment = 2 pi / (n - 1), so the first and the last beam share a direction, as the
rplidar_ros driver publishes it. Like the A1, which delivers about 360 samples per turn at
irregular angles, ``n`` varies from scan to scan (``beams_min`` .. ``beams_max``) and each beam
is cast at its nominal angle plus a small random error (``angle_jitter_deg``), but is reported at
the nominal angle.

Readings (REP-117): the range to the nearest segment plus gaussian noise (sigma = ``range_noise``
+ ``range_noise_fraction`` * range); +inf when nothing is hit within ``range_max``, for a random
dropout (``dropout``) and, with probability ``grazing_dropout``, for a beam meeting its surface
more than ``grazing_angle_deg`` from the normal (little light comes back); -inf for a surface
nearer than ``range_min``. Segments are infinitely tall and thin: the scan plane sees all of
them, and the robot body, below the lidar, is not in the world.

Vectorised numpy, no rospy: one scan of 360 beams against ~30 segments takes ~0.1 ms.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from ..core.config import at_least, in_range, non_negative, positive, probability
from ..core.errors import ConfigError
from ..core.geometry import Pose2D, Transform3D
from ..core.robot_model import frame_transform, rotation_from_rpy
from ..core.room import ROOM_HOME, Room, load_room
from ..core.station import Station, body_home

INF = float("inf")


@dataclass
class LidarParams:
    """Sensor model of the simulated lidar and fixed extra obstacles (SI units; degrees where
    named). The room's walls are the room's (config/rooms.yaml), the stations' boxes their
    bodies (config/stations.yaml). Defaults are written to config/simulation.yaml
    (``leela_simulator/lidar``) from here."""

    # The simulated RPLidar A1 on /scan (sensor_msgs/LaserScan, REP-117 readings): angle_min -pi,
    # angle_max pi, 355..362 beams a scan, each cast a little off its nominal angle. It sees the
    # room's walls (config/rooms.yaml), one box per station (its body in config/stations.yaml,
    # face_width x depth; the front side = the marker face) and the obstacles below or on
    # /simulator/obstacles (visualization_msgs/Marker, at run time). The robot's body is below the
    # scan plane and not in the world. The obstacles are sensed only: they do not stop the robot
    # (the walls and the stations' bodies do: world).
    beams_min: int = 355                # 1, fewest beams of a scan (the A1: about 360 a turn)
    beams_max: int = 362                # 1, most beams of a scan (drawn uniformly per scan)
    angle_jitter_deg: float = 0.1       # deg, sigma of each beam's true angle off its nominal one
    range_min: float = 0.15             # m, nearer surfaces read -inf (REP-117: too close)
    range_max: float = 12.0             # m, nothing hit within it reads +inf
    range_noise: float = 0.001          # m, sigma of the range noise at 0 m ...
    range_noise_fraction: float = 0.005  # 1, ... plus this fraction of the range (A1: ~1 % accuracy)
    dropout: float = 0.01               # 1, probability of a missing reading (+inf) per beam
    grazing_angle_deg: float = 80.0     # deg, incidence from the surface normal beyond which ...
    grazing_dropout: float = 0.5        # 1, ... a reading drops out with this probability
    # Extra fixed boxes in the map: [[x, y, yaw, length, width], ...] (m, m, rad, m, m).
    obstacles: List[List[float]] = field(default_factory=list)


def _boxes(v):
    if not isinstance(v, list):
        return "must be a list of [x, y, yaw, length, width]"
    for i, box in enumerate(v):
        if (not isinstance(box, (list, tuple)) or len(box) != 5
                or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                           and math.isfinite(c) for c in box)):
            return f"entry {i} must be [x, y, yaw, length, width] (5 finite numbers)"
        if not (box[3] > 0 and box[4] > 0):
            return f"entry {i}: length and width must be > 0"
    return None


LIDAR_CHECKS = {
    "beams_min": at_least(2),
    "beams_max": positive,
    "angle_jitter_deg": non_negative,
    "range_min": non_negative,
    "range_max": positive,
    "range_noise": non_negative,
    "range_noise_fraction": non_negative,
    "dropout": probability,
    "grazing_angle_deg": in_range(0, 90, low_open=True),
    "grazing_dropout": probability,
    "obstacles": _boxes,
}


def check_lidar_params(p: LidarParams, prefix: str = "") -> None:
    """The checks across fields (ConfigError naming the parameter)."""
    if p.beams_max < p.beams_min:
        raise ConfigError(prefix + "beams_max", f"must be >= beams_min {p.beams_min}, got {p.beams_max}")
    if not p.range_max > p.range_min:
        raise ConfigError(prefix + "range_max", f"must be > range_min {p.range_min}, got {p.range_max}")


# -- world ---------------------------------------------------------------------------------------
def polyline_segments(points: Sequence[Tuple[float, float]], closed: bool = False) -> np.ndarray:
    """Segments (k, 4) [x1, y1, x2, y2] joining ``points`` in order (and back, if ``closed``)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros((0, 4))
    ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
    starts = pts if closed else pts[:-1]
    return np.hstack([starts, ends])


def box_segments(pose: Pose2D, length: float, width: float) -> np.ndarray:
    """The 4 sides of a box centred at ``pose`` (map), ``length`` along its x, ``width`` along y."""
    hx, hy = length / 2.0, width / 2.0
    corners = [pose.transform_point(x, y) for x, y in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
    return polyline_segments(corners, closed=True)


def circle_segments(x: float, y: float, radius: float, sides: int = 12) -> np.ndarray:
    """A regular polygon of ``sides`` around (x, y) whose sides touch the circle (a leg)."""
    r = radius / math.cos(math.pi / sides)   # circumscribed: the polygon contains the circle
    a = np.arange(sides) * 2.0 * math.pi / sides
    return polyline_segments(np.column_stack([x + r * np.cos(a), y + r * np.sin(a)]), closed=True)


def room_segments(min_x: float, max_x: float, min_y: float, max_y: float) -> np.ndarray:
    return polyline_segments([(min_x, min_y), (max_x, min_y), (max_x, max_y), (min_x, max_y)],
                             closed=True)


def station_segments(station_pose: Pose2D, width: float, depth: float) -> np.ndarray:
    """The station's box: its front side in the face plane (station x = 0), ``depth`` behind."""
    return box_segments(station_pose.compose(Pose2D(-depth / 2.0, 0.0, 0.0)), depth, width)


def body_segments(station: Station) -> np.ndarray:
    """The 4 sides of ``station``'s body (``Station.body()``: face_width x depth, out to its
    contact plates where they stand out of the face) in the map."""
    x0, x1, y0, y1 = station.body()
    return box_segments(station.pose.compose(Pose2D((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0)),
                        x1 - x0, y1 - y0)


# The body of a station given by its pose alone: Station's defaults.
DEFAULT_FACE_WIDTH = Station.__dataclass_fields__["face_width"].default
DEFAULT_DEPTH = Station.__dataclass_fields__["depth"].default

# Former parameters of leela_simulator/lidar, and where their values live now.
LIDAR_MOVED = {"station_width": body_home("face_width"), "station_depth": body_home("depth"),
               "room_min_x": ROOM_HOME, "room_max_x": ROOM_HOME, "room_min_y": ROOM_HOME,
               "room_max_y": ROOM_HOME}


class SegmentGeometry:
    """Segments (M, 4: x0, y0, x1, y1, map, m) with what every cast and distance needs of them
    computed once, as the rows of one (6, M) array: their starts ``x0``, ``y0``, direction
    vectors ``ex``, ``ey``, squared lengths (1 where a segment is a point) and lengths."""

    __slots__ = ("cols",)

    def __init__(self, cols: np.ndarray):
        self.cols = cols

    @staticmethod
    def of(segments: np.ndarray) -> "SegmentGeometry":
        segments = np.asarray(segments, dtype=float).reshape(-1, 4)
        ex, ey = segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]
        length2 = ex * ex + ey * ey
        return SegmentGeometry(np.array([segments[:, 0], segments[:, 1], ex, ey,
                                         np.where(length2 > 0.0, length2, 1.0), np.hypot(ex, ey)]))

    def __len__(self) -> int:
        return self.cols.shape[1]

    def select(self, keep: np.ndarray) -> "SegmentGeometry":
        """The segments where ``keep`` (a boolean mask) is True."""
        return SegmentGeometry(self.cols[:, keep])

    def distance(self, point: Sequence[float]) -> np.ndarray:
        """Distance (m) from ``point`` (x, y) to each segment."""
        start_x, start_y, ex, ey, length2, _ = self.cols
        x0, y0 = start_x - point[0], start_y - point[1]
        u = np.clip(-(x0 * ex + y0 * ey) / length2, 0.0, 1.0)
        return np.hypot(x0 + u * ex, y0 + u * ey)

    def cast(self, origin: Sequence[float], angles: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """``cast`` against these segments."""
        angles = np.asarray(angles, dtype=float)
        n, m = len(angles), len(self)
        if m == 0:
            return np.full(angles.shape, INF), np.zeros(angles.shape)
        # Segments along axis 0 (M, 1), rays along axis 1 (1, N): numpy is fastest this way round.
        cols = self.cols[:, :, None]
        ex, ey = cols[2], cols[3]
        c, s = np.cos(angles)[None, :], np.sin(angles)[None, :]           # ray directions
        px, py = cols[0] - origin[0], cols[1] - origin[1]                  # segment starts
        # origin + t d = start + u e: t = (w x e) / (d x e), u = (w x d) / (d x e), w = start - origin.
        denom = c * ey - s * ex                                            # (M, N)
        with np.errstate(divide="ignore", invalid="ignore"):
            # A ray parallel to a segment (denom 0) gets an infinite or NaN u: never a hit.
            t = (px * ey - py * ex) / denom
            u = (px * s - py * c) / denom
            t[~((t > 0.0) & (u >= 0.0) & (u <= 1.0))] = INF
        if m == 1:
            nearest = np.zeros(n, dtype=np.intp)
            ranges = t[0]
        else:
            nearest = t.argmin(axis=0)
            ranges = t[nearest, np.arange(n)]
        cos_incidence = np.abs(denom[nearest, np.arange(n)]) / self.cols[5][nearest]
        cos_incidence[~np.isfinite(ranges)] = 0.0
        return ranges, cos_incidence


class LidarWorld:
    """Fixed segments plus named run-time obstacles, all in the map (m)."""

    def __init__(self, fixed: np.ndarray):
        self.fixed = np.asarray(fixed, dtype=float).reshape(-1, 4)
        self.dynamic: Dict[str, np.ndarray] = {}
        self._all: Optional[SegmentGeometry] = None
        self._near: Dict[Tuple[int, int, float], SegmentGeometry] = {}   # ``near``'s, for _all

    @staticmethod
    def from_params(p: LidarParams, stations: Iterable[Union[Station, Pose2D]],
                    room: Optional[Room] = None) -> "LidarWorld":
        """The walls of ``room`` (default: the first room of config/rooms.yaml), a box per
        station and ``p``'s obstacles. ``stations`` are Stations (each its own body) or bare map
        poses (a body of Station's default size)."""
        room = room if room is not None else load_room()
        parts = [room_segments(room.min_x, room.max_x, room.min_y, room.max_y)]
        parts += [body_segments(s) if isinstance(s, Station)
                  else station_segments(Pose2D(*s), DEFAULT_FACE_WIDTH, DEFAULT_DEPTH) for s in stations]
        parts += [box_segments(Pose2D(b[0], b[1], b[2]), b[3], b[4]) for b in p.obstacles]
        return LidarWorld(np.vstack(parts))

    def set_obstacle(self, name: str, segments: np.ndarray) -> None:
        """Add (or replace) the run-time obstacle ``name``."""
        self.dynamic[name] = np.asarray(segments, dtype=float).reshape(-1, 4)
        self._all = None

    def remove_obstacle(self, name: str) -> bool:
        """Remove ``name``; False when there was none of that name."""
        self._all = None
        return self.dynamic.pop(name, None) is not None

    def clear_obstacles(self) -> None:
        self.dynamic.clear()
        self._all = None

    NEAR_CELL = 0.05    # m, the grid of ``near``'s cache

    @property
    def geometry(self) -> SegmentGeometry:
        """All segments (fixed and run-time) with their precomputed geometry."""
        if self._all is None:
            self._all = SegmentGeometry.of(self.segments)
            self._near.clear()
        return self._all

    def near(self, x: float, y: float, horizon: float) -> SegmentGeometry:
        """The segments within ``horizon`` (m) of (x, y), and possibly a few a little farther
        (within ``horizon`` of some point of the same ``NEAR_CELL`` square): cached per square.
        A cast against them gives the same ranges within ``horizon`` as one against all."""
        geometry = self.geometry
        cell = self.NEAR_CELL
        key = (math.floor(x / cell), math.floor(y / cell), horizon)
        found = self._near.get(key)
        if found is None:
            if len(self._near) > 4096:
                self._near.clear()
            centre = ((key[0] + 0.5) * cell, (key[1] + 0.5) * cell)
            found = self._near[key] = geometry.select(
                geometry.distance(centre) <= horizon + cell * math.sqrt(0.5) + 1e-9)
        return found

    @property
    def segments(self) -> np.ndarray:
        return np.vstack([self.fixed] + list(self.dynamic.values()))


def segment_distance(point: Sequence[float], segments: np.ndarray) -> np.ndarray:
    """Distance (m) from ``point`` (x, y) to each segment (M, 4: x0, y0, x1, y1)."""
    return SegmentGeometry.of(segments).distance(point)


def cast(origin: Sequence[float], angles: np.ndarray, segments: np.ndarray
         ) -> Tuple[np.ndarray, np.ndarray]:
    """Rays from ``origin`` (x, y) in the directions ``angles`` (rad, map) against ``segments``.

    Returns the distance to the nearest hit per ray (+inf: none) and the cosine of the incidence
    angle there (|ray . segment normal|; 0 where nothing is hit). A ray along a segment or
    starting on one does not hit it (t > 0 strictly).
    """
    return SegmentGeometry.of(segments).cast(origin, angles)


# -- the lidar's mounting ---------------------------------------------------------------------------
# base_T_laser from the URDF (robot_model: the robot's one geometry source).
mount_from_urdf = frame_transform


class LaserMount(NamedTuple):
    """base_T_laser, reduced to what a planar scan needs."""

    x: float
    y: float
    rotation: np.ndarray     # 3x3, the laser axes in base_link

    @staticmethod
    def from_transform(t: Transform3D) -> "LaserMount":
        return LaserMount(float(t.translation[0]), float(t.translation[1]), np.asarray(t.rotation))

    @staticmethod
    def planar(x: float = 0.0, y: float = 0.0, yaw: float = 0.0, upside_down: bool = False) -> "LaserMount":
        return LaserMount(x, y, rotation_from_rpy(math.pi if upside_down else 0.0, 0.0, yaw))

    def base_directions(self, laser_angles: np.ndarray) -> np.ndarray:
        """Directions (rad, base_link) of beams at ``laser_angles`` (rad, laser frame), projected
        onto base_link's xy plane (a turned lidar adds its yaw, an upside-down one mirrors)."""
        r = self.rotation
        c, s = np.cos(laser_angles), np.sin(laser_angles)
        return np.arctan2(r[1, 0] * c + r[1, 1] * s, r[0, 0] * c + r[0, 1] * s)

    @property
    def tilt(self) -> float:
        """Angle (rad) between the laser's z axis and base_link's (0 level, pi upside down)."""
        return math.acos(max(-1.0, min(1.0, float(self.rotation[2, 2]))))


# -- the sensor -------------------------------------------------------------------------------------
class LidarScan(NamedTuple):
    """One scan, as sensor_msgs/LaserScan carries it (laser frame, rad, m)."""

    angle_min: float
    angle_max: float
    angle_increment: float
    ranges: np.ndarray
    intensities: np.ndarray
    range_min: float
    range_max: float


QUALITY = 47.0   # the A1's usual reading quality; 0 where there is no reading


class SimulatedLidar:
    """The sensor model; ``rng`` (numpy Generator) makes the noise, beam counts and dropouts."""

    def __init__(self, params: LidarParams, rng: np.random.Generator):
        self.p = params
        self.rng = rng

    def scan(self, world: LidarWorld, map_T_base: Pose2D, mount: LaserMount,
             beams: Optional[int] = None, horizon: Optional[float] = None) -> LidarScan:
        """One scan. ``horizon`` (m): surfaces farther than this from the lidar are left out of
        the cast (their beams read +inf), for a consumer that looks only nearer (lidarSafety's
        zones): the random draws, and every reading within ``horizon``, stay the same."""
        p = self.p
        n = int(beams if beams is not None else self.rng.integers(p.beams_min, p.beams_max + 1))
        increment = 2.0 * math.pi / (n - 1)
        jitter = self.rng.normal(0.0, math.radians(p.angle_jitter_deg), n) if p.angle_jitter_deg > 0 else 0.0
        ox, oy = map_T_base.transform_point(mount.x, mount.y)
        segments = world.geometry
        if horizon is not None:
            segments = world.near(ox, oy, horizon)
            if len(segments) == 0:
                # Nothing within reach: every reading is +inf whatever the noise. The same random
                # draws as below are made, so that the next scans stay the same.
                self.rng.normal(0.0, 1.0, n)
                self.rng.random(n)
                self.rng.random(n)
                return LidarScan(-math.pi, math.pi, increment, np.full(n, INF), np.zeros(n),
                                 p.range_min, p.range_max)
        true_angles = -math.pi + increment * np.arange(n) + jitter
        directions = map_T_base.yaw + mount.base_directions(true_angles)
        true_ranges, cos_incidence = segments.cast((ox, oy), directions)
        if horizon is not None:
            true_ranges[true_ranges > horizon] = INF      # a far part of a near wall: left out too
        sigma = p.range_noise + p.range_noise_fraction * np.where(np.isfinite(true_ranges),
                                                                   true_ranges, 0.0)
        noise = self.rng.normal(0.0, 1.0, n) * sigma
        draw = self.rng.random(n)
        grazing = cos_incidence < math.cos(math.radians(p.grazing_angle_deg))
        dropped = (draw < p.dropout) | (grazing & (self.rng.random(n) < p.grazing_dropout))
        with np.errstate(invalid="ignore"):
            ranges = np.maximum(true_ranges + noise, p.range_min)
        ranges = np.where((true_ranges > p.range_max) | dropped, INF, ranges)
        ranges = np.where(true_ranges < p.range_min, -INF, ranges)
        intensities = np.where(np.isfinite(ranges), QUALITY, 0.0)
        return LidarScan(-math.pi, math.pi, increment, ranges, intensities, p.range_min, p.range_max)
