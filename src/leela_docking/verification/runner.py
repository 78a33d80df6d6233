"""One verification run from its configuration to its record; many runs on an executor.

``run_one(config)`` builds a ``LockstepWorld`` from the package's own configuration files (the
stations, config/docking.yaml for the core, config/simulation.yaml for the world's models,
config/lidar_safety.yaml, the URDF's camera and lidar mounts) plus the run's overrides, and runs
its ``mode``'s cycle there (cycles.cycle.run_cycle on ``LockstepCycle``, the same cycle the ROS
test loop runs: ``dock``, ``dock_retry``, ``dock_undock`` from the start pose, ``cycle`` from a
far point), whose record is cycles.cycle.cycle_record's. It never raises: a run that raises or
exceeds its wall-clock budget is a failed record whose ``failure`` says so. Records are JSON-able
dicts (one JSON line each in the report's runs.jsonl).

``run_many`` maps ``run_one`` over an executor (a ``concurrent.futures`` process pool, or a Dask
``Client.get_executor()``: the same code path) and yields the records as they complete.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import gc
import math
import os
import time
import traceback
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Tuple

import numpy as np

from ..core.config import dataclass_from_params
from ..core.errors import ConfigError, DockingCommand
from ..cycles.cycle import CycleBackend, CyclePlan, GoalEnd, cycle_record, run_cycle, station_frame
from ..cycles.records import RecordIdentity, blank_record
from ..core.geometry import Pose2D, Transform3D
from ..safety.zones import LidarSafetyCore, LidarSafetyParams
from ..core.session import DockingSession, read_core_params
from ..core.session_log import SessionRecorder
from ..sim.fake_marker import mount_error, rotation_from_vector
from ..core.robot_model import load_robot_geometry
from ..sim.diff_drive import check_motor_params
from ..sim.lidar import check_lidar_params
from ..sim.lockstep import FakeCamera, FaultParams, LockstepWorld, SensorTiming, seeds
from ..sim.node_params import NODES
from ..sim.simulator import Simulator
from ..core.station import StationDatabase

CONFIG_DIR = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "config"))
WALL_LIMIT = 300.0             # s of wall time one run may take before it is stopped as hung


class HarnessTimeout(RuntimeError):
    """A run took longer than its wall-clock budget."""


def _yaml(name: str) -> Dict[str, Any]:
    import yaml
    with open(os.path.join(CONFIG_DIR, name)) as f:
        return yaml.safe_load(f) or {}


_CACHE: Dict[str, Any] = {}


def package_files() -> Dict[str, Any]:
    """The package's configuration, read once per process."""
    if not _CACHE:
        _CACHE["stations"] = StationDatabase.from_yaml_file(os.path.join(CONFIG_DIR, "stations.yaml"))
        _CACHE["docking"] = _yaml("docking.yaml")
        _CACHE["docking_thesis"] = _yaml("docking_thesis.yaml")   # the thesis' behaviour, over it
        _CACHE["simulation"] = _yaml("simulation.yaml")
        _CACHE["lidar_safety"] = _yaml("lidar_safety.yaml")
    return _CACHE


def _model(node: str, section: str, overrides: Mapping[str, Any]):
    """A model's parameters: config/simulation.yaml's ``node/section`` updated by ``overrides``."""
    cls, checks = NODES[node][2][section]
    values = dict(package_files()["simulation"].get(node, {}).get(section, {}) or {})
    values.update(overrides)
    return dataclass_from_params(cls, values, f"{node}/{section}/", checks)


def _dataclass(cls, values: Mapping[str, Any], prefix: str):
    return dataclass_from_params(cls, dict(values), prefix)


def build_world(config: Mapping[str, Any], session_log=None) -> Tuple[LockstepWorld, Any, Any]:
    """(world, station, core params) for a run configuration. ConfigError on a bad override.
    ``session_log`` (a text stream): every session input and output is written to it
    (session_log.SessionRecorder), as leela_docking_core's ``~session_log`` does."""
    files = package_files()
    stations: StationDatabase = files["stations"]
    station = stations.get(config["station"])
    core = dict(files["docking"])
    core.update(config.get("docking", {}))
    core["station"] = station.name
    _, session_params, machine_params = read_core_params(core, "docking/")
    noise = config.get("noise", {})
    rng = seeds(int(config["seed"]), ("motor", "lidar", "camera", "mount", "world", "navigation",
                                      "localisation"))
    motor = _model("leela_simulator", "motor", noise.get("motor", {}))
    world_params = _model("leela_simulator", "world", {})
    lidar = _model("leela_simulator", "lidar", {})
    check_lidar_params(lidar, "leela_simulator/lidar/")
    check_motor_params(motor, "leela_simulator/motor/")
    battery = _model("leela_simulator", "battery", {})
    camera_params = _model("fake_marker", "camera", noise.get("camera", {}))
    navigation = _model("fake_move_base", "navigation", noise.get("navigation", {}))
    timing = _dataclass(SensorTiming, dict(config.get("timing", {}),
                                           control_rate=config.get("timing", {}).get(
                                               "control_rate", session_params.control_rate),
                                           physics_step=config.get("timing", {}).get(
                                               "physics_step", files["simulation"]["leela_simulator"]["sim_step"])),
                        "timing/")
    faults = _dataclass(FaultParams, config.get("faults", {}), "faults/")
    safety_params = LidarSafetyParams.from_params(
        dict({k: v for k, v in files["lidar_safety"].items() if k != "diagnostic_period"},
             **config.get("lidar", {})), "lidarSafety/")
    start = Pose2D(*config["start"])
    # The world's stations: the robot's file's, unless a run stands one elsewhere (a station
    # bumped or moved since the file was written; the robot still believes the file).
    world_stations = displaced_stations(stations, config.get("station_offsets", {}))
    simulator = Simulator(world_stations, start, motor, world_params, seed=0, lidar=lidar, battery=battery)
    # One stream per component, from the run's seed (the Simulator's own seeding is replaced).
    simulator.drive.rng = rng["motor"]
    simulator.lidar.rng = rng["lidar"]
    session_params = dataclasses.replace(session_params, control_rate=timing.control_rate)
    session = DockingSession(machine_params, session_params, station, stations)
    if session_log is not None:
        session = SessionRecorder(session, session_log)
    # config/leela.urdf: the camera and lidar mounts; a run's ``urdf`` (a calibrated one) is what
    # the core is told, while the camera really sits off the package's URDF by the mount error.
    nominal = load_robot_geometry()
    robot = load_robot_geometry(config["urdf"]) if config.get("urdf") else nominal
    base_T_camera, base_T_laser = robot.base_T_camera, robot.base_T_laser
    true_error = camera_mount_error(config.get("camera_mount_error"), camera_params, rng["mount"])
    believed_T_true = base_T_camera.inverse().compose(nominal.base_T_camera).compose(true_error)
    camera_kind = config.get("camera", "fake")
    if camera_kind == "fake":
        camera = FakeCamera(world_stations, camera_params, rng["camera"])
    elif camera_kind == "rendered":
        camera = rendered_camera(world_stations, rng["camera"])
    else:
        raise ConfigError("camera", f"must be fake or rendered, got {camera_kind!r}")
    safety = LidarSafetyCore(safety_params, stations, 0.0, robot.radius)   # with the turning circle
    world = LockstepWorld(simulator, session, camera, base_T_camera, believed_T_true,
                          base_T_laser, safety, navigation, timing, faults, rng["world"])
    world.navigation_rng = rng["navigation"]
    # amcl's error, held for the run (LockstepWorld.localised).
    loc = rng["localisation"]
    world.localisation_error = Pose2D(float(loc.normal(0.0, navigation.localisation_sigma)),
                                      float(loc.normal(0.0, navigation.localisation_sigma)),
                                      math.radians(float(loc.normal(0.0, navigation.localisation_yaw_sigma_deg))))
    return world, station, machine_params


def camera_mount_error(fixed, camera_params, rng) -> Transform3D:
    """The camera's true mount off the URDF's (nominal_camera_T_true_camera): ``fixed``
    [yaw_deg, lateral_m] (the camera turned left, shifted left in base_link) when given, else
    drawn from the camera model's sigmas. ConfigError for a value that is not two finite numbers."""
    if fixed is None:
        return mount_error(camera_params, rng)
    if (not isinstance(fixed, (list, tuple)) or len(fixed) != 2
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in fixed)):
        raise ConfigError("camera_mount_error", f"must be [yaw_deg, lateral_m], got {fixed!r}")
    yaw_deg, lateral = (float(v) for v in fixed)
    # The optical frame's y points down and its x right: a left turn is -y, a left shift -x.
    return Transform3D(rotation_from_vector(np.array([0.0, -math.radians(yaw_deg), 0.0])),
                       np.array([-lateral, 0.0, 0.0]))


def displaced_stations(stations: StationDatabase, offsets: Mapping[str, Any]) -> StationDatabase:
    """``stations`` with each one named in ``offsets`` moved by its [dx, dy, dyaw_deg] (m, m,
    deg, in that station's own frame: x out of the face). ConfigError for an unknown name or a
    value that is not three finite numbers."""
    if not offsets:
        return stations
    if not isinstance(offsets, Mapping):
        raise ConfigError("station_offsets", f"must map station names to [dx, dy, dyaw_deg], got {offsets!r}")
    for name, value in offsets.items():
        if (not isinstance(value, (list, tuple)) or len(value) != 3
                or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
            raise ConfigError(f"station_offsets.{name}", f"must be [dx, dy, dyaw_deg], got {value!r}")
    return stations.moved({name: Pose2D(float(dx), float(dy), math.radians(float(dyaw)))
                           for name, (dx, dy, dyaw) in offsets.items()})


def rendered_camera(stations, rng):
    """The rendered image read by the real detector (sim.rendered_camera)."""
    try:
        from ..sim.rendered_camera import RenderedCamera
    except ImportError as error:
        raise ConfigError("camera", f"the rendered camera is not available here: {error}")
    return RenderedCamera.from_package(stations, rng)


def run_identity(config: Mapping[str, Any], source: str = "lockstep") -> RecordIdentity:
    """The identity of a verification run's record (records.RecordIdentity)."""
    return RecordIdentity(config.get("run_id", ""), config.get("suite", ""), config.get("group", ""),
                          config.get("seed"), source, config)


def blank_run_record(config: Mapping[str, Any], source: str = "lockstep") -> Dict[str, Any]:
    """The record of a run that did not get to run its cycle (its failure still to be named)."""
    return blank_record(run_identity(config, source))


class LockstepCycle(CycleBackend):
    """The cycle's goals in the lockstep world (cycles.cycle.run_cycle), as the ROS graph's nodes
    run them: fake_move_base's stand-in, the docking session, the watchdog zeroing the motors
    while the robot stands in the station."""

    def __init__(self, world: LockstepWorld, station, machine, config: Mapping[str, Any]):
        self.world, self.station, self.machine = world, station, machine
        self.limits = config["time_limits"]
        self.start = Pose2D(*config["start"])
        self.charge_time = float(config.get("charge_time", 0.0))
        self.path: List[List[float]] = []

    def settle(self) -> Pose2D:
        self.world.stand(0.5)    # sensors come up: odometry, a first scan, the endstop, the battery
        return self.start

    def now(self) -> float:
        return self.world.now

    def navigate(self, goal: Pose2D) -> GoalEnd:
        outcome = self.world.navigate(goal, self.limits["navigation"], self.world.navigation_rng)
        return GoalEnd(outcome.ok, outcome.message)

    def approach_pose(self) -> Pose2D:
        return self.station.approach_pose()

    def docking_goal(self, command: int) -> GoalEnd:
        docking = command == DockingCommand.DOCK
        limit = self.limits["dock"] if docking else self.limits["undock"]
        outcome = self.world.dock_goal(command, limit, record_path=docking)
        if docking:
            self.path += [station_frame(self.station, p) for p in self.world.path]
        return GoalEnd(outcome.ok, outcome.message, outcome.result, outcome.phase)

    def dock_path(self) -> List[List[float]]:
        return self.path

    def contact(self):
        truth = next(s for s in self.world.sim.stations if s.name == self.station.name)   # where it really stands
        return self.world.alignment(truth, self.machine.robot_connector_x), None

    def charge(self) -> Dict[str, Any]:
        self.world.stand(self.charge_time)
        return {"charge_end": "time", "charge_s": round(self.charge_time, 3)}


def run_one(config: Mapping[str, Any], wall_limit: float = WALL_LIMIT, session_log=None) -> Dict[str, Any]:
    """Run one configuration; its record (never raises). ``session_log``: see ``build_world``.
    Python's cyclic garbage collector pauses during the run (a run makes millions of short-lived
    objects and no long-lived cycles; reference counting frees them) and resumes after it."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _run_one(config, wall_limit, session_log)
    finally:
        if collecting:
            gc.enable()


def _run_one(config: Mapping[str, Any], wall_limit: float, session_log) -> Dict[str, Any]:
    record = blank_run_record(config)
    started = time.perf_counter()
    world = None
    try:
        world, station, machine = build_world(config, session_log)
        record["start_station_frame"] = station_frame(station, config["start"])
        deadline = started + wall_limit

        def watch() -> None:
            if time.perf_counter() > deadline:
                raise HarnessTimeout(f"the run took more than {wall_limit:g} s of wall time "
                                     f"(at {world.now:.1f} s simulated)")
        world.watch = watch
        fault = config.get("harness_fault", "")
        if fault == "raise":
            raise RuntimeError("harness_fault: raise (a test of the harness)")
        if fault == "hang":
            while True:
                watch()
        if fault == "crash":                       # a worker process dying under its run
            import multiprocessing
            if multiprocessing.parent_process() is not None:
                os._exit(3)
            raise RuntimeError("harness_fault: crash (in-process: raised instead)")
        plan = CyclePlan(config["mode"], Pose2D(*config["start"]), int(config.get("attempts", 5)))
        record = cycle_record(run_identity(config), station,
                              run_cycle(LockstepCycle(world, station, machine, config), plan))
    except Exception as error:  # a broken run is a record, never a stop
        record["success"] = False
        record["failure"] = "harness_timeout" if isinstance(error, HarnessTimeout) else "harness_error"
        record["message"] = f"{type(error).__name__}: {error}"
        record["traceback"] = traceback.format_exc(limit=8)
    record["wall_time_s"] = round(time.perf_counter() - started, 4)
    if world is not None:
        record["sim_time_s"] = round(world.now, 3)
        record["faults"] = world.fault_counts()
    return record


# -- many runs -------------------------------------------------------------------------------

def local_executor(workers: int) -> concurrent.futures.Executor:
    """A process pool (fork: the workers inherit the imported modules)."""
    import multiprocessing
    context = multiprocessing.get_context("fork") if hasattr(os, "fork") else None
    return concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context)


def dask_executor(address: str, connect_timeout: float = 10.0):
    """(client, executor) of the Dask distributed scheduler at ``address``; ConnectionError
    naming the address when it cannot be reached within ``connect_timeout`` s."""
    from distributed import Client
    try:
        client = Client(address, timeout=f"{connect_timeout}s")
    except (OSError, TimeoutError) as error:
        raise ConnectionError(f"cannot reach the Dask scheduler at {address} within "
                              f"{connect_timeout:g} s: {error}") from None
    return client, client.get_executor(pure=False)


def run_many(configs: Iterable[Mapping[str, Any]], executor: Optional[concurrent.futures.Executor],
             wall_limit: float = WALL_LIMIT) -> Iterator[Dict[str, Any]]:
    """Records of ``configs``, as they complete (in-process when ``executor`` is None). A run
    whose worker died is a failed record too: when a local process pool breaks, the runs it had
    not finished are run again one by one, each in a pool of its own, so only the run that kills
    its worker is lost."""
    configs = list(configs)
    if executor is None:
        for config in configs:
            yield run_one(config, wall_limit)
        return
    futures = {executor.submit(run_one, config, wall_limit): config for config in configs}
    orphans = []
    for future in concurrent.futures.as_completed(futures):
        try:
            yield future.result()
        except concurrent.futures.process.BrokenProcessPool:
            orphans.append(futures[future])
        except Exception as error:  # a dead worker loses only its run
            yield _worker_failed(futures[future], error)
    for config in sorted(orphans, key=lambda c: c.get("index", 0)):
        with local_executor(1) as alone:
            try:
                yield alone.submit(run_one, config, wall_limit).result()
            except Exception as error:
                yield _worker_failed(config, error)


def _worker_failed(config: Mapping[str, Any], error: Exception) -> Dict[str, Any]:
    record = blank_run_record(config)
    record["failure"] = "harness_error"
    record["message"] = f"the worker failed: {type(error).__name__}: {error}"
    return record
