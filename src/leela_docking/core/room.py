"""The simulated room: its walls and the test loop's far points, one description for every reader.

config/rooms.yaml lists the rooms (map frame, metres, radians): each an axis-parallel rectangle of
walls and, per station, the far points the dock -> charge -> undock loop starts from (thesis 8.3,
Fig 8.4). The simulated lidar casts its scans against these walls, the rendered camera paints
them, config/map/room301.pgm is drawn from them (``occupancy_grid``, ``python3 -m
leela_docking.core.room``), the test loop takes its far points from them and the verifier can read all
of it with ``load_room``.

The stations stand in the room where config/stations.yaml puts them; ``check_room`` holds the two
descriptions together: every station's body inside the walls, a station with a ``wall_gap`` backed
by one of the room's walls exactly there, a free-standing one clear of every wall, and every far
point inside the room and named for a known station.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .config import package_file, read_number, read_string, reject_unknown
from .errors import ConfigError
from .geometry import Pose2D, wrap_angle
from .station import Station, body_corners

# A wall-backed station's wall and the room's may differ by this much (m, rad): measuring slack.
WALL_TOLERANCE = 0.01
ANGLE_TOLERANCE = 1e-3
# A free-standing station whose rear is nearer a wall than this stands against it (m).
FREE_STANDING_CLEARANCE = 0.05

# What a parameter that used to hold the room's walls is told (config.reject_moved).
ROOM_HOME = "the simulated room's walls are in config/rooms.yaml (walls: min_x, max_x, min_y, max_y)"


def default_rooms_file() -> str:
    """config/rooms.yaml of the package."""
    return package_file("config", "rooms.yaml")


@dataclass(frozen=True)
class Room:
    """A rectangular room in the map (m): walls at x = min_x, max_x and y = min_y, max_y."""

    name: str
    min_x: float
    max_x: float
    min_y: float
    max_y: float
    # station name -> far points (map poses), the first the single-run one
    far_points: Mapping[str, Tuple[Pose2D, ...]] = field(default_factory=dict)

    def walls(self) -> Tuple[Pose2D, ...]:
        """Each wall as a pose in the map: a point on it (a corner), x its normal into the room.
        Order: min_x, max_x, min_y, max_y."""
        return (Pose2D(self.min_x, self.min_y, 0.0), Pose2D(self.max_x, self.max_y, math.pi),
                Pose2D(self.max_x, self.min_y, math.pi / 2), Pose2D(self.min_x, self.max_y, -math.pi / 2))

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the nearest wall; negative outside the room."""
        return min(x - self.min_x, self.max_x - x, y - self.min_y, self.max_y - y)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return self.clearance(x, y) >= margin

    def far_points_of(self, station: str) -> Tuple[Pose2D, ...]:
        """The far points of ``station``; ConfigError when the room has none for it."""
        if station not in self.far_points:
            raise ConfigError(f"rooms.{self.name}.far_points",
                              f"has none for station '{station}' (has {sorted(self.far_points)})")
        return self.far_points[station]

    @staticmethod
    def from_dict(data: Mapping[str, Any], prefix: str = "rooms[?].") -> "Room":
        if not isinstance(data, Mapping):
            raise ConfigError(prefix.rstrip("."), f"must be a mapping, got {data!r}")
        name = read_string(data, "name", prefix=prefix)
        prefix = prefix.replace("?", name)
        reject_unknown(data, ("name", "walls", "far_points"), prefix)
        walls = data.get("walls")
        if not isinstance(walls, Mapping):
            raise ConfigError(prefix + "walls", "must be a mapping {min_x, max_x, min_y, max_y}")
        reject_unknown(walls, ("min_x", "max_x", "min_y", "max_y"), prefix + "walls.")
        w = {k: read_number(walls, k, prefix=prefix + "walls.") for k in ("min_x", "max_x", "min_y", "max_y")}
        for axis in ("x", "y"):
            if not w[f"max_{axis}"] > w[f"min_{axis}"]:
                raise ConfigError(prefix + f"walls.max_{axis}",
                                  f"must be > min_{axis} ({w[f'min_{axis}']}), got {w[f'max_{axis}']}")
        far_data = data.get("far_points", {}) or {}
        if not isinstance(far_data, Mapping):
            raise ConfigError(prefix + "far_points", "must map station names to lists of [x, y, yaw]")
        far: Dict[str, Tuple[Pose2D, ...]] = {}
        for station, points in far_data.items():
            p = f"{prefix}far_points.{station}"
            if not isinstance(points, list) or not points:
                raise ConfigError(p, f"must be a non-empty list of [x, y, yaw], got {points!r}")
            poses: List[Pose2D] = []
            for i, point in enumerate(points):
                if (not isinstance(point, list) or len(point) != 3
                        or not all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                   and math.isfinite(c) for c in point)):
                    raise ConfigError(f"{p}[{i}]", f"must be [x, y, yaw] (3 finite numbers), got {point!r}")
                poses.append(Pose2D(*(float(c) for c in point)))
            far[str(station)] = tuple(poses)
        room = Room(name, w["min_x"], w["max_x"], w["min_y"], w["max_y"], far)
        for station, poses in far.items():
            for i, pose in enumerate(poses):
                if not room.contains(pose.x, pose.y):
                    raise ConfigError(f"{prefix}far_points.{station}[{i}]",
                                      f"({pose.x}, {pose.y}) is outside the room's walls")
        return room


def load_rooms(path: Optional[str] = None) -> Dict[str, Room]:
    """The rooms of ``path`` (default config/rooms.yaml) by name, in the file's order. Read
    again only when the file changes (a simulator is built per run: thousands in a verification)."""
    path = os.path.abspath(path or default_rooms_file())
    # A copy of each far-point table: a caller that edits one does not edit the cache.
    return {name: replace(room, far_points=dict(room.far_points))
            for name, room in _read_rooms(path, os.stat(path).st_mtime_ns)}


@functools.lru_cache(maxsize=8)
def _read_rooms(path: str, _mtime_ns: int) -> Tuple[Tuple[str, Room], ...]:
    import yaml  # PyYAML ships with ROS; imported here so the module loads without it
    with open(path) as f:
        data = yaml.safe_load(f)
    if not isinstance(data, Mapping) or not isinstance(data.get("rooms"), list) or not data["rooms"]:
        raise ConfigError("rooms", f"{path}: must be a non-empty list of rooms")
    rooms: Dict[str, Room] = {}
    for entry in data["rooms"]:
        room = Room.from_dict(entry)
        if room.name in rooms:
            raise ConfigError("rooms", f"room name '{room.name}' is used twice")
        rooms[room.name] = room
    return tuple(rooms.items())


def load_room(name: Optional[str] = None, path: Optional[str] = None) -> Room:
    """The room ``name`` of ``path`` (defaults: the first room of config/rooms.yaml)."""
    rooms = load_rooms(path)
    if not name:
        return next(iter(rooms.values()))
    if name not in rooms:
        raise ConfigError("room", f"no room named '{name}' (have {sorted(rooms)})")
    return rooms[name]


def _wall_behind(room: Room, station: Station) -> Tuple[Optional[Pose2D], float]:
    """The room's wall parallel to the station's face and behind it, and its distance from the
    face (m); (None, inf) when no wall is parallel to the face."""
    best, gap = None, math.inf
    for wall in room.walls():
        if abs(wrap_angle(wall.yaw - station.pose.yaw)) > ANGLE_TOLERANCE:
            continue
        # Distance along the station normal from the wall up to the face.
        d = (station.pose.x - wall.x) * math.cos(wall.yaw) + (station.pose.y - wall.y) * math.sin(wall.yaw)
        if 0.0 <= d < gap:
            best, gap = wall, d
    return best, gap


def check_room(room: Room, stations: Iterable[Station]) -> None:
    """ConfigError naming the station field or room entry where the room and the stations
    disagree (see the module docstring)."""
    stations = tuple(stations)
    names = {s.name for s in stations}
    for station in stations:
        prefix = f"stations.{station.name}."
        for x, y in body_corners(station):
            if not room.contains(x, y):
                raise ConfigError(prefix + "pose", f"puts the station's body at ({x:.3f}, {y:.3f}), "
                                  f"outside room {room.name}'s walls")
        wall, gap = _wall_behind(room, station)
        if station.wall_gap is not None:
            if wall is None or abs(gap - station.wall_gap) > WALL_TOLERANCE:
                where = f"{gap:.3f} m behind the face" if wall is not None else "not parallel to its face"
                raise ConfigError(prefix + "wall_gap", f"is {station.wall_gap} m, but room "
                                  f"{room.name}'s wall behind the station is {where}")
        elif wall is not None and gap - station.depth < FREE_STANDING_CLEARANCE:
            raise ConfigError(prefix + "wall_gap", f"is null (free-standing), but room {room.name}'s "
                              f"wall is {gap:.3f} m behind the face: give it wall_gap {gap:.3f}")
    for name in room.far_points:
        if name not in names:
            raise ConfigError(f"rooms.{room.name}.far_points.{name}",
                              f"names no station of the stations file (have {sorted(names)})")


# -- the map ---------------------------------------------------------------------------------------
FREE, UNKNOWN, OCCUPIED = 254, 205, 0     # map_server's trinary pgm values (negate: 0)


def occupancy_grid(room: Room, stations: Sequence[Station], resolution: float = 0.05,
                   margin: float = 0.3) -> Tuple[np.ndarray, Tuple[float, float]]:
    """The room as map_server's image: rows from the top (max y), uint8 FREE inside the walls,
    OCCUPIED on the walls (the ring of cells just outside the free area) and under every
    station's body, UNKNOWN outside; and the origin (x, y) of the lower-left pixel (m, map)."""
    ox, oy = room.min_x - margin, room.min_y - margin
    width = int(round((room.max_x - room.min_x + 2 * margin) / resolution))
    height = int(round((room.max_y - room.min_y + 2 * margin) / resolution))
    grid = np.full((height, width), UNKNOWN, np.uint8)       # grid[row from the bottom, col]
    eps = 1e-6
    c0 = int(math.floor((room.min_x - ox) / resolution - eps))   # the cell left of the wall line
    c1 = int(math.floor((room.max_x - ox) / resolution + eps))   # the cell right of it
    r0 = int(math.floor((room.min_y - oy) / resolution - eps))
    r1 = int(math.floor((room.max_y - oy) / resolution + eps))
    grid[r0:r1 + 1, c0:c1 + 1] = OCCUPIED
    grid[r0 + 1:r1, c0 + 1:c1] = FREE
    xs = ox + (np.arange(width) + 0.5) * resolution
    ys = oy + (np.arange(height) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    for station in stations:
        x0, x1, y0, y1 = station.body()
        inverse = station.pose.inverse()
        c, s = math.cos(inverse.yaw), math.sin(inverse.yaw)
        sx, sy = inverse.x + c * gx - s * gy, inverse.y + s * gx + c * gy   # cell centres, station frame
        half = resolution / 2.0 - eps       # every cell the body overlaps (not one it only touches)
        inside = (sx > x0 - half) & (sx < x1 + half) & (sy > y0 - half) & (sy < y1 + half)
        grid[inside] = OCCUPIED
    return grid[::-1].copy(), (ox, oy)


def map_files(room: Room, stations: Sequence[Station], name: str,
              resolution: float = 0.05, margin: float = 0.3) -> Tuple[bytes, str]:
    """The pgm (bytes) and the map_server yaml (text) of ``room`` with ``stations``; ``name``
    is the pgm's file name."""
    grid, (ox, oy) = occupancy_grid(room, stations, resolution, margin)
    header = (f"P5\n# {room.name}: the simulated room with its stations (config/rooms.yaml, "
              f"config/stations.yaml)\n{grid.shape[1]} {grid.shape[0]}\n255\n")
    pgm = header.encode("ascii") + grid.tobytes()
    yaml_text = (
        f"# Map of {room.name} for map_server (thesis 5.1.3: yaml + pgm), drawn by\n"
        f"# `python3 -m leela_docking.core.room --write-map` from the simulated room (config/rooms.yaml:\n"
        f"# walls x {room.min_x:g}..{room.max_x:g}, y {room.min_y:g}..{room.max_y:g} m) and the stations' bodies\n"
        f"# (config/stations.yaml); on the real robot replace it with a map made in the room (gmapping).\n"
        f"image: {name}\n"
        f"resolution: {resolution:g}          # m per pixel\n"
        f"origin: [{ox:.2f}, {oy:.2f}, 0.0]  # m, m, rad: the lower-left pixel in the map frame\n"
        f"negate: 0\n"
        f"occupied_thresh: 0.65\n"
        f"free_thresh: 0.196\n")
    return pgm, yaml_text


def main(argv=None) -> int:
    import argparse
    from .station import StationDatabase
    parser = argparse.ArgumentParser(description="Draw config/map/<room>.pgm and .yaml from "
                                     "config/rooms.yaml and config/stations.yaml.")
    parser.add_argument("--room", default="", help="room name (default: the first)")
    parser.add_argument("--rooms-file", default=default_rooms_file())
    parser.add_argument("--stations-file", default=package_file("config", "stations.yaml"))
    parser.add_argument("--out-dir", default=package_file("config", "map"))
    parser.add_argument("--write-map", action="store_true", help="write the files (else: compare)")
    args = parser.parse_args(argv)
    room = load_room(args.room, args.rooms_file)
    stations = tuple(StationDatabase.from_yaml_file(args.stations_file))
    check_room(room, stations)
    pgm, yaml_text = map_files(room, stations, room.name + ".pgm")
    paths = (os.path.join(args.out_dir, room.name + ".pgm"), os.path.join(args.out_dir, room.name + ".yaml"))
    if args.write_map:
        with open(paths[0], "wb") as f:
            f.write(pgm)
        with open(paths[1], "w") as f:
            f.write(yaml_text)
        print(f"room: wrote {paths[0]} and {paths[1]}")
        return 0
    same = all(os.path.exists(p) and open(p, "rb").read() == data
               for p, data in zip(paths, (pgm, yaml_text.encode())))
    print(f"room: {paths[0]} {'matches' if same else 'DIFFERS from'} the room description")
    return 0 if same else 1


if __name__ == "__main__":
    import sys
    sys.exit(main())
