"""Lidar safety zones and the /obstacle_detected code (thesis 7.3.1 "lidarSubscriber", Fig 7.4,
table 7.1).

Two rectangles around the lidar, their sides at ``front`` (a) ahead, ``side`` (b) to the left
and right and ``back`` (c) behind the lidar, measured along the axes of base_link (x forward,
y left, REP-103): the dock zone (aD, bD, cD) and the undock zone (aU, bU, cU). A reading inside a
zone sets its bit of the output code: 0 none, 1 dock zone, 2 undock zone, 3 both.

As in the thesis, each zone is turned once into 360 limits, one per 1-degree bin of beam
direction; each scan is resampled to the same 360 bins (the nearest reading per bin) and compared
with the limits. Bin ``i`` holds the directions [i - 0.5, i + 0.5) degrees from base_link's x
axis, seen from the lidar. Its limit is the LARGEST distance at which a ray of the bin leaves the
rectangle, so every reading inside a zone is flagged whatever its direction within the bin (fail
safe); a reading outside is flagged only when it lies within ``range * BIN_WIDTH`` of the
rectangle (the over-reach of the quantisation, a few millimetres at Leela's zones).

Station mask: the charging station's own body is right in front of a docked robot. Before the
zone test, every return (a finite reading in [range_min, range_max]) whose end point lies within
``margin`` (Euclidean distance) of a known station's body box is taken as no return (+inf, free):
``mask_stations``, with each box's pose in the lidar frame (from tf, map -> lidar, and the
station's pose in the map). Masking only ever turns returns into free readings, so it can hide an
obstacle near a station but never create one; without the boxes' poses nothing is masked.

Unknown directions (REP-117: a NaN reading is no measurement, a finite one below range_min is
invalid): a bin with no usable reading (only NaN or below range_min, or no beam at all) says
nothing about its directions. The RPLidar A1 (and the simulated one) sends 355-362 beams a turn
at irregular angles, so a few single bins are empty in every scan: a run of consecutive empty
bins (circular) at most ``max_unknown_gap`` wide is closed by its neighbours, taking the nearer
range of the two covered bins beside it (``close_gaps``). A wider run is an unknown sector: every
bin lies inside both rectangles (both surround the lidar), so the scan reports both zones (3,
fail safe), with the sector named in ``ScanVerdict.warning``. Masked returns are +inf, a usable
"free" reading, not unknown. ``ZoneClassifier.classify_scan`` judges the readings alone (empty
bins free); ``LidarSafetyCore.on_scan`` applies the rule above.

Frames and units: metres, radians; beam angles in the lidar frame as in sensor_msgs/LaserScan,
turned into base_link directions by the lidar's mounting (``LidarMount``). No rospy here.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.config import dataclass_from_params, in_range, positive
from ..core.geometry import TWO_PI, Transform3D, rotation_from_quaternion
from ..core.obstacle_code import (ALL_ZONES, BOTH_ZONES, DOCK_ZONE, NO_OBSTACLE, TURN_ZONE,  # noqa: F401
                                  UNDOCK_ZONE, UNKNOWN, UNKNOWN_CODE)

N_BINS = 360                      # beams of the thesis' precomputed limits: one per degree
BIN_WIDTH = TWO_PI / N_BINS       # rad
# Bins are widened by this much when their limit is computed, so that a beam whose angle lands
# on a bin boundary after floating-point rounding is still judged by a limit covering it.
_BIN_PAD = 1e-9                   # rad

class Zone(NamedTuple):
    """A rectangle around the lidar, sides parallel to base_link's axes (m, all > 0)."""

    front: float   # a: distance of the front side ahead of the lidar (+x)
    side: float    # b: distance of the left and of the right side (+-y)
    back: float    # c: distance of the back side behind the lidar (-x)

    def corners(self) -> Tuple[Tuple[float, float], ...]:
        """Front left, back left, back right, front right (m, relative to the lidar)."""
        return ((self.front, self.side), (-self.back, self.side),
                (-self.back, -self.side), (self.front, -self.side))


def ray_limit(zone: Zone, angle) -> np.ndarray:
    """Distance (m) from the lidar at which the ray in direction ``angle`` (rad from base_link's
    x axis; a number or an array) leaves the rectangle ``zone``."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        along_x = np.where(c > 0, zone.front / c, np.where(c < 0, zone.back / -c, np.inf))
        along_y = np.where(s != 0, zone.side / np.abs(s), np.inf)
    return np.minimum(along_x, along_y)


def bin_of(angle) -> np.ndarray:
    """Bin index 0..359 of a base_link direction ``angle`` (rad; a number or an array)."""
    index = np.floor(np.asarray(angle, dtype=float) / BIN_WIDTH + 0.5).astype(np.int64)
    return np.mod(index, N_BINS)


def bin_limits(zone: Zone) -> np.ndarray:
    """The 360 precomputed limits of ``zone`` (m): for each bin, the largest distance at which a
    ray of the bin's directions leaves the rectangle.

    Along each side the exit distance grows monotonically towards the corner and falls beyond it,
    so the maximum over a bin is at one of its two edges or at a corner direction inside it.
    """
    centres = np.arange(N_BINS) * BIN_WIDTH
    low = centres - BIN_WIDTH / 2.0 - _BIN_PAD
    high = centres + BIN_WIDTH / 2.0 + _BIN_PAD
    limits = np.maximum(ray_limit(zone, low), ray_limit(zone, high))
    for cx, cy in zone.corners():
        corner = math.atan2(cy, cx)
        # The corner's direction, shifted by whole turns into the bin interval if it fits there.
        shifted = corner + TWO_PI * np.round((centres - corner) / TWO_PI)
        inside = (shifted >= low) & (shifted <= high)
        limits = np.where(inside, np.maximum(limits, math.hypot(cx, cy)), limits)
    return limits


def circle_limits(radius: float, centre_x: float, centre_y: float) -> np.ndarray:
    """The 360 limits (m) of a circle of ``radius`` about (``centre_x``, ``centre_y``) (m,
    relative to the lidar; inside it): for each bin, the largest distance at which a ray of the
    bin's directions leaves the circle (its edges and centre, padded as ``bin_limits``)."""
    centres = np.arange(N_BINS) * BIN_WIDTH
    directions = np.stack([centres - BIN_WIDTH / 2.0 - _BIN_PAD, centres, centres + BIN_WIDTH / 2.0 + _BIN_PAD])
    along = np.cos(directions) * centre_x + np.sin(directions) * centre_y
    inside = radius * radius - centre_x * centre_x - centre_y * centre_y
    exit_distance = along + np.sqrt(np.maximum(along * along + inside, 0.0))
    return np.maximum(exit_distance.max(axis=0), 0.0)


class LidarMount(NamedTuple):
    """How lidar beam angles map to base_link directions: ``yaw + theta`` (upright) or
    ``yaw - theta`` (mounted upside down, ``mirrored``); ``x``, ``y`` (m) the lidar's position in
    base_link (for drawing the zones only: the zones are defined around the lidar)."""

    yaw: float = 0.0
    mirrored: bool = False
    x: float = 0.0
    y: float = 0.0
    tilt: float = 0.0   # rad between the lidar's z axis and base_link's (or its reverse)

    @staticmethod
    def from_quaternion(translation: Sequence[float], quaternion: Sequence[float]) -> "LidarMount":
        """From the transform base_link <- lidar frame (translation m, quaternion x, y, z, w)."""
        r = rotation_from_quaternion(*quaternion)
        mirrored = bool(r[2, 2] < 0.0)
        # Direction of the lidar's x axis in base_link: beam 0 points there.
        yaw = math.atan2(r[1, 0], r[0, 0])
        tilt = math.acos(min(1.0, abs(float(r[2, 2]))))
        return LidarMount(yaw, mirrored, float(translation[0]), float(translation[1]), tilt)

    def to_base(self, theta):
        """Beam angle(s) ``theta`` (rad, lidar frame) -> base_link direction(s) (rad)."""
        theta = np.asarray(theta, dtype=float)
        return self.yaw - theta if self.mirrored else self.yaw + theta


class Resampled(NamedTuple):
    """A scan on the 360 bins: ``nearest`` the minimum usable range per bin (m; inf where the bin
    is free: only +inf or over-range readings, or no usable reading at all)."""

    nearest: np.ndarray
    usable_beams: int      # readings that say something: finite in range, +inf, -inf
    empty_bins: int        # bins without any usable reading (a few single ones are normal: close_gaps)
    covered: Optional[np.ndarray] = None   # bool per bin: it has a usable reading


class Coverage(NamedTuple):
    """A resampled scan's gaps (``close_gaps``): ``nearest`` with every narrow gap closed (m),
    and its unknown sectors: runs of empty bins wider than the allowed gap."""

    nearest: np.ndarray
    unknown_bins: int = 0      # bins in unknown sectors (1 bin = 1 degree)
    sectors: int = 0           # how many unknown sectors
    widest_first: int = -1     # first bin of the widest (counter-clockwise), -1: none
    widest_bins: int = 0       # its width in bins

    def warning(self) -> str:
        """The named reason of a scan reporting both zones for its unknown sectors ("": none)."""
        if not self.unknown_bins:
            return ""
        last = (self.widest_first + self.widest_bins - 1) % N_BINS
        more = (f"; {self.sectors} unknown sectors, {self.unknown_bins} deg in all"
                if self.sectors > 1 else "")
        return (f"unknown sector: {self.widest_bins} deg without usable readings (bins "
                f"{self.widest_first}..{last}{more}): every zone treated as blocked")


def gap_bins(max_gap: float) -> int:
    """How many consecutive empty bins a gap of at most ``max_gap`` (rad) may hold."""
    return int(math.floor(max_gap / BIN_WIDTH + 1e-9))


def close_gaps(nearest: np.ndarray, covered: np.ndarray, max_gap: float) -> Coverage:
    """Close each run of consecutive bins without a usable reading (``~covered``; circular,
    wrapping at 360) that is at most ``max_gap`` (rad) wide with the nearer range of the two
    covered bins beside it; count the wider runs as unknown. ``nearest`` is not changed."""
    empty = np.flatnonzero(~covered).tolist()
    if not empty:
        return Coverage(nearest)
    if len(empty) == N_BINS:
        return Coverage(nearest, N_BINS, 1, 0, N_BINS)
    # The runs (first bin, width) of the few empty bins (a handful in a normal scan: plain
    # Python is quicker than numpy here), a run across bin 0 joined.
    runs = []
    first = last = empty[0]
    for b in empty[1:]:
        if b != last + 1:
            runs.append((first, last - first + 1))
            first = b
        last = b
    runs.append((first, last - first + 1))
    if len(runs) > 1 and runs[0][0] == 0 and last == N_BINS - 1:
        first, width = runs.pop()
        runs[0] = (first, width + runs[0][1])
    limit = gap_bins(max_gap)
    index, left, right = [], [], []     # the bins of the narrow gaps and their two neighbours
    unknown = sectors = widest_first = widest_bins = 0
    for first, width in runs:
        if width <= limit:
            for b in range(first, first + width):
                index.append(b % N_BINS)
                left.append((first - 1) % N_BINS)
                right.append((first + width) % N_BINS)
        else:
            unknown += width
            sectors += 1
            if width > widest_bins:
                widest_first, widest_bins = first, width
    if index:
        closed = nearest.copy()
        if len(index) <= 8:             # the usual few: element by element is quicker
            for b, low, high in zip(index, left, right):
                closed[b] = min(nearest[low], nearest[high])
        else:
            closed[index] = np.minimum(nearest[left], nearest[right])
        nearest = closed
    return Coverage(nearest, unknown, sectors, widest_first if sectors else -1, widest_bins)


def scan_problem(n_ranges: int, angle_min: float, angle_max: float, angle_increment: float,
                 range_min: float, range_max: float) -> Optional[str]:
    """Why a LaserScan header cannot be used (None when it can)."""
    if n_ranges == 0:
        return "scan has zero beams"
    if not all(math.isfinite(v) for v in (angle_min, angle_max, angle_increment)):
        return (f"non-finite angles (angle_min {angle_min}, angle_max {angle_max}, "
                f"angle_increment {angle_increment})")
    if angle_increment == 0.0 and n_ranges > 1:
        return f"angle_increment is 0 with {n_ranges} beams"
    if angle_increment != 0.0:
        expected = (angle_max - angle_min) / angle_increment + 1.0
        if abs(n_ranges - expected) > 1.0:
            return (f"scan has {n_ranges} beams but angle_min {angle_min:.4f}, angle_max "
                    f"{angle_max:.4f}, angle_increment {angle_increment:.6f} imply {expected:.1f}")
    if math.isnan(range_min) or math.isnan(range_max) or range_min < 0.0 or not range_max > range_min:
        return f"range_min {range_min} / range_max {range_max} inconsistent"
    return None


def beam_bins(n: int, angle_min: float, angle_increment: float, mount: LidarMount) -> np.ndarray:
    """Bin index of each of the ``n`` beams of a scan (beam ``j`` at ``angle_min + j *
    angle_increment`` in the lidar frame)."""
    return bin_of(mount.to_base(angle_min + angle_increment * np.arange(n)))


def resample(ranges: Sequence[float], angle_min: float, angle_increment: float,
             range_min: float, range_max: float, mount: LidarMount = LidarMount(),
             bins: Optional[np.ndarray] = None) -> Resampled:
    """Resample one scan's readings to the 360 base_link-direction bins (REP-117 semantics).

    Beam ``j`` points at ``angle_min + j * angle_increment`` in the lidar frame. Per reading:
    finite in [range_min, range_max]: a return at that range; +inf or finite above range_max: no
    return within range (free); -inf: an object too close to measure, taken as range 0 so it is
    inside every zone (fail safe); NaN or finite below range_min: invalid, ignored (a bin with
    only such readings stays inf and is not ``covered``: ``close_gaps`` decides what it means).
    ``bins``: the beams' ``beam_bins``, when the caller has them.
    """
    r = np.asarray(ranges, dtype=float)
    with np.errstate(invalid="ignore"):
        measured = (r >= range_min) & (r <= range_max)           # False for NaN
        free = (r == np.inf) | (r > range_max)
        too_close = r == -np.inf
    usable = measured | free | too_close
    if bins is None:
        bins = beam_bins(r.size, angle_min, angle_increment, mount)
    nearest = np.full(N_BINS, np.inf)
    hits = measured | too_close                 # free readings leave their bin at inf
    if hits.any():
        np.minimum.at(nearest, bins[hits], np.where(too_close, 0.0, r)[hits])
    covered = np.bincount(bins[usable], minlength=N_BINS) > 0
    return Resampled(nearest, int(np.count_nonzero(usable)), int(N_BINS - np.count_nonzero(covered)),
                     covered)


class ZoneClassifier:
    """The precomputed limits of both zones and the 0..3 code of a resampled scan."""

    def __init__(self, dock: Zone, undock: Zone, turn_radius: float = 0.0):
        self.dock = dock
        self.undock = undock
        self.turn_radius = turn_radius
        self.dock_limits = bin_limits(dock)
        self.undock_limits = bin_limits(undock)
        self._turn_limits: dict = {}   # the lidar's (x, y) in base_link -> circle_limits
        self._bins: dict = {}      # (n, angle_min, angle_increment, mount) -> beam_bins, covered

    def turn_limits(self, mount: LidarMount) -> np.ndarray:
        """The turning circle's limits (about base_link, ``turn_radius``) seen from the lidar."""
        key = (mount.x, mount.y)
        limits = self._turn_limits.get(key)
        if limits is None:
            limits = self._turn_limits[key] = circle_limits(self.turn_radius, -mount.x, -mount.y)
        return limits

    def classify(self, nearest: np.ndarray, mount: LidarMount = LidarMount()) -> int:
        """Code of the 360 nearest ranges: a bit per zone with a reading nearer than its limit
        (the turning circle's only with a ``turn_radius``)."""
        code = NO_OBSTACLE
        if (nearest < self.dock_limits).any():
            code |= DOCK_ZONE
        if (nearest < self.undock_limits).any():
            code |= UNDOCK_ZONE
        if self.turn_radius > 0.0 and (nearest < self.turn_limits(mount)).any():
            code |= TURN_ZONE
        return code

    def resample_scan(self, ranges: Sequence[float], angle_min: float, angle_increment: float,
                      range_min: float, range_max: float,
                      mount: LidarMount = LidarMount()) -> Resampled:
        """``resample``, with the beams' bins cached per scan shape."""
        r = np.asarray(ranges, dtype=float)
        bins, _ = self._beam_bins(r.size, angle_min, angle_increment, mount)
        return resample(r, angle_min, angle_increment, range_min, range_max, mount, bins)

    def classify_scan(self, ranges: Sequence[float], angle_min: float, angle_increment: float,
                      range_min: float, range_max: float,
                      mount: LidarMount = LidarMount()) -> Tuple[int, Resampled]:
        """The code of the readings alone: bins without a usable reading count as free here
        (``LidarSafetyCore.on_scan`` adds the unknown-sector rule, ``close_gaps``)."""
        resampled = self.resample_scan(ranges, angle_min, angle_increment, range_min, range_max, mount)
        return self.classify(resampled.nearest, mount), resampled

    def _beam_bins(self, n: int, angle_min: float, angle_increment: float,
                   mount: LidarMount) -> Tuple[np.ndarray, np.ndarray]:
        """``beam_bins`` of a scan's shape and which bins they cover, cached."""
        key = (n, angle_min, angle_increment, mount)
        known = self._bins.get(key)
        if known is None:
            if len(self._bins) > 64:        # scans of ever new shapes: keep the cache small
                self._bins.clear()
            bins = beam_bins(n, angle_min, angle_increment, mount)
            known = self._bins[key] = (bins, np.bincount(bins, minlength=N_BINS) > 0)
        return known

    def all_free(self, n: int, angle_min: float, angle_increment: float, mount: LidarMount) -> Resampled:
        """``resample`` of a scan of ``n`` readings that are all +inf."""
        covered = self._beam_bins(n, angle_min, angle_increment, mount)[1]
        return Resampled(np.full(N_BINS, np.inf), n, int(N_BINS - np.count_nonzero(covered)), covered)


class StationBox(NamedTuple):
    """A station's body in the station frame (m): x in [x_min, x_max], y in [y_min, y_max], any
    height (Station.body(): x from -depth to the face, y across the face)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def distance(self, x, y) -> np.ndarray:
        """Euclidean distance (m) of the point(s) (x, y), station frame, from the box; 0 inside."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        dx = np.maximum(np.maximum(self.x_min - x, x - self.x_max), 0.0)
        dy = np.maximum(np.maximum(self.y_min - y, y - self.y_max), 0.0)
        return np.hypot(dx, dy)


class MaskResult(NamedTuple):
    """``ranges`` the scan's readings with the masked returns set to +inf; ``masked`` how many."""

    ranges: np.ndarray
    masked: int


def in_stations(points: np.ndarray, stations: Sequence[Tuple[StationBox, Transform3D]],
                margin: float, inverted: bool = False) -> np.ndarray:
    """Which of the finite ``points`` (n, 3), lidar frame, lie within ``margin`` (m, >= 0) of a
    station body: ``stations`` pairs each box with its pose in the lidar frame (lidar_T_station;
    any rigid 3D pose: a lidar mounted upside down or tilted is handled by the rotation). Heights
    are ignored (the box is a prism). ``inverted``: the poses are station_T_lidar instead (the
    caller has them at hand)."""
    inside = np.zeros(len(points), dtype=bool)
    for box, pose in stations:
        station_T_lidar = pose if inverted else pose.inverse()
        local = points @ station_T_lidar.rotation.T + station_T_lidar.translation
        inside |= box.distance(local[:, 0], local[:, 1]) <= margin
    return inside


def _floor_distance(box: StationBox, station_T_lidar: Transform3D) -> float:
    """Floor distance (m) of the lidar from ``box`` (plain floats)."""
    x, y = float(station_T_lidar.translation[0]), float(station_T_lidar.translation[1])
    return math.hypot(max(box.x_min - x, x - box.x_max, 0.0), max(box.y_min - y, y - box.y_max, 0.0))


def mask_stations(ranges: Sequence[float], angle_min: float, angle_increment: float,
                  range_min: float, range_max: float,
                  stations: Sequence[Tuple[StationBox, Transform3D]], margin: float,
                  inverted: bool = False) -> MaskResult:
    """The scan's readings with every return inside a station body inflated by ``margin`` set
    to +inf (no return, free). Only returns (finite, in [range_min, range_max]) are masked: NaN,
    +-inf and out-of-range readings keep their meaning (-inf still flags both zones)."""
    r = np.array(ranges, dtype=float)
    if not stations or r.size == 0:
        return MaskResult(r, 0)
    with np.errstate(invalid="ignore"):
        returns = np.flatnonzero((r >= range_min) & (r <= range_max))
    if returns.size == 0:
        return MaskResult(r, 0)
    values = r[returns]
    # station_T_lidar of each box; a box farther from the lidar than the farthest return plus
    # the margin cannot hold a return: left out (exact: a return is within its range of the
    # lidar, and the boxes are prisms, so its floor distance is too).
    farthest = float(values.max()) + margin + 1e-6
    stations = [(box, pose if inverted else pose.inverse()) for box, pose in stations]
    stations = [(box, pose) for box, pose in stations if _floor_distance(box, pose) <= farthest]
    if not stations:
        return MaskResult(r, 0)
    theta = angle_min + angle_increment * returns
    points = np.zeros((returns.size, 3))
    points[:, 0] = values * np.cos(theta)
    points[:, 1] = values * np.sin(theta)
    hide = returns[in_stations(points, stations, margin, inverted=True)]
    r[hide] = np.inf
    return MaskResult(r, int(hide.size))


def station_pose_3d(x: float, y: float, yaw: float) -> Transform3D:
    """map_T_station as a 3D transform (a Pose2D on the floor)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return Transform3D(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                       np.array([x, y, 0.0]))


class ScanMonitor:
    """Scan bookkeeping of the node, with time passed in (s): accepted and rejected counts, the
    accepted-scan rate, and silence (no accepted scan for more than ``timeout``, counted from
    the start too). Rejected scans do not count as signs of life: a lidar that sends only
    unusable scans is as silent as one that sends none."""

    def __init__(self, timeout: float, now: float, rate_window: float = 3.0):
        self.timeout = timeout
        self.rate_window = rate_window
        self.last_accepted = now
        self.accepted = 0
        self.rejected = 0
        self.last_problem = ""
        self._stamps: Deque[float] = deque()

    def accept(self, now: float) -> None:
        self.accepted += 1
        self.last_accepted = now
        self._stamps.append(now)
        self._trim(now)

    def reject(self, problem: str) -> None:
        self.rejected += 1
        self.last_problem = problem

    def silent(self, now: float) -> bool:
        if now < self.last_accepted:        # the clock jumped back (simulation restarted)
            self.last_accepted = now
            self._stamps.clear()
        return now - self.last_accepted > self.timeout

    def rate(self, now: float) -> float:
        """Accepted scans per second over the last ``rate_window`` seconds (0 if fewer than 2)."""
        self._trim(now)
        if len(self._stamps) < 2 or self._stamps[-1] <= self._stamps[0]:
            return 0.0
        return (len(self._stamps) - 1) / (self._stamps[-1] - self._stamps[0])

    def _trim(self, now: float) -> None:
        while self._stamps and (self._stamps[0] < now - self.rate_window or self._stamps[0] > now):
            self._stamps.popleft()


@dataclass
class LidarSafetyParams:
    """Parameters of the lidarSafety node (m, s, Hz, rad). The defaults, with their units and
    reasons, are written to config/lidar_safety.yaml from here (leela_docking.params.config_files)."""

    aD: float = 0.35              # m, dock zone front (ahead of the lidar): the robot drives forward
                                  #    while approaching and mating; 17 cm ahead of the body's front =
                                  #    the ~10 cm stopping distance at the 0.25 m/s cruise (a scan and a
                                  #    control period of latency, the motors' lag; 4.5 cm at 0.10 m/s,
                                  #    where the approach slows down near the station) plus ~7 cm for
                                  #    something moving towards the robot. Needs the mask (the face is
                                  #    nearer at contact). Anything beside the station within 17 cm
                                  #    ahead of its face and 20 cm (bD) of the lidar also stops the
                                  #    mating: a wall behind a 0.20 m deep station is 0.38 m away,
                                  #    outside.
    bD: float = 0.20              # m, dock zone sides (left and right): 6 cm beside the body, for the
                                  #    approach's curves (turns in place are judged by the turning
                                  #    circle, turn_clearance, not by these rectangles)
    cD: float = 0.17              # m, dock zone back (behind the lidar), 1 cm short of the body's back
                                  #    (0.18 m): driving forward, what is behind does not matter (the
                                  #    back-off after a failed mating uses the undock zone); only
                                  #    something over the body is flagged. A wall 0.3 m behind a robot
                                  #    that starts its approach there does not stop it
    aU: float = 0.17              # m, undock zone front, 1 cm short of the body's front (0.18 m): the
                                  #    robot backs away from what is in front (the station); only
                                  #    something over the body (a hand) is flagged. It also lets an
                                  #    aligned robot undock without the mask.
    bU: float = 0.20              # m, undock zone sides: 6 cm beside the body, the robot backs out
                                  #    straight
    cU: float = 0.45              # m, undock zone back: 27 cm behind the body while backing out at
                                  #    0.10 m/s, the 4.5 cm stopping distance plus room for someone
                                  #    walking up behind

    scan_timeout: float = 0.5     # s without a usable scan (none, or only rejected ones) -> 3, both
                                  #   zones (fail safe); the RPLidar A1 scans at 5.5-10 Hz, so ~3 scans
                                  #   missed
    silence_rate: float = 10.0    # Hz, rate of the 3s published while the lidar is silent (the core's
                                  #   10 Hz)
    base_frame: str = "base_link"  # the robot frame whose axes (x forward, y left) the zones' sides
                                   #   follow
    max_tilt: float = 0.1         # rad, a lidar tilted more than this from level is warned about (the
                                  #   zones use its beams' directions projected onto the floor)
    max_unknown_gap: float = 0.05  # rad (~3 deg; 0.05 holds 2 bins), a run of 1-degree bins without a
                                   #   usable reading (NaN or below range_min: no measurement, REP-117;
                                   #   or no beam) at most this wide takes the nearer range of the two
                                   #   bins beside it: the A1's 355-362 beams a turn at irregular angles
                                   #   leave single bins empty in every scan. A wider run is unknown:
                                   #   both zones, 3 (fail safe: a NaN sector behind a robot backing out
                                   #   must not read as clear)
    turn_clearance: float = 0.03  # m beyond the circle the body's corners sweep turning in place about
                                  #    base_link (its radius from the URDF's base_link box: 0.228 m):
                                  #    a return inside sets bit 4 (TURN_ZONE) of obstacle_detected, which
                                  #    gates the core's turns in place (the rectangles gate driving)
    publish_zones: bool = True    # visualization_msgs/Marker (LINE_LIST) of both rectangles on ~zones,
                                  #   for rviz

    mask_stations: bool = True    # mask the known stations' returns out of both zones
    stations_file: str = ""       # stations to mask; "" = this package's config/stations.yaml (give it
                                  #   the file leela_docking_core reads, if another)
    station_mask_margin: float = 0.06  # m, each station body inflated by this much: amcl's few-cm
                                       #   localisation error (3-4 cm near the station), the A1's range
                                       #   noise (~1 %: 4 mm at 0.4 m) and the mask's tf lag (<= 2 cm,
                                       #   mask_tf_max_age); obstacles within it of a station are not
                                       #   seen
    map_frame: str = "map"        # frame of the stations' poses (amcl's global frame)
    mask_tf_max_age: float = 0.2  # s, without map -> lidar at the scan's stamp the latest transform is
                                  #   used if at most this far from it (odometry at >= 5 Hz): <= 2 cm
                                  #   at 0.10 m/s; older (localisation stalled) -> no mask, fail safe
    # During a goal the core publishes where the markers put its station (docking_station_observed):
    # the mask follows that pose when it lies within these of the stations file's, and keeps the
    # file's otherwise: markers alone (a reflection, a second sheet) must not carry the mask far
    # over what may be a real obstacle.
    station_follow_distance: float = 0.30  # m
    station_follow_angle: float = 0.35     # rad (20 deg)

    @staticmethod
    def from_params(source, prefix: str = "") -> "LidarSafetyParams":
        checks = {name: positive for name in ("aD", "bD", "cD", "aU", "bU", "cU", "scan_timeout",
                                              "silence_rate", "mask_tf_max_age")}
        checks["max_tilt"] = in_range(0.0, math.pi / 2, high_open=True, note="rad (pi/2)")
        checks["max_unknown_gap"] = in_range(0.0, math.pi, low_open=True, high_open=True, note="rad (pi)")
        checks["station_mask_margin"] = in_range(0.0, 0.5)
        checks["turn_clearance"] = in_range(0.0, 0.5)
        checks["station_follow_distance"] = in_range(0.0, 1.0)
        checks["station_follow_angle"] = in_range(0.0, math.pi / 2, note="rad (pi/2)")
        return dataclass_from_params(LidarSafetyParams, source, prefix=prefix, checks=checks)

    def dock_zone(self) -> Zone:
        return Zone(self.aD, self.bD, self.cD)

    def undock_zone(self) -> Zone:
        return Zone(self.aU, self.bU, self.cU)


class ScanVerdict(NamedTuple):
    """What one scan did: its code (None: the scan was rejected, the output is unchanged), why it
    was rejected, how many returns the station mask removed (-1: the mask was off), the scan on
    the bins (as resampled, before ``close_gaps``) and ``warning``, the named reason of a code
    forced to 3 by an unknown sector ("" otherwise)."""

    code: Optional[int]
    problem: str
    masked: int
    resampled: Optional[Resampled]
    warning: str = ""


class LidarSafetyCore:
    """lidarSafety between ROS messages: check, mask, classify one scan; silence over time.

    Shared by the lidarSafety node and the verifier's lockstep world, so both judge scans alike.
    ``stations`` are the known station bodies (``Station``s); time in s on the caller's clock.
    """

    def __init__(self, params: LidarSafetyParams, stations: Sequence = (), now: float = 0.0,
                 robot_radius: float = 0.0):
        """``robot_radius`` (m): the circle the body sweeps turning in place (RobotGeometry.radius;
        0: no TURN_ZONE bit, the thesis' 0..3)."""
        self.p = params
        turn_radius = robot_radius + params.turn_clearance if robot_radius > 0.0 else 0.0
        self.classifier = ZoneClassifier(params.dock_zone(), params.undock_zone(), turn_radius)
        self.unknown_code = UNKNOWN_CODE if turn_radius > 0.0 else BOTH_ZONES   # fail safe
        self.monitor = ScanMonitor(params.scan_timeout, now)
        self._known = ([(getattr(s, "name", ""), StationBox(*s.body()), station_pose_3d(*s.pose)) for s in stations]
                       if params.mask_stations else [])
        self.mask_only(None)

    def mask_only(self, name: Optional[str]) -> None:
        """Mask only the body of station ``name`` (the one the core docks to or undocks from:
        every other station's body is an obstacle like any other), at its stations file pose;
        None or an unknown name: every known station's."""
        chosen = [k for k in self._known if k[0] == name]
        self.masked_station = name if chosen else None
        self.followed: Optional[Tuple[float, float, float]] = None   # (x, y, yaw) in the map, if any
        self._mask([(box, pose) for _, box, pose in (chosen or self._known)])

    def _mask(self, stations) -> None:
        self.stations = stations
        self._station_T_map = [(box, pose.inverse()) for box, pose in stations]

    def follow(self, name: str, x: float, y: float, yaw: float) -> str:
        """The masked station ``name`` seen at (x, y, yaw) in the map (the core's markers): mask its
        body there. Returns "" when followed, else why not (another or no station masked, not
        finite, or beyond station_follow_distance / _angle of its file pose: the mask stays)."""
        known = [k for k in self._known if k[0] == name]
        if self.masked_station is None or name != self.masked_station or not known:
            return f"station {name!r} is not the one masked ({self.masked_station!r})"
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            return f"station {name!r} observed at a non-finite pose"
        _, box, file_pose = known[0]
        fx, fy = float(file_pose.translation[0]), float(file_pose.translation[1])
        fyaw = math.atan2(float(file_pose.rotation[1, 0]), float(file_pose.rotation[0, 0]))
        distance = math.hypot(x - fx, y - fy)
        angle = abs(math.atan2(math.sin(yaw - fyaw), math.cos(yaw - fyaw)))
        if distance > self.p.station_follow_distance or angle > self.p.station_follow_angle:
            return (f"station {name!r} observed {distance:.2f} m / {math.degrees(angle):.1f} deg from its "
                    f"stations file pose, beyond station_follow_distance {self.p.station_follow_distance:g} m "
                    f"/ station_follow_angle {self.p.station_follow_angle:g} rad: masked where the file says")
        self.followed = (x, y, yaw)
        self._mask([(box, station_pose_3d(x, y, yaw))])
        return ""

    def on_scan(self, now: float, ranges: Sequence[float], angle_min: float, angle_max: float,
                angle_increment: float, range_min: float, range_max: float, mount: LidarMount,
                map_T_lidar: Optional[Transform3D]) -> ScanVerdict:
        """Judge one scan. ``map_T_lidar`` None: no localisation, nothing is masked."""
        problem = scan_problem(len(ranges), angle_min, angle_max, angle_increment, range_min, range_max)
        if problem:
            self.monitor.reject(problem)
            return ScanVerdict(None, problem, -1, None)
        masked = -1
        ranges = np.asarray(ranges, dtype=float)
        if ranges.size and ranges.min() == math.inf:
            # Every reading +inf (no NaN either): nothing to mask, every beam free; only bins
            # without a beam can be unknown.
            self.monitor.accept(now)
            resampled = self.classifier.all_free(ranges.size, angle_min, angle_increment, mount)
            warning = close_gaps(resampled.nearest, resampled.covered, self.p.max_unknown_gap).warning()
            return ScanVerdict(self.unknown_code if warning else NO_OBSTACLE, "",
                               0 if self.stations and map_T_lidar is not None else -1, resampled, warning)
        if self.stations and map_T_lidar is not None:
            masked = 0
            with np.errstate(invalid="ignore"):
                has_returns = bool(((ranges >= range_min) & (ranges <= range_max)).any())
            if has_returns:
                boxes = [(box, station_T_map.compose(map_T_lidar)) for box, station_T_map in self._station_T_map]
                result = mask_stations(ranges, angle_min, angle_increment, range_min, range_max, boxes,
                                       self.p.station_mask_margin, inverted=True)
                ranges, masked = result.ranges, result.masked
        resampled = self.classifier.resample_scan(ranges, angle_min, angle_increment,
                                                  range_min, range_max, mount)
        if resampled.usable_beams == 0:
            problem = (f"none of the {len(ranges)} readings is usable (all NaN or below "
                       f"range_min {range_min})")
            self.monitor.reject(problem)
            return ScanVerdict(None, problem, masked, resampled)
        self.monitor.accept(now)
        coverage = close_gaps(resampled.nearest, resampled.covered, self.p.max_unknown_gap)
        if coverage.unknown_bins:
            return ScanVerdict(self.unknown_code, "", masked, resampled, coverage.warning())
        return ScanVerdict(self.classifier.classify(coverage.nearest, mount), "", masked, resampled)

    def silent(self, now: float) -> bool:
        """No usable scan for more than scan_timeout: the output must be ``unknown_code``."""
        return self.monitor.silent(now)
