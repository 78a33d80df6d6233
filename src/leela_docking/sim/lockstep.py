"""The lockstep world: the simulated robot, its sensors and its docking software on one clock.

One ``LockstepWorld`` is one robot in one room, stepped by a simulated clock in fixed physics
ticks (``SensorTiming.physics_step``). Each tick, in this order:

1. the physics (``Simulator``: the diff drive with motor lag and slip, executing the last
   command it got, the station face that blocks, the endstop contact, the battery);
2. every sensor whose next sample is due takes it from the ground truth, each at its own rate
   and with its own latency: odometry (50 Hz), the camera (14 Hz: the fake detection model of
   ``fake_marker`` or the rendered image read by the real detector, through a ``CameraSource``),
   the lidar (10 Hz, judged by lidarSafety's ``LidarSafetyCore``), the endstop (20 Hz) and the
   battery (5 Hz); a sample is delivered ``latency`` later, in the order it was taken;
3. the deliveries due are handed to the robot's software: the very ``DockingSession`` the
   leela_docking_core node feeds;
4. at the control rate, the session (during a docking goal) or the move_base stand-in
   (``GoalDriver``, during a navigation leg) computes a command; it passes the mux (the goal's
   owner) and the command watchdog (``CommandWatchdog``) to the motors.

Everything random draws from generators seeded from one ``seed`` (one stream per component),
and nothing reads a wall clock, so a run is a pure function of its configuration.

Faults (``FaultParams``) are injected where the real ones arise: camera frames dropped or
delivered empty (blackouts), false endstop pulses, lidar silence, a person crossing in front of
the robot (in the lidar's world, and with its height in the camera's: ``set_obstacle``; it hides
the markers behind it, as every station's body does), move_base failures.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Callable, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.docking import DockingOutput
from ..core.errors import DockingCommand, DockingResult, DockingState
from ..core.geometry import Pose2D, Transform3D, wrap_angle
from ..safety.zones import LidarMount, LidarSafetyCore, station_pose_3d
from ..core.session import DockingSession, MarkerSighting
from ..core.station import Station
from ..safety.watchdog import CommandWatchdog, WatchdogParams
from .fake_marker import CameraParams, observe_markers
from .lidar import LaserMount, circle_segments
from .navigation_standin import GoalDriver, NavigationParams, make_planner
from .occlusion import Occluders, Prism, person_prisms
from .schedule import Periodic
from .simulator import Simulator
from ..core.station import connector_alignment


@dataclass
class SensorTiming:
    """Rates (Hz, simulated) and latencies (s, from sampling to arrival at the core)."""

    physics_step: float = 0.02         # s, the simulator's tick (leela_simulator sim_step)
    control_rate: float = 10.0         # Hz, the core's control period (docking.yaml control_rate)
    odom_rate: float = 50.0            # Hz, /odom
    odom_latency: float = 0.0          # s
    camera_rate: float = 14.0          # Hz, the webcam (thesis: 14 Hz)
    camera_exposure: float = 0.03      # s, the frame shows the robot pose this long (motion blur)
    camera_latency: float = 0.06       # s, from the frame's stamp to its detections at the core
    scan_rate: float = 10.0            # Hz, the RPLidar A1
    scan_latency: float = 0.02         # s, scan transfer plus lidarSafety to /obstacle_detected
    endstop_rate: float = 20.0         # Hz, /dock_endstop (dock_connector's fast polling)
    battery_rate: float = 5.0          # Hz, /battery_state
    watchdog_rate: float = 20.0        # Hz, cmd_vel_watchdog's check rate
    navigation_rate: float = 10.0      # Hz, the move_base stand-in's control rate


@dataclass
class FaultParams:
    """Injected faults; all off by default. Rates are per simulated second."""

    camera_frame_drop: float = 0.0     # 1, probability that a camera frame never arrives
    blackout_rate: float = 0.0         # 1/s, rate of detection blackouts (frames arrive empty)
    blackout_duration: float = 0.5     # s, length of one blackout
    endstop_pulse_rate: float = 0.0    # 1/s, rate of false endstop closures (True while open)
    endstop_pulse_duration: float = 1.0  # s, length of one false closure
    lidar_silence_rate: float = 0.0    # 1/s, rate of lidar silences (no scans at all)
    lidar_silence_duration: float = 1.0  # s, length of one silence
    crossing_probability: float = 0.0  # 1, probability that a person crosses in front of the
                                       #   robot once during a docking goal
    crossing_speed: float = 0.5        # m/s, the person's walking speed across the path
    crossing_distance: float = 0.6     # m, ahead of the robot where the person crosses
    navigation_failure: float = 0.0    # 1, probability that a move_base goal aborts
    # A ghost: every real detection repeated ghost_offset m to the camera's left (a reflection, a
    # second printed sheet with the same ids), from ghost_start s into a docking goal for
    # ghost_duration s (0: never).
    ghost_start: float = 2.0           # s after the docking goal starts
    ghost_duration: float = 0.0        # s
    ghost_offset: float = 0.25         # m, to the camera's left (optical -x)


class GoalOutcome(NamedTuple):
    """How one goal (docking or navigation) ended."""

    ok: bool
    result: Optional[int]               # DockingResult for docking goals, None for navigation
    message: str
    phase: str                          # DockingState name (or "move_base") when it ended
    duration: float                     # s, simulated


class CameraSource:
    """What the camera delivers for one frame: (marker id, camera_T_marker) per detected marker.

    ``map_T_camera`` is the true optical frame in the map at the frame's stamp,
    ``previous_map_T_camera`` one exposure earlier (for motion blur; None unless
    ``uses_previous_frame``), ``angular_speed`` the camera's yaw rate (rad/s). Every station's
    body hides the markers behind it; ``occluders`` holds the other bodies that do (a person,
    other robots), which the world updates (``LockstepWorld`` hands the camera its own)."""

    uses_previous_frame = False
    occluders: Occluders

    def set_occluders(self, occluders: Occluders) -> None:
        """Read the bodies besides the stations' from ``occluders`` (shared; its owner changes it)."""
        self.occluders = occluders

    def observe(self, map_T_camera: Transform3D, previous_map_T_camera: Optional[Transform3D],
                angular_speed: float, stamp: float) -> List[Tuple[int, Transform3D]]:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget tracking state (a new run)."""


class FakeCamera(CameraSource):
    """fake_marker's detection model (``fake_marker.observe_markers``), as the node runs it."""

    def __init__(self, stations: Sequence[Station], params: CameraParams, rng: np.random.Generator,
                 occluders: Optional[Occluders] = None):
        self.stations = tuple(stations)
        self.params = params
        self.rng = rng
        self.occluders = occluders if occluders is not None else Occluders()

    def observe(self, map_T_camera, previous_map_T_camera, angular_speed, stamp):
        return [(o.marker_id, o.camera_T_marker)
                for o in observe_markers(self.stations, map_T_camera, self.params, self.rng, angular_speed,
                                         self.occluders)]


class _Episodes:
    """Random on/off episodes (a Poisson process of ``rate`` per s, each ``duration`` long)."""

    def __init__(self, rate: float, duration: float, rng: np.random.Generator):
        self.rate, self.duration, self.rng = rate, duration, rng
        self.until = -math.inf
        self.count = 0

    def active(self, now: float, dt: float) -> bool:
        if now < self.until:
            return True
        if self.rate > 0.0 and self.rng.random() < self.rate * dt:
            self.until = now + self.duration
            self.count += 1
            return True
        return False


def pose3d(pose: Pose2D) -> Transform3D:
    """A floor pose as a 3D transform (z = 0)."""
    return station_pose_3d(pose.x, pose.y, pose.yaw)


class LockstepWorld:
    """One robot, its sensors and its docking software, stepped on one simulated clock.

    ``simulator`` holds the physics and the stations of the room; ``session`` is the docking
    session of leela_docking_core; ``camera`` the camera source; ``base_T_camera`` the nominal
    (URDF) optical frame in base_link, which the session is told, while the camera really sits
    ``camera_mount_error`` off it; ``laser_mount`` the lidar in base_link (URDF).
    """

    PATH_PERIOD = 0.2                   # s between the recorded poses of a goal's path
    WATCH_TICKS = 256                   # ticks between calls of ``watch``

    def __init__(self, simulator: Simulator, session: DockingSession, camera: CameraSource,
                 base_T_camera: Transform3D, camera_mount_error: Transform3D,
                 laser_mount: Transform3D, safety: LidarSafetyCore,
                 navigation: NavigationParams, timing: SensorTiming, faults: FaultParams,
                 rng: np.random.Generator, watchdog: WatchdogParams = WatchdogParams()):
        self.sim = simulator
        self.session = session
        self.camera = camera
        # The run-time bodies the camera sees (the lidar world's obstacles with a height).
        self.occluders = Occluders()
        camera.set_occluders(self.occluders)
        self.base_T_camera = base_T_camera
        self.true_base_T_camera = base_T_camera.compose(camera_mount_error)
        self.laser_mount = LaserMount.from_transform(laser_mount)
        self.safety_mount = LidarMount.from_quaternion(laser_mount.translation, laser_mount.quaternion())
        self.base_T_laser = laser_mount
        self.safety = safety
        # Beyond this (m) from the lidar no return can fall in a zone: cast the scans that far
        # only. The farthest zone corner, plus 0.1 m for the bins' over-reach (range x 1 deg, < 1
        # cm here), the range noise (about 3 mm at 0.5 m) and the beams' angle jitter.
        zones = (safety.p.dock_zone(), safety.p.undock_zone())
        self.scan_horizon = max(math.hypot(max(z[0], z[2]), z[1]) for z in zones) + 0.1
        self.navigation = navigation
        self.planner = make_planner(simulator.stations, simulator.room, navigation)
        self.timing = timing
        self.faults = faults
        self.rng = rng
        self.watchdog = CommandWatchdog(watchdog)
        t = timing
        phase = lambda rate: float(rng.uniform(0.0, 1.0 / rate)) if rate > 0 else 0.0  # noqa: E731
        self.odom_clock = Periodic(t.odom_rate, phase(t.odom_rate))
        self.camera_clock = Periodic(t.camera_rate, phase(t.camera_rate))
        self.scan_clock = Periodic(t.scan_rate, phase(t.scan_rate))
        self.endstop_clock = Periodic(t.endstop_rate, phase(t.endstop_rate))
        self.battery_clock = Periodic(t.battery_rate, phase(t.battery_rate))
        self.control_clock = Periodic(t.control_rate, phase(t.control_rate))
        self.watchdog_clock = Periodic(t.watchdog_rate, phase(t.watchdog_rate))
        self.nav_clock = Periodic(t.navigation_rate, phase(t.navigation_rate))
        self.blackout = _Episodes(faults.blackout_rate, faults.blackout_duration, rng)
        self.endstop_pulse = _Episodes(faults.endstop_pulse_rate, faults.endstop_pulse_duration, rng)
        self.lidar_silence = _Episodes(faults.lidar_silence_rate, faults.lidar_silence_duration, rng)
        self._queue: List[Tuple[float, int, Callable[[], None]]] = []
        self._seq = 0
        self._truth_history: List[Tuple[float, Pose2D]] = []   # for the exposure's earlier pose
        self._previous_camera: Optional[Tuple[float, float]] = None  # (stamp, yaw) for the turn rate
        self._driver: Optional[GoalDriver] = None      # the move_base stand-in's goal, if any
        self._docking = False                          # a docking goal owns the mux
        self._goal_started = -math.inf                 # when the current docking goal started
        self.last_output: Optional[DockingOutput] = None
        # The localisation's error, None: not localised (see ``localised``).
        self.localisation_error: Optional[Pose2D] = None
        self.path: List[List[float]] = []
        self._path_next = math.inf
        self._crossing: Optional[Tuple[float, Pose2D, float]] = None  # (start, origin, direction)
        self.watch: Callable[[], None] = lambda: None   # called every WATCH_TICKS (a wall-clock guard)
        self._ticks = 0
        self.counts = {"camera_frames": 0, "frames_dropped": 0, "frames_blacked_out": 0,
                       "scans": 0, "scans_silenced": 0, "crossings": 0, "navigation_failures": 0,
                       "ghost_frames": 0}

    # -- the clock ---------------------------------------------------------------------------
    def fault_counts(self) -> dict:
        """How often each fault struck so far."""
        return dict(self.counts, blackouts=self.blackout.count, endstop_pulses=self.endstop_pulse.count,
                    lidar_silences=self.lidar_silence.count, collisions=self.sim.collisions)

    @property
    def now(self) -> float:
        return self.sim.time

    def _deliver_later(self, delay: float, action: Callable[[], None]) -> None:
        self._seq += 1
        heapq.heappush(self._queue, (self.now + delay, self._seq, action))

    def tick(self) -> None:
        """One physics step, then the sensors, the deliveries and the controllers due."""
        dt = self.timing.physics_step
        self._ticks += 1
        if self._ticks % self.WATCH_TICKS == 0:
            self.watch()
        self.sim.step(dt)
        now = self.now
        truth = self.sim.truth
        history = self._truth_history
        history.append((now, truth))
        if len(history) > 16:
            del history[:8]
        self._sample_sensors(now, dt, truth)
        queue = self._queue
        while queue and queue[0][0] <= now + 1e-9:
            heapq.heappop(queue)[2]()
        if self.control_clock.due(now) and self._docking:
            out = self.session.step(now)
            self.last_output = out
            self._command(now, out.command)
            seen = self.session.fresh_station_offset   # as leela_docking_core tells lidarSafety
            if seen is not None:
                self.safety.follow(seen.station, *seen.observed)
        if self.nav_clock.due(now) and self._driver is not None and not self._driver.done:
            command = self._driver.step(truth)
            self._command(now, (command.v, command.w))
        if self.watchdog_clock.due(now):
            out = self.watchdog.tick(now)
            if out.command is not None:
                self.sim.set_command(out.command[0], out.command[5])
        if now >= self._path_next:
            self._path_next = now + self.PATH_PERIOD
            self.path.append([round(truth.x, 4), round(truth.y, 4), round(truth.yaw, 4)])
        if self._crossing is not None:
            self._move_crossing(now)

    def localised(self, truth: Pose2D) -> Pose2D:
        """amcl's map_T_base for the true pose ``truth``: the map around the goal's station is off
        by ``localisation_error`` (a pose in the station frame, held for the run), as a map that
        amcl matches a few cm and a degree or two off; a robot that turns keeps its error (an error
        in base_link would turn with it). ``truth`` itself without an error."""
        error = self.localisation_error
        if error is None:
            return truth
        station = self.session.station.pose
        return station.compose(error).compose(station.inverse()).compose(truth)

    def _command(self, now: float, twist) -> None:
        out = self.watchdog.command(now, (twist[0], 0.0, 0.0, 0.0, 0.0, twist[1]))
        if out.command is not None:
            self.sim.set_command(out.command[0], out.command[5])

    def _sample_sensors(self, now: float, dt: float, truth: Pose2D) -> None:
        t = self.timing
        session = self.session
        if self.odom_clock.due(now):
            stamp, pose = now, self.sim.odom
            self._deliver_later(t.odom_latency, lambda: session.on_odometry(stamp, pose))
            if self.localisation_error is not None:   # amcl's map -> base_link, off by its error
                session.on_localisation(now, self.localised(truth))
        if self.camera_clock.due(now):
            self._camera_frame(now, dt, truth)
        if self.scan_clock.due(now):
            self._scan(now, dt)
        if self.endstop_clock.due(now):
            closed = self.sim.endstop or self.endstop_pulse.active(now, 1.0 / t.endstop_rate)
            self._deliver_later(0.0, lambda: session.on_endstop(self.now, closed))
        if self.battery_clock.due(now):
            r = self.sim.battery_reading
            self._deliver_later(0.0, lambda: session.on_battery(self.now, r.current, True, r.voltage))

    def _camera_frame(self, now: float, dt: float, truth: Pose2D) -> None:
        t, f = self.timing, self.faults
        self.counts["camera_frames"] += 1
        if f.camera_frame_drop > 0.0 and self.rng.random() < f.camera_frame_drop:
            self.counts["frames_dropped"] += 1
            return
        blacked_out = self.blackout.active(now, 1.0 / t.camera_rate)
        map_T_camera = pose3d(truth).compose(self.true_base_T_camera)
        previous = None
        if self.camera.uses_previous_frame:       # motion blur over the exposure
            earlier = truth
            for stamp, pose in reversed(self._truth_history):
                earlier = pose
                if stamp <= now - t.camera_exposure + 1e-9:
                    break
            previous = pose3d(earlier).compose(self.true_base_T_camera)
        angular_speed = 0.0
        if self._previous_camera is not None and now > self._previous_camera[0]:
            angular_speed = wrap_angle(truth.yaw - self._previous_camera[1]) / (now - self._previous_camera[0])
        self._previous_camera = (now, truth.yaw)
        seen = self.camera.observe(map_T_camera, previous, angular_speed, now)
        if blacked_out:
            self.counts["frames_blacked_out"] += 1
            seen = []
        detections = [MarkerSighting(marker_id, self.base_T_camera, camera_T_marker)
                      for marker_id, camera_T_marker in seen]
        session = self.session
        self._deliver_later(t.camera_latency, lambda: session.on_markers(self.now, now, detections))
        if detections and self._docking and f.ghost_duration > 0.0 and \
                0.0 <= now - self._goal_started - f.ghost_start < f.ghost_duration:
            shift = np.array([-f.ghost_offset, 0.0, 0.0])
            ghosts = [d._replace(camera_T_marker=Transform3D(d.camera_T_marker.rotation,
                                                             d.camera_T_marker.translation + shift))
                      for d in detections]
            self.counts["ghost_frames"] += 1
            self._deliver_later(t.camera_latency + 0.005, lambda: session.on_markers(self.now, now, ghosts))

    def _scan(self, now: float, dt: float) -> None:
        t = self.timing
        if self.lidar_silence.active(now, 1.0 / t.scan_rate):
            self.counts["scans_silenced"] += 1
        else:
            self.counts["scans"] += 1
            scan = self.sim.lidar.scan(self.sim.lidar_world, self.sim.truth, self.laser_mount,
                                        horizon=self.scan_horizon)
            # lidarSafety's map -> laser is amcl's: off by the localisation's error, as on the robot.
            map_T_lidar = pose3d(self.localised(self.sim.truth)).compose(self.base_T_laser)

            def deliver():
                verdict = self.safety.on_scan(self.now, scan.ranges, scan.angle_min, scan.angle_max,
                                              scan.angle_increment, scan.range_min, scan.range_max,
                                              self.safety_mount, map_T_lidar)
                if verdict.code is not None:
                    self.session.on_obstacle(self.now, verdict.code)
            self._deliver_later(t.scan_latency, deliver)
        # lidarSafety's silence timer (at the scan rate here): 7 while no usable scan arrived
        # for scan_timeout.
        if self.safety.silent(now):
            self.session.on_obstacle(now, self.safety.unknown_code)

    # -- a person crossing the path -------------------------------------------------------------
    def _start_crossing(self) -> None:
        f = self.faults
        truth = self.sim.truth
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        ahead = truth.compose(Pose2D(f.crossing_distance, side * 1.0, 0.0))
        direction = truth.yaw - side * math.pi / 2.0
        self._crossing = (self.now, Pose2D(ahead.x, ahead.y, direction), f.crossing_speed)
        self.counts["crossings"] += 1

    def _move_crossing(self, now: float) -> None:
        start, origin, speed = self._crossing
        walked = speed * (now - start)
        if walked > 2.0:
            self.remove_obstacle("person")
            self._crossing = None
            return
        at = origin.compose(Pose2D(walked, 0.0, 0.0))
        # Two legs, 0.25 m apart across the walking direction, 0.06 m in radius (the lidar's
        # plane cuts the legs); the camera sees them and the torso above (1.7 m tall).
        legs = [circle_segments(*at.compose(Pose2D(0.0, s * 0.125, 0.0)).transform_point(0.0, 0.0), 0.06)
                for s in (-1, 1)]
        self.set_obstacle("person", np.vstack(legs), person_prisms(at))

    # -- run-time obstacles -------------------------------------------------------------------
    def set_obstacle(self, name: str, segments: np.ndarray, prisms: Sequence[Prism] = ()) -> None:
        """Add (or replace) the run-time obstacle ``name``: ``segments`` (k, 4, map, m) in the
        lidar's world, ``prisms`` (its body with heights) in the camera's."""
        self.sim.lidar_world.set_obstacle(name, segments)
        self.occluders.set(name, prisms)

    def remove_obstacle(self, name: str) -> bool:
        """Remove the run-time obstacle ``name`` from the lidar's and the camera's worlds."""
        self.occluders.remove(name)
        return self.sim.lidar_world.remove_obstacle(name)

    # -- goals -------------------------------------------------------------------------------
    def stand(self, duration: float) -> None:
        """Let time pass with nobody commanding (the watchdog zeroes the motors)."""
        end = self.now + duration
        while self.now < end - 1e-9:
            self.tick()

    def navigate(self, goal: Pose2D, time_limit: float, rng: np.random.Generator) -> GoalOutcome:
        """A move_base goal through the stand-in (with its aim offset), as fake_move_base runs it."""
        start = self.now
        if self.faults.navigation_failure > 0.0 and rng.random() < self.faults.navigation_failure:
            self.counts["navigation_failures"] += 1
            self.stand(1.0)
            return GoalOutcome(False, None, "move_base aborted the goal (injected failure)", "move_base", 1.0)
        self._driver = GoalDriver(goal, self.navigation, rng, self.planner)
        try:
            while not self._driver.done:
                if self._driver.aborted:       # no path: move_base's "no valid plan"
                    return GoalOutcome(False, None, f"move_base: {self._driver.message}", "move_base",
                                       self.now - start)
                if self.now - start > time_limit:
                    return GoalOutcome(False, None, f"move_base: goal not reached in {time_limit:g} s",
                                       "move_base", self.now - start)
                self.tick()
        finally:
            self._driver = None
        self._command(self.now, (0.0, 0.0))
        return GoalOutcome(True, None, "goal reached", "move_base", self.now - start)

    def dock_goal(self, command: int, time_limit: float, record_path: bool = False) -> GoalOutcome:
        """One goal of the docking action: start the session, step until its result."""
        start = self.now
        self.path = []
        self._path_next = self.now if record_path else math.inf
        crossing_at = math.inf
        if command == DockingCommand.DOCK and self.faults.crossing_probability > 0.0 \
                and self.rng.random() < self.faults.crossing_probability:
            crossing_at = start + float(self.rng.uniform(2.0, 15.0))
        self.session.start(command, self.now)
        self._goal_started = self.now
        self.safety.mask_only(self.session.station.name)   # as leela_docking_core tells lidarSafety
        self._docking = True
        state = DockingState.IDLE
        try:
            while True:
                out = self.last_output
                if out is not None and out.result is not None:
                    break
                if self.now - start > time_limit:
                    out = self.session.cancel(DockingResult.PREEMPTED,
                                              f"no result after {time_limit:g} s: cancelled by the verifier")
                    break
                if self.now >= crossing_at:
                    crossing_at = math.inf
                    self._start_crossing()
                if out is not None:
                    state = out.state
                self.tick()
        finally:
            self._docking = False
            self.last_output = None
            self._path_next = math.inf
        self._command(self.now, (0.0, 0.0))
        result = DockingResult(out.result)
        return GoalOutcome(result == DockingResult.SUCCESS, int(result), out.message,
                           DockingState(state).name, self.now - start)

    def alignment(self, station: Station, robot_connector_x: float):
        """The plates' alignment to ``station`` from the ground truth (world.connector_alignment)."""
        return connector_alignment(station, self.sim.truth, robot_connector_x)


def seeds(seed: int, names: Iterable[str]) -> dict:
    """Independent random generators, one per named component, from one run seed."""
    names = list(names)
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {name: np.random.default_rng(child) for name, child in zip(names, children)}
