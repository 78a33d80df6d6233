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
- no body hides any of those corners (or the centre): another station's body, or the
  ``occluders`` the caller passes (other robots, a person; ``occlusion``), as vertical prisms,
- it survives a random dropout, raised while the camera turns faster than ``blur_angular_speed``
  (Fig 6.10: detection degrades above 0.15 rad/s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, List, NamedTuple, Optional, Tuple

import numpy as np

from ..core.config import in_range, non_negative, positive, probability
from ..core.geometry import Transform3D
from ..safety.zones import station_pose_3d
from ..core.station import PerStation, Station, StationMarker
from .occlusion import scene_of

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
    """Camera and detector model (degrees where named, otherwise SI; config/simulation.yaml
    ``fake_marker/camera``, written from here)."""

    horizontal_fov_deg: float = 60.0        # deg, full horizontal field of view (720p webcam)
    vertical_fov_deg: float = 36.0          # deg, full vertical field of view
    max_view_angle_deg: float = 80.0        # deg, max angle marker normal vs ray to the camera (thesis 6)
    require_all_corners: bool = True        # true: all four corners in the image; false: the centre only
    range_scale: float = 1.0                # 1, multiplies Table 6.3's d_max (d_min stays; worse light < 1)
    # Position noise sigma = k * d^2 (m, d = camera-marker distance in m): 4 mm along and
    # 1.5 mm across the view ray at 1 m (thesis: distance error < 1 cm under 1 m).
    position_noise_along: float = 0.004     # 1/m, k along the view ray
    position_noise_lateral: float = 0.0015  # 1/m, k across the view ray
    position_noise_floor: float = 0.001     # m, sigma added in quadrature at every distance (pixel noise)
    # Rotation noise sigma about each marker axis = a + b * d (deg): 2.5 deg at 0.5 m, 7 deg at
    # 2 m (thesis: ~5 deg near, > 10 deg far for one 50 mm marker; kept milder so the
    # three-marker fusion can still dock).
    rotation_noise_deg: float = 1.0         # deg, a: the sigma at 0 m ...
    rotation_noise_deg_per_m: float = 3.0   # deg/m, b: ... plus this much per metre of distance
    dropout: float = 0.03                   # 1, probability that a visible marker is missed in a frame
    blur_angular_speed: float = 0.15        # rad/s, camera turn rate above which detection degrades
    blur_dropout_per_rad_s: float = 2.0     # 1/(rad/s), extra dropout per rad/s above that rate
    # The real camera sits a little off its calibrated mount (URDF): one error per run drawn
    # from these sigmas (seeded); no filter removes it: it is the main source of lateral error
    # at contact.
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


class SimulatedDetection(NamedTuple):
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


def map_T_station3d(station: Station) -> Transform3D:
    """The station frame in the map (3D; the station stands on the floor, z = 0)."""
    return station_pose_3d(*station.pose)


def map_T_marker(station: Station, marker: StationMarker) -> Transform3D:
    """The marker frame in the map (3D; the station stands on the floor, z = 0)."""
    return map_T_station3d(station).compose(marker.station_T_marker())


def _rotation_rows(kx: float, ky: float, kz: float):
    """Rodrigues' formula for the rotation vector (kx, ky, kz) (axis * angle, rad), as rows."""
    angle = math.sqrt(kx * kx + ky * ky + kz * kz)
    if angle < 1e-12:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    x, y, z = kx / angle, ky / angle, kz / angle
    sa, ca = math.sin(angle), 1.0 - math.cos(angle)
    return ((1.0 - ca * (y * y + z * z), -sa * z + ca * x * y, sa * y + ca * x * z),
            (sa * z + ca * x * y, 1.0 - ca * (x * x + z * z), -sa * x + ca * y * z),
            (-sa * y + ca * x * z, sa * x + ca * y * z, 1.0 - ca * (x * x + y * y)))


def rotation_from_vector(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis * angle, rad): Rodrigues' formula."""
    kx, ky, kz = (float(v) for v in np.asarray(rotvec, dtype=float))
    return np.array(_rotation_rows(kx, ky, kz))


def add_noise(camera_T_marker: Transform3D, params: CameraParams,
              rng: np.random.Generator) -> Transform3D:
    """The true pose with gaussian position noise (growing with d^2, mostly along the view ray)
    and gaussian rotation noise about the marker's own axes (growing with d)."""
    tx, ty, tz = camera_T_marker.translation.tolist()
    d = math.sqrt(tx * tx + ty * ty + tz * tz)
    ax, ay, az = tx / d, ty / d, tz / d
    # Two unit vectors across the view ray.
    c1 = (-az, 0.0, ax) if abs(ay) < 0.9 else (0.0, az, -ay)   # along x (0, 1, 0), else x (1, 0, 0)
    n1 = math.sqrt(c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2])
    b1, b2, b3 = c1[0] / n1, c1[1] / n1, c1[2] / n1
    e1, e2, e3 = ay * b3 - az * b2, az * b1 - ax * b3, ax * b2 - ay * b1
    s_along = math.hypot(params.position_noise_along * d * d, params.position_noise_floor)
    s_lat = math.hypot(params.position_noise_lateral * d * d, params.position_noise_floor)
    s_rot = math.radians(params.rotation_noise_deg + params.rotation_noise_deg_per_m * d)
    z = rng.standard_normal(6 if s_rot > 0.0 else 3).tolist()
    na, n1_, n2_ = z[0] * s_along, z[1] * s_lat, z[2] * s_lat
    noisy_t = np.array([tx + ax * na + b1 * n1_ + e1 * n2_,
                        ty + ay * na + b2 * n1_ + e2 * n2_,
                        tz + az * na + b3 * n1_ + e3 * n2_])
    rotation = camera_T_marker.rotation
    if s_rot > 0.0:
        # rotation @ the noise rotation, in plain floats (numpy's per-call cost dominates 3x3)
        noise = _rotation_rows(z[3] * s_rot, z[4] * s_rot, z[5] * s_rot)
        rotation = np.array([[r0 * noise[0][j] + r1 * noise[1][j] + r2 * noise[2][j] for j in range(3)]
                             for r0, r1, r2 in rotation.tolist()])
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
                    camera_angular_speed: float = 0.0, occluders=None) -> List[SimulatedDetection]:
    """Every marker of ``stations`` the detector reports from ``map_T_camera`` (optical frame),
    noisy; ``rng`` None means no noise and no dropout. ``camera_angular_speed`` (rad/s) raises
    the dropout above ``params.blur_angular_speed``. ``occluders``: bodies besides the stations'
    that hide markers (an ``occlusion.Occluders`` or a sequence of ``occlusion.Prism``; the
    other robots, a person), in the map.

    A marker is visible when its centre is in front of the camera within Table 6.3's range for
    its size (times ``range_scale``), its normal is within ``max_view_angle_deg`` of the ray to
    the camera, its corners (``require_all_corners``) or its centre lie inside the field of view
    and no body (every station's but its own, and ``occluders``) stands between the camera and
    any of them (``occlusion.PrismSet.blocked``). Plain float arithmetic (a frame is a few
    markers), one vectorised occlusion test; the random draws (dropout, then noise) follow the
    markers' order."""
    if isinstance(stations, Station):
        stations = (stations,)
    elif not isinstance(stations, tuple):
        stations = tuple(stations)
    camera_T_map = map_T_camera.inverse()
    R, t = camera_T_map.rotation, camera_T_map.translation
    dropout = params.dropout + params.blur_dropout_per_rad_s * max(
        0.0, abs(camera_angular_speed) - params.blur_angular_speed)
    cos_view_min = math.cos(math.radians(params.max_view_angle_deg))
    tan_h = math.tan(math.radians(params.horizontal_fov_deg) / 2.0)
    tan_v = math.tan(math.radians(params.vertical_fov_deg) / 2.0)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    t0, t1, t2 = t.tolist()
    range_scale = params.range_scale
    all_corners = params.require_all_corners
    candidates = []              # (marker id, camera_R_marker, position in the camera, corners in the map, station name)
    for station in stations:
        g = _station_geometry(station)
        for i, (cx, cy, cz) in enumerate(g.centre_list):
            # The marker centre in the camera frame: range and in front.
            x = r00 * cx + r01 * cy + r02 * cz + t0
            y = r10 * cx + r11 * cy + r12 * cz + t1
            z = r20 * cx + r21 * cy + r22 * cz + t2
            distance = math.sqrt(x * x + y * y + z * z)
            if z <= 0.0 or not g.d_min <= distance <= g.d_max * range_scale:
                continue
            # The view angle: the marker's normal (its z axis) against the ray to the camera.
            nx, ny, nz = g.normal_list[i]
            m02 = r00 * nx + r01 * ny + r02 * nz
            m12 = r10 * nx + r11 * ny + r12 * nz
            m22 = r20 * nx + r21 * ny + r22 * nz
            if -(m02 * x + m12 * y + m22 * z) / distance < cos_view_min:
                continue
            rotation = R @ g.rotations[i]                                 # camera_R_marker
            (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = rotation.tolist()
            corners = g.corner_list if all_corners else ((0.0, 0.0),)
            inside = True
            for u, v in corners:         # marker-frame (u, v, 0) -> camera frame
                px, py, pz = x + m00 * u + m01 * v, y + m10 * u + m11 * v, z + m20 * u + m21 * v
                if pz <= 0.0 or abs(px) > tan_h * pz or abs(py) > tan_v * pz:
                    inside = False
                    break
            if inside:
                candidates.append((g.ids[i], rotation, (x, y, z),
                                   g.corner_points[i] if all_corners else g.centres[i:i + 1], station.name))
    if not candidates:
        return []
    # Bodies between the camera and a marker's corners (or centre) hide it: first whether any
    # body (but the markers' own station's) meets the box around the camera and the markers.
    scene = scene_of(stations, occluders)
    origin = map_T_camera.translation.tolist()
    lo, hi = list(origin), list(origin)
    names = {c[4] for c in candidates}
    for station in stations:
        if station.name in names:
            g = _station_geometry(station)
            lo = [min(a, b) for a, b in zip(lo, g.corner_lo)]
            hi = [max(a, b) for a, b in zip(hi, g.corner_hi)]
    hidden = (False,) * len(candidates)
    single = next(iter(names)) if len(names) == 1 else ""
    if scene.may_block(lo, hi, single):
        per = len(candidates[0][3])
        points = np.concatenate([c[3] for c in candidates]) if len(candidates) > 1 else candidates[0][3]
        blocked = scene.blocked(origin, points, single or [c[4] for c in candidates for _ in range(per)])
        if blocked.any():
            hidden = blocked.reshape(-1, per).any(axis=1).tolist()
    seen = []
    for (marker_id, rotation, position, _points, _name), is_hidden in zip(candidates, hidden):
        if is_hidden:
            continue
        true_pose = Transform3D(rotation, np.array(position))
        if rng is None:
            seen.append(SimulatedDetection(marker_id, true_pose))
            continue
        if rng.random() < dropout:
            continue
        seen.append(SimulatedDetection(marker_id, add_noise(true_pose, params, rng)))
    return seen


class _StationGeometry(NamedTuple):
    ids: Tuple[int, ...]
    centre_list: tuple         # (x, y, z) of each marker centre in the map
    normal_list: tuple         # (x, y, z) of each marker's normal (its z axis) in the map
    rotations: np.ndarray      # (M, 3, 3) map_R_marker
    corner_list: tuple         # (u, v) of the four corners in the marker frame
    centres: np.ndarray        # (M, 3) the marker centres in the map
    corner_points: np.ndarray  # (M, 4, 3) their corners in the map
    corner_lo: tuple           # (x, y, z) the least of all the corners' coordinates
    corner_hi: tuple           # (x, y, z) the greatest
    d_min: float
    d_max: float


_GEOMETRY: dict = {}


def _geometry_of(station: Station) -> _StationGeometry:
    """The station's markers in the map, computed once per station (and pose)."""
    key = (station.name, tuple(station.pose), station.marker_size,
           tuple((m.id, m.y, m.z) for m in station.markers))
    g = _GEOMETRY.get(key)
    if g is None:
        if len(_GEOMETRY) > 256:
            _GEOMETRY.clear()
        poses = [map_T_marker(station, m) for m in station.markers]
        half = station.marker_size / 2.0
        corners = tuple((sx * half, sy * half) for sx in (-1, 1) for sy in (-1, 1))
        d_min, d_max = detection_range(station.marker_size)
        uv = np.array([(u, v, 0.0) for u, v in corners])
        corner_points = np.array([p.translation + uv @ p.rotation.T for p in poses]).reshape(-1, 4, 3)
        g = _GEOMETRY[key] = _StationGeometry(
            tuple(m.id for m in station.markers), tuple(tuple(p.translation.tolist()) for p in poses),
            tuple(tuple(p.rotation[:, 2].tolist()) for p in poses),
            np.array([p.rotation for p in poses]).reshape(-1, 3, 3), corners,
            np.array([p.translation for p in poses]).reshape(-1, 3), corner_points,
            tuple(corner_points.reshape(-1, 3).min(axis=0).tolist()),
            tuple(corner_points.reshape(-1, 3).max(axis=0).tolist()), d_min, d_max)
    return g


_station_geometry = PerStation(_geometry_of)      # without even the key's cost per frame
