"""What the marker detector would report: visibility and noise of the station markers (thesis 6,
7.3.1 fake_marker; noise is the project's addition).

Frames: the camera is an optical frame (REP-103: z forward, x right, y down). A marker frame is
as in msg/ArMarker.msg: origin at the marker centre, x right and y up for a viewer facing the
marker, z out of the face toward the viewer. In the station frame (x out of the face, y left of
the normal, z up) the marker axes are therefore x_m = +y_s, y_m = +z_s, z_m = +x_s.

A marker is seen when (all checks, each a parameter):
- its centre is in front of the camera and its distance is within Table 6.3's detection range
  for the marker size (``detection_range``),
- the angle between its normal and the ray to the camera is <= ``max_view_angle_deg``,
- all four corners (``require_all_corners``, the strict default: Alvar needs the whole border) or
  its centre are inside the horizontal x vertical field of view,
- it survives a random dropout, raised while the camera turns faster than ``blur_angular_speed``
  (Fig 6.10: detection degrades above 0.15 rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, List, NamedTuple, Optional, Tuple

import numpy as np

from ..config import in_range, non_negative, positive, probability
from ..geometry import Transform3D
from ..station import Station, StationMarker

# Thesis Table 6.3 (Alvar): marker side (m) -> detection range d_min, d_max (m).
DETECTION_RANGE_TABLE: Tuple[Tuple[float, float, float], ...] = (
    (0.030, 0.045, 1.65),
    (0.040, 0.063, 2.08),
    (0.050, 0.075, 2.50),
    (0.060, 0.090, 3.06),
    (0.080, 0.119, 4.30),
    (0.100, 0.148, 5.36),
)

@dataclass
class CameraParams:
    """Camera and detector model (degrees where named, otherwise SI)."""

    horizontal_fov_deg: float = 60.0        # deg, full horizontal field of view (720p webcam)
    vertical_fov_deg: float = 36.0          # deg, full vertical field of view
    max_view_angle_deg: float = 80.0        # deg, marker normal vs ray to the camera (thesis 6)
    require_all_corners: bool = True        # all four corners in the image (else only the centre)
    range_scale: float = 1.0                # 1, multiplies Table 6.3's d_max (worse light < 1)
    position_noise_along: float = 0.004     # 1/m, sigma along the view ray = k * d^2 (m)
    position_noise_lateral: float = 0.0015  # 1/m, sigma across the view ray = k * d^2 (m)
    position_noise_floor: float = 0.001     # m, sigma added (in quadrature) at every distance
    rotation_noise_deg: float = 1.0         # deg, sigma of the rotation about each marker axis ...
    rotation_noise_deg_per_m: float = 3.0   # deg/m, ... plus this much per metre of distance
    dropout: float = 0.03                   # 1, probability that a visible marker is missed
    blur_angular_speed: float = 0.15        # rad/s, camera yaw rate above which detection degrades
    blur_dropout_per_rad_s: float = 2.0     # 1/(rad/s), extra dropout per rad/s above that rate
    # The real camera sits a little off its calibrated mount (URDF): one error per run, drawn
    # from these sigmas, which no filter removes - the main source of lateral error at contact.
    mount_yaw_error_deg: float = 0.5        # deg, sigma of the camera's yaw off its nominal mount
    mount_lateral_error: float = 0.002      # m, sigma of its sideways offset


CAMERA_CHECKS = {
    "horizontal_fov_deg": in_range(0, 180, low_open=True, high_open=True),
    "vertical_fov_deg": in_range(0, 180, low_open=True, high_open=True),
    "max_view_angle_deg": in_range(0, 90, low_open=True),
    "range_scale": positive,
    "position_noise_along": non_negative,
    "position_noise_lateral": non_negative,
    "position_noise_floor": non_negative,
    "mount_yaw_error_deg": non_negative,
    "mount_lateral_error": non_negative,
    "rotation_noise_deg": non_negative,
    "rotation_noise_deg_per_m": non_negative,
    "dropout": probability,
    "blur_angular_speed": non_negative,
    "blur_dropout_per_rad_s": non_negative,
}


class MarkerObservation(NamedTuple):
    """One detected marker: its id and its pose in the camera optical frame."""

    marker_id: int
    camera_T_marker: Transform3D


def detection_range(marker_size: float) -> Tuple[float, float]:
    """(d_min, d_max) in m for a square marker of side ``marker_size`` (m): Table 6.3,
    interpolated linearly in the size and extrapolated linearly from the nearest segment."""
    if not (marker_size > 0 and math.isfinite(marker_size)):
        raise ValueError(f"marker_size must be a positive number of metres, got {marker_size!r}")
    table = DETECTION_RANGE_TABLE
    if marker_size <= table[0][0]:
        lo, hi = table[0], table[1]
    elif marker_size >= table[-1][0]:
        lo, hi = table[-2], table[-1]
    else:
        i = next(i for i in range(1, len(table)) if marker_size <= table[i][0])
        lo, hi = table[i - 1], table[i]
    t = (marker_size - lo[0]) / (hi[0] - lo[0])
    d_min = lo[1] + t * (hi[1] - lo[1])
    d_max = lo[2] + t * (hi[2] - lo[2])
    return max(0.0, d_min), max(0.0, d_max)


def map_T_marker(station: Station, marker: StationMarker) -> Transform3D:
    """The marker frame in the map (3D; the station stands on the floor, z = 0)."""
    c, s = math.cos(station.pose.yaw), math.sin(station.pose.yaw)
    map_R_station = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    map_T_station = Transform3D(map_R_station, np.array([station.pose.x, station.pose.y, 0.0]))
    return map_T_station.compose(marker.station_T_marker())


def rotation_from_vector(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis * angle, rad): Rodrigues' formula."""
    rotvec = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rotvec / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx)


def marker_visible(camera_T_marker: Transform3D, marker_size: float, params: CameraParams) -> bool:
    """The geometric checks (range, view angle, field of view) for the true marker pose."""
    centre = camera_T_marker.translation
    distance = float(np.linalg.norm(centre))
    if centre[2] <= 0.0 or distance <= 0.0:
        return False
    d_min, d_max = detection_range(marker_size)
    if not d_min <= distance <= d_max * params.range_scale:
        return False
    normal = camera_T_marker.rotation[:, 2]
    cos_view = float(np.dot(normal, -centre / distance))
    if cos_view < math.cos(math.radians(params.max_view_angle_deg)):
        return False
    half = marker_size / 2.0
    points = ([camera_T_marker.apply((sx * half, sy * half, 0.0)) for sx in (-1, 1) for sy in (-1, 1)]
              if params.require_all_corners else [centre])
    tan_h = math.tan(math.radians(params.horizontal_fov_deg) / 2.0)
    tan_v = math.tan(math.radians(params.vertical_fov_deg) / 2.0)
    for p in points:
        if p[2] <= 0.0 or abs(p[0]) > tan_h * p[2] or abs(p[1]) > tan_v * p[2]:
            return False
    return True


def add_noise(camera_T_marker: Transform3D, params: CameraParams,
              rng: np.random.Generator) -> Transform3D:
    """The true pose with gaussian position noise (growing with d^2, mostly along the view ray)
    and gaussian rotation noise about the marker's own axes (growing with d)."""
    t = camera_T_marker.translation
    d = float(np.linalg.norm(t))
    along = t / d
    # Two unit vectors across the view ray.
    helper = np.array([0.0, 1.0, 0.0]) if abs(along[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    across1 = np.cross(along, helper)
    across1 /= np.linalg.norm(across1)
    across2 = np.cross(along, across1)
    s_along = math.hypot(params.position_noise_along * d * d, params.position_noise_floor)
    s_lat = math.hypot(params.position_noise_lateral * d * d, params.position_noise_floor)
    noisy_t = (t + along * rng.normal(0.0, s_along) * (s_along > 0)
               + across1 * rng.normal(0.0, s_lat) * (s_lat > 0)
               + across2 * rng.normal(0.0, s_lat) * (s_lat > 0))
    s_rot = math.radians(params.rotation_noise_deg + params.rotation_noise_deg_per_m * d)
    rotation = camera_T_marker.rotation
    if s_rot > 0.0:
        rotation = rotation @ rotation_from_vector(rng.normal(0.0, s_rot, 3))
    return Transform3D(rotation, noisy_t)


def mount_error(params, rng: np.random.Generator) -> Transform3D:
    """nominal_camera_T_true_camera: a random yaw (about the optical y axis, which points down)
    and sideways shift (optical x) of the real camera against its calibrated mount. ``params``
    has ``mount_yaw_error_deg`` and ``mount_lateral_error`` (the sigmas; CameraParams or the
    camera renderer's node parameters)."""
    yaw = math.radians(rng.normal(0.0, params.mount_yaw_error_deg)) if params.mount_yaw_error_deg > 0 else 0.0
    shift = rng.normal(0.0, params.mount_lateral_error) if params.mount_lateral_error > 0 else 0.0
    return Transform3D(rotation_from_vector(np.array([0.0, yaw, 0.0])), np.array([shift, 0.0, 0.0]))


def observe_markers(stations: Iterable[Station], map_T_camera: Transform3D, params: CameraParams,
                    rng: Optional[np.random.Generator] = None,
                    camera_angular_speed: float = 0.0) -> List[MarkerObservation]:
    """Every marker of ``stations`` the detector reports from ``map_T_camera`` (optical frame),
    noisy; ``rng`` None means no noise and no dropout. ``camera_angular_speed`` (rad/s) raises
    the dropout above ``params.blur_angular_speed``."""
    if isinstance(stations, Station):
        stations = (stations,)
    camera_T_map = map_T_camera.inverse()
    dropout = params.dropout + params.blur_dropout_per_rad_s * max(
        0.0, abs(camera_angular_speed) - params.blur_angular_speed)
    seen = []
    for station in stations:
        for marker in station.markers:
            true_pose = camera_T_map.compose(map_T_marker(station, marker))
            if not marker_visible(true_pose, station.marker_size, params):
                continue
            if rng is None:
                seen.append(MarkerObservation(marker.id, true_pose))
                continue
            if rng.random() < dropout:
                continue
            seen.append(MarkerObservation(marker.id, add_noise(true_pose, params, rng)))
    return seen
