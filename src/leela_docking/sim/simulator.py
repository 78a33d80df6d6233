"""The simulated robot in its world: motors, ground truth, odometry and the dock endstop.

The motors (``diff_drive.py``) are Leela's weak ones by default: wheels that do not start below
their breakaway nor keep turning below their deadband, each with its own gain error (drawn from
the seed's motor stream before any slip noise) and quantised commands.

Ground truth (map_T_base) moves with the executed velocity and is stopped by station faces (at
the plates) and by the walls and the stations' bodies (the footprint box, ``world.Bodies``): a
step that would take the footprint into one of them is refused like a bumper stop (the body stays
where it was, both wheels stall, odometry counts nothing), unless the footprint overlapped that
one already (a robot put there). Each new contact counts one collision (``collisions``,
``collision_log``); a contact lasts until the footprint is ``world.CONTACT_RELEASE`` clear again.
Odometry (odom_T_base) integrates the motor velocity, what the encoders measure, so it drifts
from the truth by the slip noise only. Odometry starts at (and is reset to) the ground truth,
so map_T_odom = map_T_base * odom_T_base^-1 is the identity until slip accumulates: publishing it
stands in for a perfect amcl, which keeps map->base_link equal to the ground truth.

The lidar (``scan``) is cast from the ground truth into the room (``room``, default the first of
config/rooms.yaml), the stations' bodies and the obstacles (``lidar.py``); its noise has a random
stream of its own, so adding scans does not
change the motor noise of a seed.

The battery (``battery.py``) charges while the endstop is closed and the station's charger is
enabled (``set_charger_enabled``: a test's "contact without charge"), and feeds the robot's
load otherwise; it is stepped with the physics, on the simulated clock.

``step`` is ``propose`` (the motors, the motion the faces allow) then ``commit``: in between, the
fleet (``fleet.py``) checks several robots' proposals against each other's bodies and ``hold``s
the blocked ones.
"""
from __future__ import annotations

from typing import Iterable, List, NamedTuple, Optional, Tuple

import numpy as np

from ..core.geometry import Pose2D
from ..core.room import Room, load_room
from ..core.station import Station
from .battery import Battery, BatteryParams, BatteryReading
from .diff_drive import DiffDrive, MotorParams, integrate
from .lidar import LaserMount, LidarParams, LidarScan, LidarWorld, SimulatedLidar
from .world import CONTACT_RELEASE, Bodies, WorldParams, block_at_faces, touching_station


class Motion(NamedTuple):
    """One step's proposal (``Simulator.propose``)."""

    v: float            # m/s, the motors' linear velocity: what the encoders count
    w: float            # rad/s, the motors' angular velocity
    pose: Pose2D        # map_T_base the body would reach, the station faces applied
    blocked: bool       # a station face stopped part of the motion
    collided: int = 0   # mask (world.Bodies) of the walls and bodies that refused the step
                        #   (the pose is then where the body was)


class Simulator:
    """One robot among the stations in ``room`` (default: the first of config/rooms.yaml). Time
    (s) starts at 0 and advances only with ``step``."""

    def __init__(self, stations: Iterable[Station], initial_pose: Pose2D,
                 motor: Optional[MotorParams] = None, world: Optional[WorldParams] = None,
                 seed: int = 0, lidar: Optional[LidarParams] = None,
                 battery: Optional[BatteryParams] = None, charger_enabled: bool = True,
                 room: Optional[Room] = None):
        self.stations = tuple(stations)
        self.world = world or WorldParams()
        self.drive = DiffDrive(motor or MotorParams(), np.random.default_rng(seed))
        self.time = 0.0
        self.truth = initial_pose
        self.odom = initial_pose
        self.blocked = False
        self.room = room if room is not None else load_room()
        self.bodies = Bodies(self.stations, self.room, self.world)
        self.collided = False            # the last step was refused by a wall or a body
        self.collisions = 0              # new contacts with the walls and the bodies so far
        self.collision_steps = 0         # steps refused by them so far
        self.collision_log: List[Tuple[float, str]] = []   # (time s, what was hit) per collision
        self._contact = 0                # mask of the walls and bodies in contact
        self._truth_hits: Tuple[Optional[Pose2D], int] = (None, 0)     # overlaps of a pose, cached
        self._proposed_hits: Tuple[Optional[Pose2D], int] = (None, 0)
        lidar = lidar or LidarParams()
        self.lidar_world = LidarWorld.from_params(lidar, self.stations, self.room)
        self.lidar = SimulatedLidar(lidar, np.random.default_rng([seed, 0x11DA]))
        self.battery = Battery(battery, self.time)
        self.charger_enabled = bool(charger_enabled)
        self._touching: Optional[Station] = None
        self._touching_pose: Optional[Pose2D] = None
        self.battery.advance(self.time, self.endstop, self.charger_enabled)

    def set_command(self, v: float, w: float) -> None:
        """The motor board's input: kept until the next call. ValueError if not finite."""
        self.drive.set_command(v, w)

    def set_charger_enabled(self, enabled: bool) -> None:
        """Whether the station's charger delivers while the endstop is closed (from now on)."""
        self.charger_enabled = bool(enabled)
        self.battery.advance(self.time, self.endstop, self.charger_enabled)

    def teleport(self, pose: Pose2D) -> None:
        """Put the robot at ``pose`` (map), standing still, with the last command forgotten.
        Odometry is reset to the same pose, so map->odom becomes the identity again."""
        self.drive.stop()
        self.truth = pose
        self.odom = pose
        self.blocked = False
        self.collided = False
        self._contact = 0
        self.battery.advance(self.time, self.endstop, self.charger_enabled)

    def step(self, dt: float) -> None:
        """Advance the physics by ``dt`` (s): ``commit(propose(dt), dt)``."""
        self.commit(self.propose(dt), dt)

    def propose(self, dt: float) -> Motion:
        """The first half of a step of ``dt`` (s): the motors advance (drawing the slip noise)
        and the body's motion is proposed, the station faces applied. Follow it with exactly one
        ``commit`` (or ``hold``) of the same ``dt``; nothing else has changed yet. A motion into
        a wall or a station's body is refused: the proposal is to stay (``Motion.collided``)."""
        v, w, v_exec, w_exec = self.drive.step(dt)
        proposed = integrate(self.truth, v_exec, w_exec, dt)
        allowed, blocked = block_at_faces(self.stations, self.truth, proposed, self.world)
        hits = self.bodies.hits(allowed)
        self._proposed_hits = (allowed, hits)
        if hits:
            entered = hits & ~self._hits_of_truth()
            if entered:
                return Motion(v, w, self.truth, blocked, entered)
        return Motion(v, w, allowed, blocked)

    def _hits_of_truth(self) -> int:
        pose, hits = self._truth_hits
        if pose is not self.truth:
            hits = self.bodies.hits(self.truth)
            self._truth_hits = (self.truth, hits)
        return hits

    def commit(self, motion: Motion, dt: float) -> None:
        """The second half of a step: the body moves to ``motion.pose``, odometry integrates
        the motors (or, blocked by a face, counts what the body moved), the clock and the
        battery advance by ``dt`` (s). A refused motion (``collided``) is held (``hold``) and
        counted."""
        if motion.collided:
            new = motion.collided & ~self._contact
            self._contact |= motion.collided
            self.collision_steps += 1
            while new:
                bit = new & -new
                new ^= bit
                self.collisions += 1
                self.collision_log.append((self.time + dt, self.bodies.name(bit)))
            self.hold(dt)
            self.collided = True
            return
        self.collided = False
        allowed = motion.pose
        self.blocked = motion.blocked
        if self.blocked:
            # The wheels stall against the face: the encoders count only what the body moved.
            moved = allowed.relative_to(self.truth)
            self.odom = self.odom.compose(moved)
            self.drive.stall(moved.x / dt)
        else:
            self.odom = integrate(self.odom, motion.v, motion.w * (1.0 + self.drive.params.odometry_turn_error), dt)
        self.truth = allowed
        if self._proposed_hits[0] is allowed:
            self._truth_hits = self._proposed_hits
        if self._contact:            # a contact ends once the footprint is clear of it again
            self._contact &= self.bodies.hits(allowed, -CONTACT_RELEASE)
        self.time += dt
        self.battery.advance(self.time, self.endstop, self.charger_enabled)

    def hold(self, dt: float) -> None:
        """The second half of a step whose whole motion is blocked (by another robot's body,
        ``fleet.py``) instead of ``commit``: the body stays, both wheels stall (the motors'
        v and w drop to 0), odometry counts nothing; the clock and the battery advance by
        ``dt`` (s)."""
        self.blocked = True
        self.collided = False
        self.drive.stall(0.0)
        self.drive.w = 0.0
        self.time += dt
        self.battery.advance(self.time, self.endstop, self.charger_enabled)

    @property
    def battery_reading(self) -> BatteryReading:
        """The battery now (as of the last step, teleport or charger change)."""
        return self.battery.reading()

    def scan(self, mount: LaserMount) -> LidarScan:
        """One lidar scan from the ground truth, the lidar mounted at ``mount`` (base_T_laser)."""
        return self.lidar.scan(self.lidar_world, self.truth, mount)

    @property
    def velocity(self):
        """(v, w) of the motors, m/s and rad/s: the odometry's twist."""
        return self.drive.v, self.drive.w

    @property
    def map_T_odom(self) -> Pose2D:
        return self.truth.compose(self.odom.inverse())

    @property
    def endstop(self) -> bool:
        """True while the plates touch a station's plates, aligned within its tolerances."""
        return self.touching is not None

    @property
    def touching(self) -> Optional[Station]:
        """The station whose plates the robot's plates touch (closing the endstop), or None."""
        if self._touching_pose is not self.truth:        # computed once per pose
            self._touching = touching_station(self.stations, self.truth, self.world)
            self._touching_pose = self.truth
        return self._touching
