"""Verification suites: the YAML files of config/verification/ and the runs drawn from them.

A suite file names its runs' distribution; ``draw_runs`` turns it into run configurations, one
self-contained dict per run (JSON-able, so a run is replayed from its record alone). Run ``i``
of a suite draws from ``SeedSequence([suite seed, i])``: the same suite file gives the same runs
whatever the number of workers, and run ``i`` is the same whether 20 or 2000 are drawn.

Suite file fields (every one checked; a missing or wrong one is named in a ``SuiteError``):

``name``             the suite's name (the run ids' prefix)
``description``      one line for the report
``mode``             ``dock``: one docking goal from the start pose (no move_base leg);
                     ``dock_retry``: as leela_dock after a first docking goal from the start pose
                     failed: up to ``attempts`` in all, each further one move_base to the approach
                     point, then a docking goal;
                     ``cycle``: the full cycle of leela_docking_testing from a far point
                     (move_base to the approach point, dock, charge, undock). A group may set
                     its own ``mode`` (dock, dock_retry or dock_undock in a dock suite;
                     ``dock_undock``: dock from the start, stand ``charge_time`` s, undock)
``attempts``         dock_retry: docking goals at most (leela_dock's ``attempts``, 5)
``runs``             default number of runs (``--runs`` overrides)
``seed``             the suite's seed
``charge_time``      s in the station between dock and undock (cycle mode)
``time_limits``      s of simulated time: ``navigation`` (a move_base goal), ``dock``, ``undock``
``groups``           list, each: ``name``, ``share`` (fraction of the runs), ``station`` and either
                     ``far_points`` (cycle: [x, y, yaw] map poses, one drawn per run; ``room``:
                     config/rooms.yaml's far points of the station, ``room_first``: its first) or
                     ``start`` (dock: a distribution in the station frame: ``distance`` m of
                     base_link from the station origin, ``bearing_deg`` off the face normal,
                     ``heading_deg`` off facing the station, ``facing_away`` the fraction of
                     starts turned by 180 deg, ``mirrored`` the fraction mirrored about the
                     normal (bearing and heading negated), ``clear_of_station`` true: redrawn
                     until clear of the docking station's own body too, ``clearance`` m from
                     base_link to the nearest wall or body at least (default: the robot's
                     turning radius)); optionally ``station_moved`` (dock modes: the world's
                     station stands off its stations file pose by ``dx``, ``dy`` m and
                     ``dyaw_deg``, distributions, in its own frame: a station bumped since the
                     file was written; the robot still reads the file)
``noise``            overrides of config/simulation.yaml: ``camera`` (fake_marker/camera),
                     ``motor`` (leela_simulator/motor), ``navigation`` (fake_move_base/navigation)
``faults``           ``sim.lockstep.FaultParams`` fields
``timing``           ``sim.lockstep.SensorTiming`` fields
``docking``          overrides of config/docking.yaml (the core's parameters)
``lidar``            overrides of config/lidar_safety.yaml (lidarSafety's parameters)

A distribution is a number (constant), ``{uniform: [low, high]}``, ``{normal: [mean, sigma]}``
or ``{choice: [a, b, ...]}``.
"""
from __future__ import annotations

import math
import os
from dataclasses import fields
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from ..core.geometry import Pose2D, wrap_angle
from ..sim.lockstep import FaultParams, SensorTiming

SUITE_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..",
                                          "config", "verification"))
MODES = ("dock", "dock_retry", "dock_undock", "cycle")
DOCK_MODES = ("dock", "dock_retry", "dock_undock")      # modes whose runs start from a drawn start pose
CAMERAS = ("fake", "rendered")
TOP_FIELDS = ("name", "description", "mode", "attempts", "runs", "seed", "charge_time", "time_limits",
              "groups", "noise", "faults", "timing", "docking", "lidar")
REQUIRED = ("name", "mode", "runs", "seed", "groups")
NOISE_SECTIONS = ("camera", "motor", "navigation")
TIME_LIMITS = {"navigation": 120.0, "dock": 240.0, "undock": 60.0}
MOVED_FIELDS = ("dx", "dy", "dyaw_deg")   # a group's station_moved: where the world's station stands
START_FIELDS = ("distance", "bearing_deg", "heading_deg", "facing_away", "mirrored", "clear_of_station",
                "clearance")


# A group's far points from config/rooms.yaml (the room's far points of its station): all of
# them, or the first (Station 1's B).
FROM_ROOM = ("room", "room_first")


def room_far_points(station: str, which: str, where: str) -> List[List[float]]:
    from ..core.errors import ConfigError
    from ..core.room import load_room
    try:
        points = [list(p) for p in load_room().far_points_of(station)]
    except ConfigError as error:
        raise SuiteError(where, str(error))
    return points[:1] if which == "room_first" else points


class SuiteError(ValueError):
    """A suite file (or a field of it) that cannot be used; the message names the field."""

    def __init__(self, where: str, problem: str):
        super().__init__(f"{where}: {problem}")
        self.where = where


def suite_path(name_or_path: str) -> str:
    """config/verification/<name>.yaml, or the path given."""
    if os.sep in name_or_path or name_or_path.endswith(".yaml"):
        return name_or_path
    return os.path.join(SUITE_DIR, name_or_path + ".yaml")


def available_suites() -> List[str]:
    return sorted(f[:-5] for f in os.listdir(SUITE_DIR) if f.endswith(".yaml"))


def _number(where: str, value, minimum: Optional[float] = None, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SuiteError(where, f"must be a finite number, got {value!r}")
    if integer and int(value) != value:
        raise SuiteError(where, f"must be an integer, got {value!r}")
    if minimum is not None and value < minimum:
        raise SuiteError(where, f"must be >= {minimum:g}, got {value!r}")
    return int(value) if integer else float(value)


def check_distribution(where: str, spec) -> None:
    """A number, {uniform: [lo, hi]}, {normal: [mean, sigma]} or {choice: [...]}."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        _number(where, spec)
        return
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise SuiteError(where, f"must be a number or one of {{uniform: [lo, hi]}}, {{normal: [mean, sigma]}}, "
                                f"{{choice: [...]}}; got {spec!r}")
    (kind, args), = spec.items()
    if kind in ("uniform", "normal"):
        if not isinstance(args, list) or len(args) != 2:
            raise SuiteError(f"{where}.{kind}", f"must be a list of two numbers, got {args!r}")
        a, b = (_number(f"{where}.{kind}[{i}]", v) for i, v in enumerate(args))
        if kind == "uniform" and b < a:
            raise SuiteError(f"{where}.uniform", f"high {b:g} is below low {a:g}")
        if kind == "normal" and b < 0:
            raise SuiteError(f"{where}.normal", f"sigma must be >= 0, got {b:g}")
    elif kind == "choice":
        if not isinstance(args, list) or not args:
            raise SuiteError(f"{where}.choice", f"must be a non-empty list, got {args!r}")
        for i, v in enumerate(args):
            _number(f"{where}.choice[{i}]", v)
    else:
        raise SuiteError(where, f"unknown distribution {kind!r} (uniform, normal, choice)")


def draw(spec, rng: np.random.Generator) -> float:
    """One value of a checked distribution."""
    if not isinstance(spec, Mapping):
        return float(spec)
    (kind, args), = spec.items()
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "normal":
        return float(rng.normal(args[0], args[1]))
    return float(args[int(rng.integers(len(args)))])


def _check_overrides(where: str, section, allowed: Sequence[str]) -> Dict[str, Any]:
    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise SuiteError(where, f"must be a mapping, got {section!r}")
    unknown = sorted(set(section) - set(allowed))
    if unknown:
        raise SuiteError(f"{where}.{unknown[0]}", f"is not a known field (known: {sorted(allowed)})")
    return dict(section)


def _pose(where: str, value) -> List[float]:
    if not isinstance(value, list) or len(value) != 3:
        raise SuiteError(where, f"must be [x, y, yaw] (m, m, rad), got {value!r}")
    return [_number(f"{where}[{i}]", v) for i, v in enumerate(value)]


def check_suite(data: Mapping[str, Any], source: str = "suite", stations=None) -> Dict[str, Any]:
    """The suite ``data`` checked and completed with defaults; SuiteError names what is wrong.
    ``stations`` (a StationDatabase) checks the station names too."""
    if not isinstance(data, Mapping):
        raise SuiteError(source, "must be a mapping of the suite's fields")
    for name in REQUIRED:
        if name not in data:
            raise SuiteError(f"{source}: {name}", "is missing")
    suite = dict(_check_overrides(source, data, TOP_FIELDS))
    if not isinstance(suite["name"], str) or not suite["name"]:
        raise SuiteError(f"{source}: name", f"must be a non-empty text, got {suite['name']!r}")
    if suite["mode"] not in MODES:
        raise SuiteError(f"{source}: mode", f"must be one of {list(MODES)}, got {suite['mode']!r}")
    suite["runs"] = _number(f"{source}: runs", suite["runs"], 1, integer=True)
    suite["seed"] = _number(f"{source}: seed", suite["seed"], 0, integer=True)
    suite["charge_time"] = _number(f"{source}: charge_time", suite.get("charge_time", 5.0), 0)
    suite["attempts"] = _number(f"{source}: attempts", suite.get("attempts", 5), 1, integer=True)
    suite.setdefault("description", "")
    limits = dict(TIME_LIMITS)
    limits.update(_check_overrides(f"{source}: time_limits", suite.get("time_limits"), TIME_LIMITS))
    suite["time_limits"] = {k: _number(f"{source}: time_limits.{k}", v, 1e-3) for k, v in limits.items()}
    noise = _check_overrides(f"{source}: noise", suite.get("noise"), NOISE_SECTIONS)
    suite["noise"] = {k: dict(_check_overrides(f"{source}: noise.{k}", noise.get(k), _noise_fields(k)))
                      for k in NOISE_SECTIONS}
    suite["faults"] = _check_overrides(f"{source}: faults", suite.get("faults"),
                                       [f.name for f in fields(FaultParams)])
    for k, v in suite["faults"].items():
        _number(f"{source}: faults.{k}", v, 0)
    suite["timing"] = _check_overrides(f"{source}: timing", suite.get("timing"),
                                       [f.name for f in fields(SensorTiming)])
    for k, v in suite["timing"].items():
        _number(f"{source}: timing.{k}", v, 0)
    suite["docking"] = dict(suite.get("docking") or {})
    from ..safety.zones import LidarSafetyParams
    suite["lidar"] = dict(_check_overrides(f"{source}: lidar", suite.get("lidar"),
                                           [f.name for f in fields(LidarSafetyParams)]))
    from ..core.errors import ConfigError
    try:
        LidarSafetyParams.from_params(suite["lidar"], "lidar.")
    except ConfigError as error:
        raise SuiteError(f"{source}: {error.name}", str(error)) from None
    groups = suite["groups"]
    if not isinstance(groups, list) or not groups:
        raise SuiteError(f"{source}: groups", "must be a non-empty list")
    checked = []
    for i, g in enumerate(groups):
        where = f"{source}: groups[{i}]"
        g = _check_overrides(where, g, ("name", "share", "station", "far_points", "start", "mode",
                                        "station_moved"))
        if "station_moved" in g:
            moved = _check_overrides(f"{where}.station_moved", g["station_moved"], MOVED_FIELDS)
            for name in MOVED_FIELDS:
                if name not in moved:
                    raise SuiteError(f"{where}.station_moved.{name}", "is missing")
                check_distribution(f"{where}.station_moved.{name}", moved[name])
            g["station_moved"] = moved
        g["mode"] = g.get("mode", suite["mode"])
        if g["mode"] not in MODES or (g["mode"] == "cycle") != (suite["mode"] == "cycle"):
            allowed = ["cycle"] if suite["mode"] == "cycle" else list(DOCK_MODES)
            raise SuiteError(f"{where}.mode", f"must be one of {allowed} in a {suite['mode']} suite, "
                                              f"got {g['mode']!r}")
        for name in ("name", "station"):
            if not isinstance(g.get(name), str) or not g.get(name):
                raise SuiteError(f"{where}.{name}", f"must be a non-empty text, got {g.get(name)!r}")
        if stations is not None:
            try:
                stations.get(g["station"])
            except Exception as error:
                raise SuiteError(f"{where}.station", str(error))
        g["share"] = _number(f"{where}.share", g.get("share", 1.0), 0)
        if suite["mode"] == "cycle":
            points = g.get("far_points")
            if points in FROM_ROOM:
                points = room_far_points(g["station"], points, f"{where}.far_points")
            if not isinstance(points, list) or not points:
                raise SuiteError(f"{where}.far_points", "must be a non-empty list of [x, y, yaw] or one of "
                                                        f"{list(FROM_ROOM)} (cycle mode)")
            g["far_points"] = [_pose(f"{where}.far_points[{j}]", p) for j, p in enumerate(points)]
        else:
            start = _check_overrides(f"{where}.start", g.get("start"), START_FIELDS)
            for name in ("distance", "bearing_deg", "heading_deg"):
                if name not in start:
                    raise SuiteError(f"{where}.start.{name}", "is missing (dock mode)")
                check_distribution(f"{where}.start.{name}", start[name])
            for name in ("facing_away", "mirrored"):
                start[name] = _number(f"{where}.start.{name}", start.get(name, 0.0), 0)
                if start[name] > 1:
                    raise SuiteError(f"{where}.start.{name}", f"must be in [0, 1], got {start[name]!r}")
            if "clearance" in start:
                start["clearance"] = _number(f"{where}.start.clearance", start["clearance"], 0)
            start["clear_of_station"] = start.get("clear_of_station", False)
            if not isinstance(start["clear_of_station"], bool):
                raise SuiteError(f"{where}.start.clear_of_station",
                                 f"must be true or false, got {start['clear_of_station']!r}")
            g["start"] = start
        checked.append(g)
    if sum(g["share"] for g in checked) <= 0:
        raise SuiteError(f"{source}: groups", "the shares add up to 0")
    suite["groups"] = checked
    return suite


def noise_class(section: str):
    """The model dataclass of a ``noise`` section (one of NOISE_SECTIONS)."""
    from ..sim.fake_marker import CameraParams
    from ..sim.diff_drive import MotorParams
    from ..sim.navigation_standin import NavigationParams
    return {"camera": CameraParams, "motor": MotorParams, "navigation": NavigationParams}[section]


def _noise_fields(section: str) -> List[str]:
    return [f.name for f in fields(noise_class(section))]


def load_suite(name_or_path: str, stations=None) -> Dict[str, Any]:
    """Read and check a suite file (a name of config/verification/ or a path)."""
    import yaml
    path = suite_path(name_or_path)
    if not os.path.exists(path):
        raise SuiteError(name_or_path, f"no such suite file {path} (suites: {', '.join(available_suites())})")
    with open(path) as f:
        data = yaml.safe_load(f)
    return check_suite(data, os.path.basename(path), stations)


def groups_of_runs(suite: Mapping[str, Any], count: int) -> List[Mapping[str, Any]]:
    """The groups of runs 0 .. count - 1: runs are dealt to the groups in proportion to their
    shares, each run to the group furthest behind its share so far (shares 1:1 alternate; 1:2
    give A B B A B B ...). Run i's group does not depend on how many runs are drawn."""
    groups = suite["groups"]
    total = sum(g["share"] for g in groups)
    counts = [0] * len(groups)
    chosen = []
    for i in range(count):
        deficits = [g["share"] / total * (i + 1) - counts[k] for k, g in enumerate(groups)]
        k = max(range(len(groups)), key=lambda j: (deficits[j], -j))
        counts[k] += 1
        chosen.append(groups[k])
    return chosen


def start_pose(station_pose: Pose2D, start: Mapping[str, Any], rng: np.random.Generator) -> Pose2D:
    """A start in the map from the group's station-frame distribution."""
    distance = draw(start["distance"], rng)
    bearing = math.radians(draw(start["bearing_deg"], rng))
    heading = math.radians(draw(start["heading_deg"], rng))
    away = rng.random() < start["facing_away"]
    if start.get("mirrored", 0.0) > 0.0 and rng.random() < start["mirrored"]:
        bearing, heading = -bearing, -heading
    x, y = distance * math.cos(bearing), distance * math.sin(bearing)
    yaw = wrap_angle(bearing + math.pi + heading + (math.pi if away else 0.0))
    return station_pose.compose(Pose2D(x, y, yaw))


START_DRAWS = 100   # draws of a dock start before the suite is refused: no clear pose found


def start_clearance(pose: Pose2D, stations, room) -> float:
    """Distance (m) from base_link at ``pose`` to the nearest wall of ``room`` (None: no walls)
    or body of ``stations``; negative inside one."""
    clearance = room.clearance(pose.x, pose.y) if room is not None else math.inf
    for station in stations:
        x, y = station.pose.inverse().transform_point(pose.x, pose.y)
        x0, x1, y0, y1 = station.body()
        dx, dy = max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)
        inside = -min(x - x0, x1 - x, y - y0, y1 - y)
        clearance = min(clearance, math.hypot(dx, dy) if dx > 0.0 or dy > 0.0 else inside)
    return clearance


def clear_start(station: Pose2D, start: Mapping[str, Any], rng: np.random.Generator, others, room,
                radius: float, where: str) -> Pose2D:
    """``start_pose`` drawn again until the robot (a circle of ``radius`` around base_link)
    clears every wall and the body of every station in ``others``: a start inside another
    station is no test. (The docking station's own distribution says how near it starts.)"""
    for _ in range(START_DRAWS):
        pose = start_pose(station, start, rng)
        if start_clearance(pose, others, room) >= radius:
            return pose
    raise SuiteError(where, f"no start clear of the walls and stations in {START_DRAWS} draws")


def run_id(suite_name: str, index: int) -> str:
    return f"{suite_name}-{index:05d}"


def draw_runs(suite: Mapping[str, Any], runs: int, stations, camera: str = "fake",
              guidance: Optional[str] = None, first: int = 0) -> List[Dict[str, Any]]:
    """The configurations of runs ``first`` .. ``first + runs - 1`` of ``suite``."""
    if camera not in CAMERAS:
        raise SuiteError("camera", f"must be one of {list(CAMERAS)}, got {camera!r}")
    from ..core.robot_model import load_robot_geometry
    from ..core.room import load_room
    room, radius = load_room(), load_robot_geometry().radius
    configs = []
    groups = groups_of_runs(suite, first + runs)
    for index in range(first, first + runs):
        rng = np.random.default_rng(np.random.SeedSequence([suite["seed"], index]))
        group = groups[index]
        station = stations.get(group["station"])
        offsets: Dict[str, List[float]] = {}
        if suite["mode"] == "cycle":
            points = group["far_points"]
            start = Pose2D(*points[int(rng.integers(len(points)))])
        else:
            world = stations
            if "station_moved" in group:      # drawn first: the start keeps clear of where it stands
                moved = group["station_moved"]
                offsets = {station.name: [round(draw(moved[k], rng), 6) for k in MOVED_FIELDS]}
                world = stations.moved({n: Pose2D(dx, dy, math.radians(a)) for n, (dx, dy, a) in offsets.items()})
            others = [s for s in world if s.name != station.name or group["start"]["clear_of_station"]]
            start = clear_start(station.pose, group["start"], rng, others, room,
                                max(radius, group["start"].get("clearance", 0.0)),
                                f"groups.{group['name']}.start")
        docking = dict(suite["docking"])
        if guidance is not None:
            docking["guidance"] = str(guidance)
        configs.append({
            "run_id": run_id(suite["name"], index), "suite": suite["name"], "group": group["name"],
            "index": index, "seed": int(rng.integers(2 ** 32)), "mode": group["mode"],
            "attempts": suite["attempts"],
            "station": station.name, "start": [round(v, 6) for v in start], "camera": camera,
            "charge_time": suite["charge_time"], "time_limits": dict(suite["time_limits"]),
            "noise": {k: dict(v) for k, v in suite["noise"].items()}, "faults": dict(suite["faults"]),
            "timing": dict(suite["timing"]), "docking": docking, "lidar": dict(suite["lidar"]),
        })
        if offsets:
            configs[-1]["station_offsets"] = offsets
    return configs
