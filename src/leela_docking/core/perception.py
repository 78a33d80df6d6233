"""The robot's pose in the station frame from marker observations, and its filter over time.

Pipeline: a marker detection (camera optical frame) -> ``MarkerObservation`` (planar, base_link)
-> ``estimate_station_in_base`` (all visible markers of one station fused) -> ``StationTracker``
(the station's pose in the odom frame, smoothed, propagated by odometry between detections).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import List, NamedTuple, Optional, Sequence, Tuple


from .geometry import Pose2D, Transform3D, circular_mean, is_finite, rigid_fit_2d, wrap_angle
from .station import Station


class MarkerObservation(NamedTuple):
    """One station marker seen from base_link, projected on the floor plane.

    ``x, y``: marker centre in base_link (m). ``normal_yaw``: heading in base_link of the marker's
    face normal (its z axis, pointing out of the station), rad.
    """

    marker_id: int
    x: float
    y: float
    normal_yaw: float


def observation_from_camera(marker_id: int, base_T_camera: Transform3D,
                            camera_T_marker: Transform3D) -> Optional[MarkerObservation]:
    """Project a 3D marker pose seen by the camera onto base_link's floor plane.

    Returns None when the pose is not finite or the marker's normal is (nearly) vertical, so no
    planar heading can be read from it.
    """
    rotation, translation = camera_T_marker.rotation.tolist(), camera_T_marker.translation.tolist()
    if not is_finite(*rotation[0], *rotation[1], *rotation[2], *translation):
        return None
    # base_T_marker = base_T_camera * camera_T_marker, its x, y and z axis only (plain floats: a
    # frame has a few markers).
    (b00, b01, b02), (b10, b11, b12) = base_T_camera.rotation[:2].tolist()
    nx, ny, nz = rotation[0][2], rotation[1][2], rotation[2][2]
    normal_x, normal_y = b00 * nx + b01 * ny + b02 * nz, b10 * nx + b11 * ny + b12 * nz
    if math.hypot(normal_x, normal_y) < 0.3:  # normal more than ~73 deg from the floor plane
        return None
    tx, ty, tz = translation
    bx, by = base_T_camera.translation[:2].tolist()
    return MarkerObservation(marker_id, b00 * tx + b01 * ty + b02 * tz + bx,
                             b10 * tx + b11 * ty + b12 * tz + by, math.atan2(normal_y, normal_x))


class StationEstimate(NamedTuple):
    """The station's pose in base_link and what it was computed from."""

    base_T_station: Pose2D
    marker_ids: Tuple[int, ...]
    centre_seen: bool


def estimate_station_in_base(station: Station,
                             observations: Sequence[MarkerObservation]) -> Optional[StationEstimate]:
    """Fuse every visible marker of ``station`` into one station pose in base_link.

    One marker: its position and face normal give the pose. Several: the heading is the circular
    mean of the rigid fit of the marker centres (precise, as the baseline is wide) and of the face
    normals (noisy, one per marker), the fit weighted by its baseline; the position then follows
    from the centroid. Observations of other stations' markers are ignored. Returns None when no
    marker of the station is in ``observations``.
    """
    pairs = [(station.marker(o.marker_id), o) for o in observations]
    pairs = [(m, o) for m, o in pairs if m is not None and is_finite(o.x, o.y, o.normal_yaw)]
    if not pairs:
        return None
    # Marker centres in the station frame (face plane, x = 0) and as observed in base_link.
    model_y = [m.y for m, _ in pairs]
    seen_x, seen_y = [o.x for _, o in pairs], [o.y for _, o in pairs]
    yaws = [o.normal_yaw for _, o in pairs]
    weights = [1.0] * len(pairs)
    if len(pairs) >= 2:
        baseline = max(model_y) - min(model_y)
        if baseline > 1e-3:
            yaws.append(rigid_fit_2d([(0.0, y) for y in model_y], list(zip(seen_x, seen_y))).yaw)
            # A 0.1 m baseline fits heading several times better than one marker's normal.
            weights.append(4.0 * len(pairs) * baseline / 0.1)
    yaw = circular_mean(yaws, weights)
    c, s = math.cos(yaw), math.sin(yaw)
    n = len(pairs)
    cm, co = (0.0, sum(model_y) / n), (sum(seen_x) / n, sum(seen_y) / n)
    base_T_station = Pose2D(co[0] - (c * cm[0] - s * cm[1]), co[1] - (s * cm[0] + c * cm[1]), yaw)
    ids = tuple(sorted(m.id for m, _ in pairs))
    return StationEstimate(base_T_station, ids, station.centre_marker_id in ids)


class PoseHistory:
    """Recent odometry poses by time, to know where the robot was when a camera frame was taken."""

    def __init__(self, horizon: float = 2.0):
        self.horizon = horizon
        self._times: List[float] = []
        self._poses: List[Pose2D] = []

    def add(self, stamp: float, pose: Pose2D) -> None:
        if self._times and stamp < self._times[-1]:
            self.clear()  # time jumped back (simulation restart, bag loop)
        self._times.append(stamp)
        self._poses.append(pose)
        cut = bisect.bisect_left(self._times, stamp - self.horizon)
        if cut > 0:
            del self._times[:cut], self._poses[:cut]

    def clear(self) -> None:
        self._times.clear()
        self._poses.clear()

    @property
    def latest(self) -> Optional[Tuple[float, Pose2D]]:
        return (self._times[-1], self._poses[-1]) if self._times else None

    def at(self, stamp: float, tolerance: float = 0.5) -> Optional[Pose2D]:
        """Pose interpolated at ``stamp``; the nearest end when outside by at most ``tolerance``
        (s: odometry and camera frames arrive with their own delays)."""
        if not self._times:
            return None
        i = bisect.bisect_left(self._times, stamp)
        if i == 0:
            return self._poses[0] if self._times[0] - stamp <= tolerance else None
        if i == len(self._times):
            return self._poses[-1] if stamp - self._times[-1] <= tolerance else None
        t0, t1 = self._times[i - 1], self._times[i]
        p0, p1 = self._poses[i - 1], self._poses[i]
        f = 0.0 if t1 <= t0 else (stamp - t0) / (t1 - t0)
        return Pose2D(p0.x + f * (p1.x - p0.x), p0.y + f * (p1.y - p0.y),
                      wrap_angle(p0.yaw + f * wrap_angle(p1.yaw - p0.yaw)))


@dataclass
class TrackerParams:
    smoothing: float = 0.4        # weight of a new detection in the filtered station pose (0..1]
    reset_distance: float = 0.25  # m: a detection this far from the estimate restarts the filter
    reset_angle: float = 0.35     # rad: likewise for heading
    single_marker_yaw_weight: float = 1.0  # x smoothing for the heading of a one-marker detection
    # Once confident (this many detections agreed), a detection this far from the estimate is a
    # contradiction (a reflection, a second sheet with the same ids): dropped, unless such
    # detections persist, none agreeing, for contradiction_persist s (the station really moved).
    # The position gate widens with the square of the range, as the camera's depth noise does;
    # the heading gate applies to fits of two or more markers (one marker's normal is noisier).
    confident_after: int = 5
    gate_distance: float = 0.08   # m at the camera ...
    gate_distance_per_m2: float = 0.02   # ... plus this x range^2 (m/m^2): 0.16 m at 2 m
    gate_angle: float = 0.17      # rad (10 deg)
    contradiction_persist: float = 3.0   # s


class StationTracker:
    """The station's pose in the odom frame, filtered over detections.

    The station does not move, so in the odom frame consecutive detections should agree up to
    noise and odometry drift: an exponential filter smooths them. Until it is confident, a
    detection far from the estimate restarts it (a mistaken first view must not stick); once
    confident, one beyond the gate is dropped as a contradiction, and only contradictions that
    persist with nothing agreeing restart it. Between detections the robot's pose in the station
    frame follows from odometry alone.
    """

    def __init__(self, params: TrackerParams = TrackerParams()):
        self.params = params
        self.odom_T_station: Optional[Pose2D] = None
        self.last_seen = -math.inf
        self.last_centre_seen = -math.inf
        self.last_fit_seen = -math.inf    # time of the last detection of two or more markers
        self.markers_visible = 0
        self.agreed = 0                   # detections merged since the estimate (re)started
        self.contradicting_since: Optional[float] = None   # first of the contradictions running now
        self.contradictions = 0           # detections dropped as contradicting, since start-up

    def reset(self) -> None:
        self.odom_T_station = None
        self.last_seen = self.last_centre_seen = self.last_fit_seen = -math.inf
        self.markers_visible = 0
        self.agreed = 0
        self.contradicting_since = None

    def no_detection(self) -> None:
        """A camera frame was processed and no marker of the station was in it."""
        self.markers_visible = 0

    def update(self, stamp: float, odom_T_base: Pose2D, estimate: StationEstimate) -> bool:
        """Merge one detection; False when it was dropped as a contradiction (see TrackerParams)."""
        p = self.params
        measured = odom_T_base.compose(estimate.base_T_station)
        current = self.odom_T_station
        a = p.smoothing
        if current is not None and self.agreed >= p.confident_after:
            off = math.hypot(measured.x - current.x, measured.y - current.y)
            turned = abs(wrap_angle(measured.yaw - current.yaw)) if len(estimate.marker_ids) >= 2 else 0.0
            seen = estimate.base_T_station
            gate = p.gate_distance + p.gate_distance_per_m2 * (seen.x * seen.x + seen.y * seen.y)
            if off > gate or turned > p.gate_angle:
                if self.contradicting_since is None or stamp < self.contradicting_since:
                    self.contradicting_since = stamp
                if stamp - self.contradicting_since < p.contradiction_persist:
                    self.contradictions += 1
                    return False
                current = None           # persisted with nothing agreeing: the station moved
            self.contradicting_since = None
        if (current is None
                or math.hypot(measured.x - current.x, measured.y - current.y) > p.reset_distance
                or abs(wrap_angle(measured.yaw - current.yaw)) > p.reset_angle):
            self.odom_T_station = measured
            self.agreed = 0
        else:
            # One marker's heading is its face normal alone, several times noisier than the fit
            # of several markers' centres: it moves the filtered heading less.
            a_yaw = a * (self.params.single_marker_yaw_weight if len(estimate.marker_ids) < 2 else 1.0)
            self.odom_T_station = Pose2D(current.x + a * (measured.x - current.x),
                                         current.y + a * (measured.y - current.y),
                                         wrap_angle(current.yaw + a_yaw * wrap_angle(measured.yaw - current.yaw)))
        self.last_seen = max(self.last_seen, stamp)
        if estimate.centre_seen:
            self.last_centre_seen = max(self.last_centre_seen, stamp)
        if len(estimate.marker_ids) >= 2:
            self.last_fit_seen = max(self.last_fit_seen, stamp)
        self.markers_visible = len(estimate.marker_ids)
        self.agreed += 1
        return True

    def station_T_base(self, odom_T_base: Pose2D) -> Optional[Pose2D]:
        """The robot's pose in the station frame now, or None if the station was never seen."""
        if self.odom_T_station is None:
            return None
        return self.odom_T_station.inverse().compose(odom_T_base)
