"""Contact between the robot and the charging stations: the face blocks, the endstop closes; and
the walls and the stations' bodies that stop the robot's body.

Pure functions of the ground-truth pose, shared by the simulator and by the test node that
reports the final alignment at contact, so both measure the same thing.

The robot's contact plates are at base_link x = ``robot_connector_x``; a station's plates are in
its face plane x = ``station.connector_offset`` (station frame, see ``station.py``). Only the
plates' centre point collides with the face: the endstop accepts a heading error up to
``contact_yaw_tolerance`` (8 deg), and a rigid 28 cm front would keep the plates 2 cm off the face
at that angle, so the front is modelled as compliant, as the real connector's spring plates are.

The robot's body is its footprint box (``robot_footprint``, base_link's box in the URDF). The
room's walls (outside the room is solid) and each station's body (``Station.body``) stop it
(``Bodies``: the simulator refuses a step into one, like a bumper); the front
``face_compliance`` of a station's body gives way, so that the plates at the face (which
``block_at_face`` stops) touch it with the front corners pressed a little into it at an angle.
Overlaps of at most ``COLLISION_TOLERANCE`` are contact, not collision.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, List, NamedTuple, Optional, Tuple

from ..core.config import non_negative, positive
from ..core.geometry import Pose2D
from ..core.robot_model import CONNECTOR_X_HOME, FOOTPRINT_HOME, default_connector_x, default_footprint
from ..core.room import Room
from ..core.station import PerStation, Station, body_home, connector_alignment


@dataclass
class WorldParams:
    """Contact geometry (metres). ``robot_connector_x`` and ``robot_footprint`` are not
    parameters (``WORLD_MOVED``): the simulator takes them from the URDF (robot_model), as the
    docking core does."""

    robot_connector_x: float = field(default_factory=default_connector_x)  # m, robot plates ahead of base_link
    robot_footprint: Tuple[float, float, float, float] = field(default_factory=default_footprint)  # m, base_link box
    # The robot's plates ahead of base_link and its footprint come from /robot_description
    # (config/leela.urdf: connector_joint, base_link's box), as for the docking core; each
    # station's face blocks the plates across its face_width, its body (config/stations.yaml)
    # and the room's walls (config/rooms.yaml) the footprint. None is a parameter here.
    contact_distance: float = 0.005   # m, plates within this of the station face touch
    face_compliance: float = 0.05     # m, the footprint may press this far into a station's
                                      #   face (the plates' springs, the face's give): with the
                                      #   plates at the face 20 deg off its normal, the front
                                      #   corners of the 0.28 m wide body are 4.8 cm behind it


# Keys refused in leela_simulator/world (former parameters, and the URDF's sizes), and where
# their values live.
WORLD_MOVED = {"robot_connector_x": CONNECTOR_X_HOME, "robot_footprint": FOOTPRINT_HOME,
               "face_width": body_home("face_width")}

WORLD_CHECKS = {
    "contact_distance": positive,
    "face_compliance": non_negative,
}


def endstop_closed(station: Station, map_T_base: Pose2D, robot_connector_x: float,
                   contact_distance: float = 0.005) -> bool:
    """True when the plates touch ``station``'s face (within ``contact_distance``, m) and the
    robot is aligned within the station's lateral and yaw contact tolerances."""
    a = connector_alignment(station, map_T_base, robot_connector_x)
    return (abs(a.distance_m) <= contact_distance
            and abs(a.lateral_m) <= station.contact_lateral_tolerance
            and abs(a.yaw_error_rad) <= station.contact_yaw_tolerance)


def _squared_reach(station: Station, robot_connector_x: float) -> float:
    reach = abs(robot_connector_x) + station.face_width + abs(station.connector_offset) + 0.1
    return reach * reach


_SQUARED_REACH = PerStation(_squared_reach)


def _far_from(station: Station, pose: Pose2D, params: WorldParams) -> bool:
    """True when the robot's plates cannot reach the station's face from ``pose`` (a cheap
    bound, so that the exact tests run only near a station)."""
    dx, dy = pose.x - station.pose.x, pose.y - station.pose.y
    return dx * dx + dy * dy > _SQUARED_REACH(station, params.robot_connector_x)


def block_at_face(station: Station, previous: Pose2D, proposed: Pose2D,
                  params: WorldParams) -> Tuple[Pose2D, bool]:
    """Stop the motion along the station normal where the plates would go behind the face
    (``station.face_width`` wide).

    ``previous`` and ``proposed`` are map_T_base before and after a step. Returns the allowed
    pose and whether the face blocked the step. A robot whose plates already were behind the
    face (teleported there) or that passes beside the face is not blocked.
    """
    if _far_from(station, proposed, params):
        return proposed, False
    before = connector_alignment(station, previous, params.robot_connector_x)
    after = connector_alignment(station, proposed, params.robot_connector_x)
    if (after.distance_m >= 0.0 or before.distance_m < -1e-9
            or abs(after.lateral_m) > station.face_width / 2.0):
        return proposed, False
    # Push the pose back out along the station normal (station x) by the penetration depth.
    depth = -after.distance_m
    c, s = math.cos(station.pose.yaw), math.sin(station.pose.yaw)
    return Pose2D(proposed.x + depth * c, proposed.y + depth * s, proposed.yaw), True


def block_at_faces(stations: Iterable[Station], previous: Pose2D, proposed: Pose2D,
                   params: WorldParams) -> Tuple[Pose2D, bool]:
    """``block_at_face`` for every station in turn."""
    blocked_any = False
    for station in stations:
        proposed, blocked = block_at_face(station, previous, proposed, params)
        blocked_any = blocked_any or blocked
    return proposed, blocked_any


def touching_station(stations: Iterable[Station], map_T_base: Pose2D,
                     params: WorldParams) -> Optional[Station]:
    """The station whose endstop is closed by the robot at ``map_T_base``, or None."""
    for station in stations:
        if _far_from(station, map_T_base, params):
            continue
        if endstop_closed(station, map_T_base, params.robot_connector_x, params.contact_distance):
            return station
    return None


# -- the bodies that stop the robot ----------------------------------------------------------------
# m, a footprint that overlaps a wall or a station's body by no more than this touches it.
COLLISION_TOLERANCE = 0.002
# m, a contact (a collision) lasts until the footprint is this far from what it hit again.
CONTACT_RELEASE = 0.03


class Box(NamedTuple):
    """An oriented rectangle in the map (m): centre, heading (cos, sin), half sizes along its x
    and y, and the radius of the circle round the centre that holds it."""

    x: float
    y: float
    c: float
    s: float
    half_length: float
    half_width: float
    radius: float


def box_at(pose: Pose2D, rect: Tuple[float, float, float, float]) -> Box:
    """The rectangle ``rect`` (x_min, x_max, y_min, y_max, m, in ``pose``'s frame) in the map."""
    x0, x1, y0, y1 = rect
    hx, hy = (x1 - x0) / 2.0, (y1 - y0) / 2.0
    cx, cy = pose.transform_point((x0 + x1) / 2.0, (y0 + y1) / 2.0)
    return Box(cx, cy, math.cos(pose.yaw), math.sin(pose.yaw), hx, hy, math.hypot(hx, hy))


def penetration(a: Box, b: Box) -> float:
    """How deep (m) ``a`` and ``b`` overlap: the least overlap of their projections onto the four
    axes of their sides (separating axes); <= 0 when they are apart (minus the gap where sides
    face each other)."""
    dx, dy = b.x - a.x, b.y - a.y
    dot = abs(a.c * b.c + a.s * b.s)
    crs = abs(a.c * b.s - a.s * b.c)
    return min(a.half_length + b.half_length * dot + b.half_width * crs - abs(dx * a.c + dy * a.s),
               a.half_width + b.half_length * crs + b.half_width * dot - abs(dy * a.c - dx * a.s),
               b.half_length + a.half_length * dot + a.half_width * crs - abs(dx * b.c + dy * b.s),
               b.half_width + a.half_length * crs + a.half_width * dot - abs(dy * b.c - dx * b.s))


def _solid_body(station: Station, face_compliance: float) -> Optional[Box]:
    """The part of ``station``'s body that stops the footprint: all but its front
    ``face_compliance``; None when nothing is left."""
    x0, x1, y0, y1 = station.body()
    x1 -= face_compliance
    return box_at(station.pose, (x0, x1, y0, y1)) if x1 > x0 else None


_SOLID_BODY = PerStation(_solid_body)


_GRIDS: dict = {}      # the candidates grids of Bodies, by geometry


class Bodies:
    """What stops the robot's footprint: the four walls of ``room`` (None: no walls; outside the
    room is solid) and the bodies of ``stations`` (their front ``params.face_compliance``
    left out). Each has a bit of a mask (``hits``) and a name (``names``).

    ``hits`` runs every physics step: a grid of ``CELL`` squares over the room gives the bodies
    a footprint centred in a cell can reach, and only those are tested exactly."""

    CELL = 0.1           # m, side of the grid's squares

    def __init__(self, stations: Iterable[Station], room: Optional[Room], params: WorldParams):
        x0, x1, y0, y1 = (float(v) for v in params.robot_footprint)
        self.offset = ((x0 + x1) / 2.0, (y0 + y1) / 2.0)      # footprint centre in base_link
        self.half = ((x1 - x0) / 2.0, (y1 - y0) / 2.0)
        self.radius = math.hypot(*self.half)
        self.room = room
        self.names: List[str] = []
        if room is not None:        # bits 1, 2, 4, 8
            self.names += [f"the wall x = {room.min_x:g}", f"the wall x = {room.max_x:g}",
                           f"the wall y = {room.min_y:g}", f"the wall y = {room.max_y:g}"]
        self._stations: List[Tuple[int, Box]] = []          # (bit, the solid part of the body)
        for station in stations:
            box = _SOLID_BODY(station, params.face_compliance)
            if box is not None:
                self._stations.append((1 << len(self.names), box))
                self.names.append(f"station {station.name}'s body")
        self.all = (1 << len(self.names)) - 1
        self._grid_for(room)

    def _grid_for(self, room: Optional[Room]) -> None:
        """The candidates per cell, for base_link anywhere in the cell and any tolerance down to
        -CONTACT_RELEASE; outside the grid (or without a room) every body is a candidate. Built
        once per geometry (a simulator is built per run: thousands in a verification)."""
        self._grid: List[int] = []
        self._size = (0, 0, 0.0, 0.0, 0.0, 0.0)
        if room is None:
            return
        key = ((room.min_x, room.max_x, room.min_y, room.max_y), tuple(self._stations), self.offset,
               self.radius, self.CELL)
        known = _GRIDS.get(key)
        if known is None:
            if len(_GRIDS) > 64:
                _GRIDS.clear()
            self._build_grid(room)
            known = _GRIDS[key] = (self._grid, self._size)
        self._grid, self._size = known

    def _build_grid(self, room: Room) -> None:
        cell, margin = self.CELL, 0.5
        gx, gy = room.min_x - margin, room.min_y - margin
        nx = int(math.ceil((room.max_x - room.min_x + 2 * margin) / cell))
        ny = int(math.ceil((room.max_y - room.min_y + 2 * margin) / cell))
        # Farthest base_link to footprint point, and to a cell's centre from a point in it.
        reach = math.hypot(*self.offset) + self.radius + CONTACT_RELEASE + cell / math.sqrt(2.0) + 1e-6
        for j in range(ny):
            for i in range(nx):
                cx, cy = gx + (i + 0.5) * cell, gy + (j + 0.5) * cell
                mask = 0
                if room.clearance(cx, cy) < reach:
                    mask |= 15
                for bit, box in self._stations:
                    if math.hypot(box.x - cx, box.y - cy) < reach + box.radius:
                        mask |= bit
                self._grid.append(mask)
        self._size = (nx, ny, gx, gy, nx * cell, ny * cell)

    def name(self, bit: int) -> str:
        """What the mask bit ``bit`` (one bit set) stands for."""
        return self.names[bit.bit_length() - 1]

    def hits(self, pose: Pose2D, tolerance: float = COLLISION_TOLERANCE) -> int:
        """The mask of the bodies the footprint at ``pose`` (map_T_base) overlaps by more than
        ``tolerance`` (m; negative: comes nearer than -tolerance)."""
        nx, ny, gx, gy, wx, wy = self._size
        dx, dy = pose.x - gx, pose.y - gy
        if 0.0 <= dx < wx and 0.0 <= dy < wy and tolerance >= -CONTACT_RELEASE:
            candidates = self._grid[int(dy / self.CELL) * nx + int(dx / self.CELL)]
            if not candidates:
                return 0
        else:
            candidates = self.all
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        ox, oy = self.offset
        x, y = pose.x + c * ox - s * oy, pose.y + s * ox + c * oy
        hx, hy = self.half
        mask = 0
        room = self.room
        if candidates & 15 and room is not None:
            ex, ey = hx * abs(c) + hy * abs(s), hx * abs(s) + hy * abs(c)    # half extents
            if room.min_x - (x - ex) > tolerance:
                mask |= 1
            if (x + ex) - room.max_x > tolerance:
                mask |= 2
            if room.min_y - (y - ey) > tolerance:
                mask |= 4
            if (y + ey) - room.max_y > tolerance:
                mask |= 8
        radius = self.radius - tolerance
        for bit, (bx, by, bc, bs, bhx, bhy, br) in self._stations:
            if not candidates & bit:
                continue
            dx, dy = bx - x, by - y
            if dx * dx + dy * dy >= (radius + br) * (radius + br):      # bounding circles apart
                continue
            # penetration(footprint, box) > tolerance, inlined: this runs every step near a body.
            dot, crs = abs(c * bc + s * bs), abs(c * bs - s * bc)
            if (hx + bhx * dot + bhy * crs - abs(dx * c + dy * s) > tolerance
                    and hy + bhx * crs + bhy * dot - abs(dy * c - dx * s) > tolerance
                    and bhx + hx * dot + hy * crs - abs(dx * bc + dy * bs) > tolerance
                    and bhy + hx * crs + hy * dot - abs(dy * bc - dx * bs) > tolerance):
                mask |= bit
        return mask
