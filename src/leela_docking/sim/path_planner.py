"""The move_base stand-in's global planner: shortest paths of base_link round the stations' bodies,
inside the room's walls.

Free space is the room shrunk by ``inflation`` (the robot's turning circle plus a clearance) less
every station body grown by it (the points nearer the body box than ``inflation``). A leg is clear
when it keeps at least ``inflation`` off every body box (exactly: the distance of a segment to a
rectangle); a clear straight line from start to goal is the path itself. Otherwise the path is the
shortest in the visibility graph of the corners of the grown bodies' outer polygons (the box plus
the regular ``ARC_SIDES``-gon circumscribing the inflation circle; Dijkstra over the clear legs
between them). The room is convex: legs between points inside the shrunk room stay inside it, and
corners outside it (behind a station against a wall) are no nodes.

A start or goal inside a grown body (a robot just undocked, a goal beside a station) or in the
walls' margin leaves or enters it along its straight leg: a leg with an end inside a grown body
must come no nearer the body than that end is.
A goal outside the walls or inside a body, or one the bodies and walls cut off, has no path
(``NoPath``), as move_base finds no valid plan. Pure Python, no rospy.
"""
from __future__ import annotations

import heapq
import math
from typing import Iterable, List, Optional, Sequence, Tuple

from ..core.room import Room
from ..core.station import Station

Point = Tuple[float, float]

ARC_SIDES = 8         # 1, sides of the polygon round the inflation circle (multiple of 4)
_EPS = 1e-9           # m, touching is not crossing
_SLACK = 1e-9         # m, a leg this much nearer a body than asked is still clear (rounding)


class NoPath(ValueError):
    """No valid plan: the message says why."""


class ConvexPolygon:
    """A convex polygon (map, m; counter-clockwise corners) with its separating axes."""

    def __init__(self, corners: Sequence[Point]):
        self.corners: Tuple[Point, ...] = tuple((float(x), float(y)) for x, y in corners)
        n = len(self.corners)
        self.axes = []        # (nx, ny, lo, hi): unit edge normal, the polygon's projection on it
        for i in range(n):
            (x0, y0), (x1, y1) = self.corners[i], self.corners[(i + 1) % n]
            length = math.hypot(x1 - x0, y1 - y0)
            if length < 1e-12:
                continue
            nx, ny = (y1 - y0) / length, (x0 - x1) / length
            p = [x * nx + y * ny for x, y in self.corners]
            self.axes.append((nx, ny, min(p), max(p)))
        xs, ys = [c[0] for c in self.corners], [c[1] for c in self.corners]
        self.bounds = (min(xs), max(xs), min(ys), max(ys))

    def contains(self, x: float, y: float, eps: float = _EPS) -> bool:
        """True when (x, y) lies inside, farther than ``eps`` from the boundary."""
        return all(lo + eps < x * nx + y * ny < hi - eps for nx, ny, lo, hi in self.axes)

    def crosses(self, a: Point, b: Point) -> bool:
        """True when the segment a-b passes through the interior (a leg along an edge, or one
        touching a corner, does not)."""
        (ax, ay), (bx, by) = a, b
        x0, x1, y0, y1 = self.bounds
        if (max(ax, bx) <= x0 + _EPS or min(ax, bx) >= x1 - _EPS
                or max(ay, by) <= y0 + _EPS or min(ay, by) >= y1 - _EPS):
            return False
        for nx, ny, lo, hi in self.axes:
            pa, pb = ax * nx + ay * ny, bx * nx + by * ny
            if max(pa, pb) <= lo + _EPS or min(pa, pb) >= hi - _EPS:
                return False
        dx, dy = bx - ax, by - ay
        length = math.hypot(dx, dy)
        if length < 1e-12:
            return self.contains(ax, ay)
        nx, ny = -dy / length, dx / length
        d = ax * nx + ay * ny
        p = [x * nx + y * ny for x, y in self.corners]
        return min(p) < d - _EPS and max(p) > d + _EPS


def _box_distance(x: float, y: float, box: Tuple[float, float, float, float]) -> float:
    """Distance (m) from (x, y) to the box (x0, x1, y0, y1), 0 inside."""
    x0, x1, y0, y1 = box
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def _point_segment_distance(px: float, py: float, a: Point, b: Point) -> float:
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 < 1e-24 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / length2))
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


def grown_body(station: Station, inflation: float, sides: int = ARC_SIDES) -> ConvexPolygon:
    """``station``'s body grown by ``inflation`` (m): the box plus the regular ``sides``-gon
    whose inscribed circle has that radius, one side facing each of the box's (map corners)."""
    x0, x1, y0, y1 = station.body()
    cx, cy, hx, hy = (x0 + x1) / 2.0, (y0 + y1) / 2.0, (x1 - x0) / 2.0, (y1 - y0) / 2.0
    reach = inflation / math.cos(math.pi / sides)
    corners = []
    for k in range(sides):
        angle = (k + 0.5) * 2.0 * math.pi / sides
        c, s = math.cos(angle), math.sin(angle)
        corners.append(station.pose.transform_point(cx + math.copysign(hx, c) + reach * c,
                                                    cy + math.copysign(hy, s) + reach * s))
    return ConvexPolygon(corners)


class _Obstacle:
    """A station's body (its box in the station frame, its corners in the map) and the corners of
    the body grown (the outer polygon)."""

    def __init__(self, station: Station, inflation: float):
        self.name = station.name
        self.to_station = station.pose.inverse()
        self.box = station.body()
        x0, x1, y0, y1 = self.box
        self.body = ConvexPolygon([station.pose.transform_point(x, y)
                                   for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))])
        self.corners = grown_body(station, inflation).corners

    def distance(self, p: Point) -> float:
        """From the map point ``p`` to the body (m), 0 inside."""
        return _box_distance(*self.to_station.transform_point(*p), self.box)

    def leg_distance(self, a: Point, b: Point) -> float:
        """The least distance (m) from the leg a-b to the body, 0 where it crosses or touches."""
        if self.body.crosses(a, b):
            return 0.0
        # Two convex shapes apart: nearest at a corner of one of them.
        return min([self.distance(a), self.distance(b)]
                   + [_point_segment_distance(x, y, a, b) for x, y in self.body.corners])


class PathPlanner:
    """Plans base_link's path among ``stations`` in ``room`` (None: no walls), keeping the
    circle of ``inflation`` (m: the robot's turning radius plus a clearance) off the bodies and
    inside the walls where it can."""

    def __init__(self, stations: Iterable[Station], room: Optional[Room], inflation: float):
        if not inflation >= 0.0:
            raise ValueError(f"inflation must be >= 0 m, got {inflation}")
        self.room = room
        self.inflation = float(inflation)
        self.obstacles = [_Obstacle(s, self.inflation) for s in stations]
        # The corners that are nodes: inside the shrunk room, outside every other grown body.
        self.corners: List[Point] = []
        for obstacle in self.obstacles:
            for x, y in obstacle.corners:
                if self._in_shrunk_room(x, y) and self._free((x, y)):
                    self.corners.append((x, y))
        n = len(self.corners)
        # Legs between corners: the same for every query.
        self._legs: List[List[Tuple[int, float]]] = [[] for _ in range(n)]
        for i in range(n):
            for j in range(i + 1, n):
                a, b = self.corners[i], self.corners[j]
                if self._clear(a, b, ()):
                    d = math.hypot(b[0] - a[0], b[1] - a[1])
                    self._legs[i].append((j, d))
                    self._legs[j].append((i, d))

    def _in_shrunk_room(self, x: float, y: float) -> bool:
        return self.room is None or self.room.clearance(x, y) >= self.inflation - 1e-6

    def _free(self, p: Point) -> bool:
        """True when ``p`` is at least ``inflation`` off every body."""
        return all(o.distance(p) >= self.inflation - _SLACK for o in self.obstacles)

    def _inside(self, p: Point) -> List[int]:
        """The bodies whose grown body holds ``p`` (nearer than ``inflation``)."""
        return [k for k, o in enumerate(self.obstacles) if o.distance(p) < self.inflation - _SLACK]

    def _clear(self, a: Point, b: Point, inside: Sequence[int]) -> bool:
        """True when the leg a-b keeps ``inflation`` off every body; off a body ``inside``, whose
        grown body holds an end of the leg, it keeps as far as that end is."""
        for k, o in enumerate(self.obstacles):
            need = self.inflation
            if k in inside:
                need = min(need, min(o.distance(a), o.distance(b)))
            if o.leg_distance(a, b) < need - _SLACK:
                return False
        return True

    def _check_goal(self, goal: Point) -> None:
        x, y = goal
        if self.room is not None and not self.room.contains(x, y):
            raise NoPath(f"no valid plan: the goal ({x:.3f}, {y:.3f}) is outside room "
                         f"{self.room.name}'s walls")
        for o in self.obstacles:
            if o.body.contains(x, y, 0.0):
                raise NoPath(f"no valid plan: the goal ({x:.3f}, {y:.3f}) is inside station "
                             f"{o.name}'s body")

    def plan(self, start: Point, goal: Point) -> List[Point]:
        """The waypoints from ``start`` to ``goal`` (map, m): the corners passed, then the goal
        (just the goal for a clear straight line). NoPath saying why when there is none."""
        start, goal = (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1]))
        self._check_goal(goal)
        for o in self.obstacles:
            if o.body.contains(*start):
                raise NoPath(f"no valid plan: the start ({start[0]:.3f}, {start[1]:.3f}) is inside "
                             f"station {o.name}'s body")
        in_start, in_goal = self._inside(start), self._inside(goal)
        if self._clear(start, goal, in_start + in_goal):
            return [goal]
        # Dijkstra: node n = start, n + 1 = goal, 0..n-1 the corners.
        corners, n = self.corners, len(self.corners)
        to_goal = [k for k in range(n) if self._clear(corners[k], goal, in_goal)]
        goal_legs = {k: math.hypot(goal[0] - corners[k][0], goal[1] - corners[k][1]) for k in to_goal}
        best = [math.inf] * (n + 2)
        previous = [-1] * (n + 2)
        best[n] = 0.0
        queue = [(0.0, n)]
        while queue:
            d, u = heapq.heappop(queue)
            if d > best[u]:
                continue
            if u == n + 1:
                break
            if u == n:
                legs = [(k, math.hypot(corners[k][0] - start[0], corners[k][1] - start[1]))
                        for k in range(n) if self._clear(start, corners[k], in_start)]
            else:
                legs = list(self._legs[u])
                if u in goal_legs:
                    legs.append((n + 1, goal_legs[u]))
            for v, length in legs:
                if d + length < best[v] - 1e-12:
                    best[v], previous[v] = d + length, u
                    heapq.heappush(queue, (best[v], v))
        if math.isinf(best[n + 1]):
            raise NoPath(f"no valid plan from ({start[0]:.3f}, {start[1]:.3f}) to ({goal[0]:.3f}, "
                         f"{goal[1]:.3f}): the stations' bodies and the walls leave no way through "
                         f"(kept {self.inflation:.3f} m off them)")
        path, node = [], previous[n + 1]
        while node != n:
            path.append(corners[node])
            node = previous[node]
        return path[::-1] + [goal]
