"""What hides what from the simulated cameras: bodies as vertical prisms, and whether the line of
sight from the camera to a point passes through one.

A body is a ``Prism``: a convex floor polygon (map, m) between two heights. The stations' bodies
(``station_prism``: ``Station.body()`` x ``height``), the robots of a fleet (``robot_prism``: a
``fleet.Body`` footprint box x the robot's height), a person (``person_prisms``: two legs and a
torso) or any lidar obstacle (``segment_prisms``: each side a thin wall) are prisms. A point is
hidden from the camera when the segment between them (less ``END_TOLERANCE`` at the point's end,
so a point on a body's surface is not hidden by it) meets a prism's inside; a marker on a
station's face is never hidden by its own station's body (the prisms of its ``owner`` are left
out for it).

``PrismSet`` packs prisms into arrays once; ``blocked`` tests every (point, prism) pair in one
pass (Cyrus-Beck clipping of the segment against the half-spaces of the prism's sides, top and
bottom), after a plain-float test of the prisms' bounding boxes (``may_block``) that settles
the common case, no body near the line of sight, in a few microseconds. ``Occluders`` holds named
groups of prisms that change at run time (the other robots,
a person crossing) and counts its changes (``version``), so packed sets are rebuilt only then.
``paint_order`` sorts bodies far to near as seen from a point (for the renderer's painter's
algorithm). Pure numpy, no rospy.
"""
from __future__ import annotations

import math
from typing import Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.geometry import Pose2D
from ..core.station import PerStation, Station

END_TOLERANCE = 1e-3        # m, a body this near the point does not hide it (the point's own surface)
DEFAULT_REFLECTANCE = 0.35  # 1, linear grey of a body in the rendered image (a station's face_reflectance)
PERSON_HEIGHT = 1.7         # m
PERSON_HIP = 0.85           # m, top of the legs
ROBOT_REFLECTANCE = 0.20    # 1, Leela's grey body


class Prism(NamedTuple):
    """A vertical prism: ``polygon`` (k, 2) a convex floor polygon in the map, counter-clockwise
    (m), from ``z_min`` to ``z_max`` (m). ``owner``: the station it is the body of ("" for none);
    ``reflectance`` and ``shades`` (one factor per side, polygon edge i from vertex i to i + 1;
    None: 0.85 each; the top is 1.15) are how the renderer paints it."""

    polygon: np.ndarray
    z_min: float
    z_max: float
    owner: str = ""
    reflectance: float = DEFAULT_REFLECTANCE
    shades: Optional[Tuple[float, ...]] = None

    def side_shade(self, i: int) -> float:
        return self.shades[i] if self.shades is not None else 0.85


def convex_polygon(points: Sequence[Tuple[float, float]]) -> np.ndarray:
    """``points`` (k, 2) of a convex polygon, counter-clockwise (reversed if given clockwise)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return p[::-1].copy() if area2 < 0 else p


def box_prism(pose: Pose2D, x0: float, x1: float, y0: float, y1: float, z_min: float, z_max: float,
              owner: str = "", reflectance: float = DEFAULT_REFLECTANCE,
              shades: Optional[Tuple[float, ...]] = None) -> Prism:
    """The box [x0, x1] x [y0, y1] of the frame ``pose`` (map) from ``z_min`` to ``z_max``. Its
    sides in order: y = y0, x = x1, y = y1, x = x0 (``shades`` follow them)."""
    corners = [pose.transform_point(x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    return Prism(np.array(corners), float(z_min), float(z_max), owner, reflectance, shades)


# A station's sides: right, front (the face), left, back; its top 1.15 (the renderer's box).
STATION_SHADES = (0.75, 1.0, 0.75, 0.75)


def _station_prism(station: Station) -> Prism:
    x0, x1, y0, y1 = station.body()
    return box_prism(station.pose, x0, x1, y0, y1, 0.0, station.height, station.name,
                     DEFAULT_REFLECTANCE, STATION_SHADES)


_STATION_PRISMS = PerStation(_station_prism)


def station_prism(station: Station) -> Prism:
    """The body of ``station``: ``Station.body()`` from the floor to its ``height`` (computed
    once per Station)."""
    return _STATION_PRISMS(station)


def robot_prism(body, height: float, z_min: float = 0.0, reflectance: float = ROBOT_REFLECTANCE) -> Prism:
    """A robot's body: ``body`` a ``fleet.Body`` (its footprint box in the map) from ``z_min`` to
    ``height`` (m; RobotGeometry.height)."""
    hx, hy = body.half_length, body.half_width
    pose = Pose2D(body.x, body.y, math.atan2(body.s, body.c))
    return box_prism(pose, -hx, hx, -hy, hy, z_min, height, "", reflectance)


def cylinder_prism(x: float, y: float, radius: float, z_max: float, z_min: float = 0.0,
                   sides: int = 12, reflectance: float = DEFAULT_REFLECTANCE) -> Prism:
    """A vertical cylinder of ``radius`` (m) around (x, y) as the regular polygon of ``sides``
    around it (it contains the circle, as lidar.circle_segments)."""
    r = radius / math.cos(math.pi / sides)
    a = np.arange(sides) * 2.0 * math.pi / sides
    return Prism(np.column_stack([x + r * np.cos(a), y + r * np.sin(a)]), float(z_min), float(z_max),
                 "", reflectance)


def person_prisms(at: Pose2D, leg_spacing: float = 0.25, leg_radius: float = 0.06,
                  height: float = PERSON_HEIGHT, hip: float = PERSON_HIP) -> List[Prism]:
    """A person standing at ``at`` (map; x the walking direction): two legs ``leg_spacing``
    apart across it, cylinders of ``leg_radius`` up to ``hip``, and a torso box above them to
    ``height`` (m), as wide as the legs' outsides."""
    legs = [cylinder_prism(*at.compose(Pose2D(0.0, s * leg_spacing / 2.0, 0.0)).transform_point(0.0, 0.0),
                           leg_radius, hip, reflectance=0.08) for s in (-1, 1)]
    half = leg_spacing / 2.0 + leg_radius
    torso = box_prism(at, -0.12, 0.12, -half, half, hip, height, "", 0.25)
    return legs + [torso]


def segment_prisms(segments: np.ndarray, z_max: float, z_min: float = 0.0, thickness: float = 0.01,
                   reflectance: float = DEFAULT_REFLECTANCE) -> List[Prism]:
    """Each segment (k, 4: x0, y0, x1, y1, map, m) as a wall ``thickness`` thick from ``z_min``
    to ``z_max``: a lidar obstacle's sides (a closed outline hides what its inside would)."""
    out = []
    for x0, y0, x1, y1 in np.asarray(segments, dtype=float).reshape(-1, 4):
        length = math.hypot(x1 - x0, y1 - y0)
        if length <= 0.0:
            continue
        pose = Pose2D(x0, y0, math.atan2(y1 - y0, x1 - x0))
        out.append(box_prism(pose, 0.0, length, -thickness / 2.0, thickness / 2.0, z_min, z_max,
                             "", reflectance))
    return out


class PrismSet:
    """Prisms packed for ``blocked``: each as the half-spaces n . p <= d of its sides (outward
    unit normals n), its top and its bottom, padded to the most planes of any prism with planes
    that hold everywhere; and each prism's bounding box."""

    def __init__(self, prisms: Iterable[Prism]):
        self.prisms: Tuple[Prism, ...] = tuple(prisms)
        m = len(self.prisms)
        k = max((len(p.polygon) for p in self.prisms), default=0) + 2
        normals = np.zeros((m, k, 3))
        offsets = np.ones((m, k))
        boxes = []
        for i, p in enumerate(self.prisms):
            poly = convex_polygon(p.polygon)
            edge = np.roll(poly, -1, axis=0) - poly
            n = np.column_stack([edge[:, 1], -edge[:, 0]])             # outward for counter-clockwise
            length = np.hypot(n[:, 0], n[:, 1])
            keep = length > 0.0
            n = n[keep] / length[keep, None]
            j = len(n)
            normals[i, :j, :2] = n
            offsets[i, :j] = np.einsum("ij,ij->i", n, poly[keep])
            normals[i, j:j + 2, 2] = (1.0, -1.0)                       # top z <= z_max, bottom -z <= -z_min
            offsets[i, j:j + 2] = (p.z_max, -p.z_min)
            boxes.append(tuple(poly.min(axis=0).tolist()) + (p.z_min,) + tuple(poly.max(axis=0).tolist())
                         + (p.z_max, p.owner))
        self.normals, self.offsets, self.k = normals, offsets, k
        self._boxes = boxes
        self._subsets: Dict[Tuple[int, ...], Tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.prisms)

    def may_block(self, lo: Sequence[float], hi: Sequence[float], owner: str = "") -> bool:
        """Whether any prism but ``owner``'s meets the box ``lo`` .. ``hi`` (x, y, z; map): if not,
        nothing in the box is hidden from a viewer in it (plain floats, for the common case)."""
        lx, ly, lz = lo
        hx, hy, hz = hi
        return any(x0 <= hx and x1 >= lx and y0 <= hy and y1 >= ly and z0 <= hz and z1 >= lz
                   and not (owner and o == owner) for x0, y0, z0, x1, y1, z1, o in self._boxes)

    def _subset(self, near: Tuple[int, ...]):
        """(normals (M K, 3), offsets (M K,), owners (M,)) of the prisms ``near``, kept."""
        found = self._subsets.get(near)
        if found is None:
            if len(self._subsets) > 64:
                self._subsets.clear()
            index = list(near)
            found = self._subsets[near] = (
                np.ascontiguousarray(self.normals[index].reshape(-1, 3)), self.offsets[index].reshape(-1),
                np.array([self.prisms[i].owner for i in index], dtype=object))
        return found

    def blocked(self, origin: Sequence[float], points: np.ndarray,
                owners: Optional[Sequence[str]] = None) -> np.ndarray:
        """(N,) True where the segment from ``origin`` (3,) to a point of ``points`` (N, 3), map,
        passes through a prism (up to ``END_TOLERANCE`` before the point); ``owners`` (N,) or
        one for all: the station each point belongs to, whose own prisms do not hide it ("" for
        none)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        n = len(points)
        if n == 0 or len(self) == 0:
            return np.zeros(n, dtype=bool)
        ox, oy, oz = (float(v) for v in origin)
        if isinstance(owners, str):
            owners = (owners,) * n
        single = None                               # the one owner of all points, if one
        if owners is not None:
            names = set(owners)
            if len(names) == 1:
                single = names.pop()
                owners = None
            else:
                owners = np.asarray(owners, dtype=object)
        # Only prisms whose boxes meet the segments' box can block them (plain floats: a few prisms).
        (lx, ly, lz), (hx, hy, hz) = points.min(axis=0).tolist(), points.max(axis=0).tolist()
        lx, ly, lz, hx, hy, hz = min(lx, ox), min(ly, oy), min(lz, oz), max(hx, ox), max(hy, oy), max(hz, oz)
        near = tuple(i for i, (x0, y0, z0, x1, y1, z1, owner) in enumerate(self._boxes)
                     if x0 <= hx and x1 >= lx and y0 <= hy and y1 >= ly and z0 <= hz and z1 >= lz
                     and not (single and owner == single))
        if not near:
            return np.zeros(n, dtype=bool)
        normals, offsets, kept = self._subset(near)
        m, k = len(near), self.k
        d = points - (ox, oy, oz)                                       # (N, 3)
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        t_end = 1.0 - END_TOLERANCE / np.maximum(length, END_TOLERANCE)  # (N,)
        # Each half-space n . (o + t d) <= off: t (n . d) <= off - n . o, a bound on t. Parallel
        # to its plane (n . d = 0) a segment is inside it everywhere or nowhere: a tiny negative
        # n . d makes that a lower bound of -inf or +inf.
        num = offsets - normals @ (ox, oy, oz)                          # (M K,)
        den = d @ normals.T                                             # (N, M K)
        den[den == 0.0] = -1e-300
        with np.errstate(over="ignore"):                                # a denormal n . d: +-inf, as it should
            ratio = num / den
        lower = np.where(den < 0.0, ratio, -np.inf).reshape(n, m, k).max(axis=2)
        upper = np.where(den > 0.0, ratio, np.inf).reshape(n, m, k).min(axis=2)
        hit = np.minimum(upper, t_end[:, None]) > np.maximum(lower, 0.0)  # (N, M)
        if owners is not None:
            for name in set(owners.tolist()):
                if name:
                    hit[np.ix_(owners == name, kept == name)] = False
        return hit.any(axis=1)


class Occluders:
    """Named groups of prisms that change at run time (another robot's body, a person), in the
    map. ``version`` counts the changes."""

    def __init__(self, groups: Optional[Dict[str, Sequence[Prism]]] = None):
        self._groups: Dict[str, Tuple[Prism, ...]] = {}
        self.version = 0
        self._prisms: Optional[Tuple[Prism, ...]] = None
        for name, prisms in (groups or {}).items():
            self.set(name, prisms)

    def set(self, name: str, prisms: Sequence[Prism]) -> None:
        """Add (or replace) the group ``name``."""
        self._groups[name] = tuple(prisms)
        self.version += 1
        self._prisms = None

    def remove(self, name: str) -> bool:
        """Remove the group ``name``; False when there was none."""
        found = self._groups.pop(name, None) is not None
        if found:
            self.version += 1
            self._prisms = None
        return found

    def clear(self) -> None:
        if self._groups:
            self._groups.clear()
            self.version += 1
            self._prisms = None

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(self._groups)

    def prisms(self) -> Tuple[Prism, ...]:
        """Every group's prisms."""
        if self._prisms is None:
            self._prisms = tuple(p for group in self._groups.values() for p in group)
        return self._prisms


class _Scenes:
    """The PrismSet of some stations' bodies plus an Occluders' prisms, rebuilt only when either
    changes (a few kept)."""

    def __init__(self, size: int = 8):
        self.size = size
        self._known: Dict[tuple, Tuple[Tuple[Station, ...], object, PrismSet]] = {}

    def __call__(self, stations: Tuple[Station, ...], occluders) -> PrismSet:
        if occluders is not None and not isinstance(occluders, Occluders):
            # A plain sequence of prisms: not cached.
            return PrismSet([station_prism(s) for s in stations] + list(occluders))
        version = occluders.version if occluders is not None else 0
        key = (tuple(map(id, stations)), id(occluders), version)
        known = self._known.get(key)
        if known is None or known[1] is not occluders or not (
                known[0] is stations or all(a is b for a, b in zip(known[0], stations))):
            if len(self._known) >= self.size:
                self._known.clear()
            extra = occluders.prisms() if occluders is not None else ()
            known = self._known[key] = (stations, occluders,
                                        PrismSet([station_prism(s) for s in stations] + list(extra)))
        return known[2]


_SCENES = _Scenes()


def scene_of(stations: Sequence[Station], occluders=None) -> PrismSet:
    """The PrismSet of ``stations``' bodies and ``occluders`` (None, an Occluders or a sequence
    of Prisms), cached while neither changes."""
    return _SCENES(tuple(stations), occluders)


def _axes(points: List[Tuple[float, float]]) -> List[Tuple[float, float]]:
    """The normals of a polygon's sides (unnormalised; the direction is all that matters)."""
    return [(b[1] - a[1], a[0] - b[0]) for a, b in zip(points, points[1:] + points[:1]) if a != b]


def in_front(viewer: Sequence[float], a: np.ndarray, b: np.ndarray) -> Optional[bool]:
    """Whether floor polygon ``a`` (k, 2, convex) can hide ``b`` from ``viewer`` (x, y) and not
    the other way round (True), the reverse (False), or neither can hide the other / they
    overlap (None). Vertical prisms hide each other as their footprints do in the plane: a
    separating line of the two puts the one on the viewer's side in front. (Plain floats: a few
    sides.)"""
    pa, pb = [tuple(p) for p in np.asarray(a, float).tolist()], [tuple(p) for p in np.asarray(b, float).tolist()]
    vx, vy = float(viewer[0]), float(viewer[1])
    for ux, uy in _axes(pa) + _axes(pb):
        ka = [x * ux + y * uy for x, y in pa]
        kb = [x * ux + y * uy for x, y in pb]
        if max(ka) <= min(kb):                        # a below b along the axis
            lo, hi, a_first = max(ka), min(kb), True
        elif max(kb) <= min(ka):
            lo, hi, a_first = max(kb), min(ka), False
        else:
            continue
        pv = vx * ux + vy * uy
        if lo < pv < hi:
            return None                               # the viewer between them: no overlap in view
        # The viewer beyond the gap on one side: the polygon on that side is in front.
        return (pv <= lo) == a_first
    return None


def paint_order(viewer: Sequence[float], polygons: Sequence[np.ndarray],
                distances: Sequence[float]) -> List[int]:
    """Indices of ``polygons`` (convex floor outlines) far to near as seen from ``viewer``
    (x, y): every one that can hide another comes after it (``in_front``); otherwise by
    ``distances``, the farthest first (a cycle, impossible for apart convex outlines, is broken
    the same way)."""
    n = len(polygons)
    by_distance = sorted(range(n), key=lambda i: -distances[i])
    if n < 2:
        return by_distance
    after: List[set] = [set() for _ in range(n)]      # i must be painted before each of after[i]
    blockers = [0] * n
    for i in range(n):
        for j in range(i + 1, n):
            front = in_front(viewer, polygons[i], polygons[j])
            if front is True:
                after[j].add(i)
                blockers[i] += 1
            elif front is False:
                after[i].add(j)
                blockers[j] += 1
    order: List[int] = []
    left = list(by_distance)
    while left:
        pick = next((i for i in left if blockers[i] == 0), left[0])
        left.remove(pick)
        order.append(pick)
        for j in after[pick]:
            blockers[j] -= 1
    return order
