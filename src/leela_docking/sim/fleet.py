"""Several simulated robots in one room: their bodies block each other and the lidars see them.

A ``Fleet`` is one ``Simulator`` per robot (its own motors, slip noise, odometry, endstop and
battery), all among the same stations in the same room. What it adds is between the robots:

- **bodies**: each robot's body is its footprint box (``RobotGeometry.footprint``, base_link) at
  its ground truth. A step's motion that would make a robot's body overlap another's is blocked
  altogether: the robot stays where it was, its wheels stall and odometry counts nothing
  (``Simulator.hold``), as a station face blocks the motion into it. Every robot's proposal is
  checked against the others' bodies at the start of the step and against the others'
  proposals (two robots moving into each other are both blocked), so the outcome does not
  depend on the robots' order. A robot that does not move is never blocked.
- **collisions**: a pair's contact begins at a step in which one of them is blocked by the
  other; that step counts one collision (``collision_log``: time, the two names). Blocked robots
  stay a little apart (less than one step's travel) and creep closer as their motors pick up
  again, so a contact lasts, whether or not a step blocks, until the pair has moved
  ``CONTACT_RELEASE`` (m) farther apart than the closest they came in it; only then can the
  next block count again.
- **lidar**: each robot's scan (``scan``) sees the walls, the stations, the run-time obstacles
  and the other robots' bodies (their footprint boxes at their ground truth when the scan is
  taken; as every segment of the lidar's world they are infinitely tall), never its own body.
  The bodies are run-time obstacles named ``ROBOT_PREFIX + name`` in each robot's
  ``LidarWorld``; the names are reserved (``set_obstacle`` refuses them, ``clear_obstacles``
  keeps them).
- **cameras**: ``camera_bodies`` gives a robot's camera the other robots' bodies (their footprint
  boxes at their ground truth, the robot's height), which hide the markers behind them.

Seeds: robot ``i`` gets the seed ``robot_seed(seed, i)``: robot 0 ``seed`` itself, so it draws
exactly what a lone ``Simulator(seed=seed)`` would: the same wheel gains, motor and lidar noise,
so the same poses for the same commands as long as no other robot blocks it, and scans that
differ only in the beams another robot stops. The others get a seed derived from (seed, i), so
each robot has motors of its own.

Pure Python + numpy, no rospy. The overlap test is the separating-axis test of two rectangles
(after a bounding-circle check); the other robots' bodies are drawn into a robot's lidar world
at the start and again whenever it takes a scan.
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Mapping, NamedTuple, Optional, Tuple

import numpy as np

from ..core.errors import ConfigError
from ..core.geometry import Pose2D
from ..core.robot_model import RobotGeometry, load_robot_geometry
from ..core.room import Room, load_room
from ..core.station import Station
from .battery import BatteryParams
from .diff_drive import MotorParams
from .lidar import LaserMount, LidarParams, LidarScan, box_segments
from .occlusion import Prism, robot_prism
from .simulator import Simulator
from .world import Box, WorldParams, box_at, penetration

# Run-time obstacle names of the robots' bodies in the lidar worlds: ROBOT_PREFIX + robot name.
ROBOT_PREFIX = "robot/"
# m, how much farther apart than their closest a pair in contact must move to end the contact.
CONTACT_RELEASE = 0.01
# A constant mixed into the seeds of robots 1, 2, ... (robot_seed).
_FLEET_KEY = 0xF1EE7


def robot_seed(seed: int, index: int) -> int:
    """The seed (a non-negative int, for ``Simulator``) of robot ``index`` of a fleet seeded
    ``seed``: ``seed`` for robot 0, else the first 32-bit word of numpy's
    ``SeedSequence([seed, 0xF1EE7, index])``."""
    if index == 0:
        return seed
    return int(np.random.SeedSequence([seed, _FLEET_KEY, index]).generate_state(1)[0])


# A robot's footprint box in the map: the collision model's box (sim/world.py), one home.
Body = Box
body_at = box_at


def separation(a: Body, b: Body) -> float:
    """The largest gap (m) between the projections of ``a`` and ``b`` onto the four axes of their
    sides: > 0 when they are apart (the distance between them where sides face each other, less
    than it otherwise), 0 when they touch, < 0 when they overlap."""
    return -penetration(a, b)


def overlaps(a: Body, b: Body) -> bool:
    """True when the two bodies overlap (share area; touching is not overlapping)."""
    dx, dy = b.x - a.x, b.y - a.y
    reach = a.radius + b.radius
    if dx * dx + dy * dy >= reach * reach:
        return False
    return separation(a, b) < 0.0


class Collision(NamedTuple):
    """A new contact between two robots: its time (s, simulated) and the two names, sorted."""

    time: float
    robot_a: str
    robot_b: str


class Fleet:
    """Several robots (``robots``: name -> initial map_T_base, in order) among ``stations`` in
    ``room`` (default: the first of config/rooms.yaml). ``geometry`` (default: the package's
    URDF) gives the bodies; ``world`` defaults to WorldParams with its connector_x. ``motor``,
    ``world``, ``lidar``, ``battery`` and ``charger_enabled`` are every robot's (see
    ``Simulator``; each robot's charger can be switched on its own later). ConfigError when no
    robot is given or two start overlapping. Time (s) starts at 0 and advances only with
    ``step``."""

    def __init__(self, stations: Iterable[Station], robots: Mapping[str, Pose2D],
                 geometry: Optional[RobotGeometry] = None, motor: Optional[MotorParams] = None,
                 world: Optional[WorldParams] = None, seed: int = 0,
                 lidar: Optional[LidarParams] = None, battery: Optional[BatteryParams] = None,
                 charger_enabled: bool = True, room: Optional[Room] = None):
        if not robots:
            raise ConfigError("robots", "must name at least one robot")
        self.stations = tuple(stations)
        self.geometry = geometry if geometry is not None else load_robot_geometry()
        self.room = room if room is not None else load_room()
        world = world if world is not None else WorldParams(robot_connector_x=self.geometry.connector_x,
                                                            robot_footprint=self.geometry.footprint)
        self._names: List[str] = list(robots)
        self._index = {name: i for i, name in enumerate(self._names)}
        poses = [Pose2D(*robots[name]) for name in self._names]
        for name in self._names:
            if not isinstance(name, str) or not name:
                raise ConfigError("robots", f"robot names must be non-empty strings, got {name!r}")
        bodies = [body_at(pose, self.geometry.footprint) for pose in poses]
        for i, j in self._pairs():
            if overlaps(bodies[i], bodies[j]):
                a, b = self._names[i], self._names[j]
                raise ConfigError("robots", f"'{a}' at {tuple(poses[i])} and '{b}' at "
                                            f"{tuple(poses[j])} overlap (footprint "
                                            f"{self.geometry.footprint} m in base_link)")
        self._sims = [Simulator(self.stations, pose, motor, world, robot_seed(seed, i), lidar,
                                battery, charger_enabled, self.room)
                      for i, pose in enumerate(poses)]
        self.robots: Dict[str, Simulator] = dict(zip(self._names, self._sims))
        self._contacts: Dict[Tuple[int, int], float] = {}      # pair -> closest separation (m)
        self.collision_log: List[Collision] = []
        for index in range(len(self._sims)):    # every world holds the other bodies from the start
            self._draw_bodies(index)

    # -- the physics --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """s, simulated: every robot's clock."""
        return self._sims[0].time

    @property
    def collisions(self) -> int:
        """Collisions so far (new contacts between two robots)."""
        return len(self.collision_log)

    @property
    def contacts(self) -> List[Tuple[str, str]]:
        """The pairs (names, sorted) in contact now."""
        return sorted(self._pair_names(i, j) for i, j in self._contacts)

    def step(self, dt: float) -> None:
        """Advance every robot by ``dt`` (s); blocked motions are held (see the module)."""
        sims, n = self._sims, len(self._sims)
        footprint = self.geometry.footprint
        starts = self._bodies()
        motions = [sim.propose(dt) for sim in sims]
        moving = [m.pose != sim.truth for m, sim in zip(motions, sims)]
        proposed = [body_at(m.pose, footprint) if move else start
                    for m, move, start in zip(motions, moving, starts)]
        blocked = [False] * n
        hits = []
        for i, j in self._pairs():
            if not (moving[i] or moving[j]):
                continue
            both = moving[i] and moving[j] and overlaps(proposed[i], proposed[j])
            hit_i = moving[i] and (both or overlaps(proposed[i], starts[j]))
            hit_j = moving[j] and (both or overlaps(proposed[j], starts[i]))
            if hit_i or hit_j:
                hits.append((i, j))
                blocked[i] = blocked[i] or hit_i
                blocked[j] = blocked[j] or hit_j
        for i, sim in enumerate(sims):
            if blocked[i]:
                sim.hold(dt)
            else:
                sim.commit(motions[i], dt)
                starts[i] = proposed[i]
        self._update_contacts(hits, starts)

    def teleport(self, name: str, pose: Pose2D) -> None:
        """``Simulator.teleport`` of robot ``name`` to ``pose`` (map), ending its contacts.
        ValueError naming the robot it would overlap (nothing changes then)."""
        index = self._index[name]
        body = body_at(Pose2D(*pose), self.geometry.footprint)
        for j, other in enumerate(self._bodies()):
            if j != index and overlaps(body, other):
                raise ValueError(f"robot '{name}' at {tuple(pose)} would overlap robot "
                                 f"'{self._names[j]}'")
        self._sims[index].teleport(Pose2D(*pose))
        self._contacts = {pair: gap for pair, gap in self._contacts.items() if index not in pair}

    def _pairs(self):
        n = len(self._names)
        return ((i, j) for i in range(n) for j in range(i + 1, n))

    def _pair_names(self, i: int, j: int) -> Tuple[str, str]:
        a, b = self._names[i], self._names[j]
        return (a, b) if a <= b else (b, a)

    def _bodies(self) -> List[Body]:
        """The robots' bodies at their ground truth now."""
        return [body_at(sim.truth, self.geometry.footprint) for sim in self._sims]

    def _update_contacts(self, hits, bodies: List[Body]) -> None:
        """Begin, follow and end the contacts after a step: ``hits`` are the pairs blocked in it,
        ``bodies`` the bodies after it."""
        contacts = self._contacts
        new = []
        for pair in hits:
            gap = separation(bodies[pair[0]], bodies[pair[1]])
            if pair in contacts:
                contacts[pair] = min(contacts[pair], gap)
            else:
                contacts[pair] = gap
                new.append(self._pair_names(*pair))
        for pair in [p for p in contacts if p not in hits]:
            gap = separation(bodies[pair[0]], bodies[pair[1]])
            if gap > contacts[pair] + CONTACT_RELEASE:
                del contacts[pair]
            elif gap < contacts[pair]:
                contacts[pair] = gap
        now = self.time
        self.collision_log.extend(Collision(now, a, b) for a, b in sorted(new))

    def camera_bodies(self, name: str) -> List[Prism]:
        """The other robots' bodies as robot ``name``'s camera sees them: their footprint boxes
        at their ground truth, from the floor to the robot's height (``occlusion.robot_prism``;
        for ``observe_markers``' or the renderer's occluders)."""
        index = self._index[name]
        return [robot_prism(body, self.geometry.height) for j, body in enumerate(self._bodies()) if j != index]

    # -- the lidars ---------------------------------------------------------------------------
    def _draw_bodies(self, index: int) -> None:
        """Put the other robots' bodies, at their ground truth now, into robot ``index``'s
        lidar world."""
        x0, x1, y0, y1 = self.geometry.footprint
        centre = Pose2D((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0)
        world = self._sims[index].lidar_world
        for j, other in enumerate(self._sims):
            if j != index:
                world.set_obstacle(ROBOT_PREFIX + self._names[j],
                                   box_segments(other.truth.compose(centre), x1 - x0, y1 - y0))

    def scan(self, name: str, mount: LaserMount) -> LidarScan:
        """One scan of robot ``name``'s lidar, mounted at ``mount`` (base_T_laser), from its
        ground truth: the walls, the stations, the run-time obstacles and the other robots."""
        self._draw_bodies(self._index[name])
        sim = self.robots[name]
        return sim.lidar.scan(sim.lidar_world, sim.truth, mount)

    @staticmethod
    def _check_name(name: str) -> None:
        if name.startswith(ROBOT_PREFIX):
            raise ValueError(f"obstacle name '{name}': names starting with '{ROBOT_PREFIX}' "
                             f"are the robots' bodies")

    def set_obstacle(self, name: str, segments: np.ndarray) -> None:
        """Add (or replace) the run-time obstacle ``name`` (segments (k, 4), map, m) in every
        robot's lidar world. ValueError for a robot body's name (``ROBOT_PREFIX``)."""
        self._check_name(name)
        for sim in self._sims:
            sim.lidar_world.set_obstacle(name, segments)

    def remove_obstacle(self, name: str) -> bool:
        """Remove the run-time obstacle ``name`` everywhere; False when there was none.
        ValueError for a robot body's name."""
        self._check_name(name)
        found = [sim.lidar_world.remove_obstacle(name) for sim in self._sims]
        return any(found)

    def clear_obstacles(self) -> None:
        """Remove every run-time obstacle; the robots' bodies stay."""
        for sim in self._sims:
            for name in [k for k in sim.lidar_world.dynamic if not k.startswith(ROBOT_PREFIX)]:
                sim.lidar_world.remove_obstacle(name)
