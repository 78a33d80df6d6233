"""Camera images -> station markers and the station's pose (the Alvar replacement, SPEC 3 and 6).

Pipeline of one frame (``MarkerDetector.process``):

1. ``image_to_gray``: raw ``sensor_msgs/Image`` bytes -> 8-bit grey image (no cv_bridge).
2. Marker search with ``cv2.aruco.ArucoDetector``: in a region of interest around the last
   detection (full resolution, one threshold pass), or over the whole frame every
   ``full_search_period`` frames, when nothing was tracked, or when the ROI search found no
   station marker. A full search runs on the image downscaled by ``full_search_downscale``
   first, then at full resolution in the ROI around what it found, and over the whole frame at
   full resolution only when the coarse pass found nothing (small far markers, or none).
3. Rejections (each counted in ``FrameResult.rejected``): ids of no station, markers cut by the
   image border (a corner within ``border_margin`` px of it), an id seen twice in one frame.
4. Per marker: ``cv2.solvePnPGeneric`` with ``SOLVEPNP_IPPE_SQUARE`` gives the two planar
   solutions; the ambiguity gate (``resolve_ambiguity``) accepts the best one only when
   err_best / err_second < ``ambiguity_ratio``, otherwise takes the one nearest a reference
   rotation (this frame's joint station pose, or the previous frame's), otherwise drops it.
5. Per station with >= 2 markers: one joint ``SOLVEPNP_IPPE`` over all the markers' corners as
   one planar rigid object (the layout of config/stations.yaml), gated the same way, refined by
   Levenberg-Marquardt, and checked by its RMS reprojection error. The joint solve fits heading
   several times better than any one 50 mm marker (the baseline is 0.2 m instead of 0.05 m).

Frames (REP-103): ``camera_T_*`` is in the camera optical frame (z forward, x right, y down).
Marker frame as msg/ArMarker.msg (x right, y up for a viewer facing it, z out of the face);
station frame as station.py (origin on the floor under the centre marker, x out of the face,
z up). Metres, radians, pixels where named.

This module is the only one of the core that imports OpenCV (cv2), so the rest stays importable
without it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import cv2
import numpy as np

from .config import at_least, in_range, non_negative, one_of, positive
from .errors import ConfigError
from .geometry import Transform3D
from .station import Station, StationDatabase

DICTIONARIES = ("DICT_4X4_50", "DICT_4X4_100", "DICT_4X4_250", "DICT_4X4_1000",
                "DICT_5X5_50", "DICT_5X5_100", "DICT_5X5_250", "DICT_5X5_1000",
                "DICT_6X6_50", "DICT_6X6_100", "DICT_6X6_250", "DICT_6X6_1000",
                "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9",
                "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11")
# corner_refinement -> the cv2.aruco refinement it runs. "edges": cv2.aruco's SUBPIX corners, then
# ``refine_corners_edges`` (lines fitted to the four outer edges of the black square, intersected).
CORNER_REFINEMENTS = {"none": "CORNER_REFINE_NONE", "subpix": "CORNER_REFINE_SUBPIX",
                      "contour": "CORNER_REFINE_CONTOUR", "apriltag": "CORNER_REFINE_APRILTAG",
                      "edges": "CORNER_REFINE_SUBPIX"}


def set_threads(n: int) -> None:
    """Limit OpenCV's worker threads (the detector is measured and sized for one core)."""
    cv2.setNumThreads(int(n))


# --------------------------------------------------------------------------------------------
# Image conversion (sensor_msgs/Image without cv_bridge)
# --------------------------------------------------------------------------------------------

class ImageError(ValueError):
    """An image that cannot be used: unsupported encoding, empty, or inconsistent sizes."""


# encoding -> bytes per pixel. sensor_msgs/image_encodings: "yuv422" is UYVY (U Y0 V Y1);
# "yuv422_yuy2" (newer releases) and "yuyv" are YUYV (Y0 U Y1 V); "uyvy" is UYVY.
_BYTES_PER_PIXEL = {"mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2, "bgr8": 3, "rgb8": 3,
                    "bgra8": 4, "rgba8": 4, "yuv422": 2, "uyvy": 2, "yuv422_yuy2": 2, "yuyv": 2}
SUPPORTED_ENCODINGS = tuple(_BYTES_PER_PIXEL)


def image_to_gray(encoding: str, width: int, height: int, step: int, data,
                  is_bigendian: bool = False) -> np.ndarray:
    """The 8-bit grey image (height x width, uint8) of raw ``sensor_msgs/Image`` fields.

    ``step`` is the row length in bytes (>= width * bytes per pixel: padding is skipped).
    ``is_bigendian`` matters for the 16-bit encodings only (mono16 keeps its high byte). For
    YUV 4:2:2 the grey image is the Y plane itself (no colour conversion). Raises ImageError.
    """
    bpp = _BYTES_PER_PIXEL.get(encoding)
    if bpp is None:
        raise ImageError(f"unsupported encoding '{encoding}' (supported: {', '.join(SUPPORTED_ENCODINGS)})")
    width, height, step = int(width), int(height), int(step)
    if width <= 0 or height <= 0:
        raise ImageError(f"empty image ({width} x {height})")
    if step < width * bpp:
        raise ImageError(f"step {step} B is shorter than a row ({width} px x {bpp} B)")
    if encoding in ("yuv422", "uyvy", "yuv422_yuy2", "yuyv") and width % 2:
        raise ImageError(f"{encoding} needs an even width, got {width}")
    buffer = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1).view(np.uint8)
    if buffer.size < step * height:
        raise ImageError(f"data has {buffer.size} B, {height} rows of {step} B need {step * height}")
    rows = buffer[:step * height].reshape(height, step)[:, :width * bpp]
    if bpp == 1:
        return np.ascontiguousarray(rows)
    if encoding in ("mono16", "16UC1"):
        words = rows.reshape(height, width, 2)
        return np.ascontiguousarray(words[:, :, 0 if is_bigendian else 1])
    if encoding in ("yuv422", "uyvy"):
        return np.ascontiguousarray(rows[:, 1::2])
    if encoding in ("yuv422_yuy2", "yuyv"):
        return np.ascontiguousarray(rows[:, 0::2])
    pixels = np.ascontiguousarray(rows).reshape(height, width, bpp)
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[encoding]
    return cv2.cvtColor(pixels, code)


# --------------------------------------------------------------------------------------------
# Camera model (sensor_msgs/CameraInfo)
# --------------------------------------------------------------------------------------------

class CameraInfoError(ValueError):
    """A camera_info that cannot be used (zero focal length, unknown distortion model...)."""


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of the image the detector sees: 3x3 matrix (px), distortion (OpenCV order),
    image size (px; 0 = not given, no check)."""

    matrix: np.ndarray
    distortion: np.ndarray
    width: int = 0
    height: int = 0

    @staticmethod
    def from_camera_info(K: Sequence[float], D: Sequence[float], distortion_model: str = "plumb_bob",
                         width: int = 0, height: int = 0) -> "CameraModel":
        """From CameraInfo's K (9, row-major), D and distortion_model. Raises CameraInfoError."""
        k = np.asarray(K, dtype=float).reshape(-1)
        if k.size != 9 or not np.all(np.isfinite(k)):
            raise CameraInfoError(f"K must be 9 finite numbers, got {list(k)}")
        m = k.reshape(3, 3)
        if not (m[0, 0] > 0 and m[1, 1] > 0):
            raise CameraInfoError(f"focal length must be > 0, got fx={m[0, 0]}, fy={m[1, 1]} (uncalibrated camera?)")
        d = np.asarray(D if D is not None else (), dtype=float).reshape(-1)
        if not np.all(np.isfinite(d)):
            raise CameraInfoError(f"D must be finite, got {list(d)}")
        if d.size and distortion_model not in ("plumb_bob", "rational_polynomial"):
            raise CameraInfoError(f"distortion_model '{distortion_model}' is not supported "
                                  "(plumb_bob, rational_polynomial)")
        if d.size not in (0, 4, 5, 8, 12, 14):
            raise CameraInfoError(f"D must have 0, 4, 5, 8, 12 or 14 coefficients, got {d.size}")
        return CameraModel(m.copy(), d.copy(), int(width), int(height))

    @staticmethod
    def from_fov(width: int, height: int, horizontal_fov_deg: float) -> "CameraModel":
        """An ideal pinhole camera with square pixels and the principal point in the centre."""
        f = (width / 2.0) / math.tan(math.radians(horizontal_fov_deg) / 2.0)
        return CameraModel(np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0],
                                     [0.0, 0.0, 1.0]]), np.zeros(5), width, height)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

@dataclass
class DetectorParams:
    """Detection and pose estimation (config/marker_detector.yaml, ``detector`` namespace)."""

    dictionary: str = ""      # cv2.aruco dictionary; "" = the stations' own (stations.yaml)
    corner_refinement: str = "edges"          # none | subpix | contour | apriltag | edges
    official_apriltag_images: bool = False    # markers printed from the AprilTag library's images
    border_margin: float = 3.0                # px, a corner this close to the image border drops the marker
    roi_margin: float = 2.5                   # marker sides added around the last detection's box
    roi_min_margin: float = 24.0              # px, the least margin around it
    full_search_period: int = 15              # frames, a full-frame search at least this often
    full_search_downscale: float = 0.5        # 1, a full search first runs on the image scaled by this
    roi_threshold_window: int = 7             # px, the ROI search's single adaptive-threshold window
    ambiguity_ratio: float = 0.2              # 1, accept the best IPPE solution when err1/err2 < this
    joint_ambiguity_ratio: float = 0.5        # 1, the same gate for the joint solve (12 corners)
    ambiguity_max_angle_deg: float = 3.0      # deg, ambiguous solutions this close: take the best
    consistency_angle_deg: float = 25.0       # deg, tie-break by a reference rotation within this
    track_timeout: float = 0.5                # s, the previous station pose serves as reference this long
    max_reprojection_error: float = 2.0       # px RMS, a worse single or joint solution is dropped
    upright_prior: bool = True                # resolve the two planar solutions by the station's up axis
    upright_max_tilt_deg: float = 15.0        # deg, the station's z axis this close to the camera's up (-y)


DETECTOR_CHECKS = {
    "dictionary": lambda v: None if v == "" or v in DICTIONARIES else f"must be '' or one of {list(DICTIONARIES)}",
    "corner_refinement": one_of(sorted(CORNER_REFINEMENTS)),
    "border_margin": non_negative,
    "roi_margin": non_negative,
    "roi_min_margin": non_negative,
    "full_search_period": at_least(1),
    "full_search_downscale": in_range(0.1, 1),
    "roi_threshold_window": lambda v: None if v >= 3 and v % 2 == 1 else "must be an odd number >= 3",
    "ambiguity_ratio": in_range(0, 1, low_open=True),
    "joint_ambiguity_ratio": in_range(0, 1, low_open=True),
    "ambiguity_max_angle_deg": non_negative,
    "consistency_angle_deg": in_range(0, 180, low_open=True),
    "track_timeout": non_negative,
    "max_reprojection_error": positive,
    "upright_max_tilt_deg": in_range(0, 90, low_open=True, high_open=True),
}


@dataclass
class MarkerDetectorNodeParams:
    """Topics and frames of nodes/marker_detector (its private namespace)."""

    image_topic: str = "cv_camera/image_raw"       # relative: the robot's namespace
    camera_info_topic: str = "cv_camera/camera_info"
    output_topic: str = "ar_pose_marker"
    camera_frame: str = ""            # "" = the image's header.frame_id; else under the tf prefix
    station_frame_prefix: str = "station_"
    station_frame_suffix: str = "_detected"
    publish_tf: bool = True
    warn_period: float = 5.0          # s, throttle of the warnings about dropped frames


MARKER_DETECTOR_NODE_CHECKS = {"warn_period": positive}


# --------------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------------

def marker_object_points(size: float) -> np.ndarray:
    """The corners (4, 3) of a marker of side ``size`` (m) in the marker frame, in ArUco's order
    (top-left, top-right, bottom-right, bottom-left as seen facing it) = IPPE_SQUARE's order."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) of the rotation between two 3x3 rotation matrices."""
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def _transform(rvec, tvec) -> Transform3D:
    rotation, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
    return Transform3D(rotation, np.asarray(tvec, dtype=float).reshape(3))


def _rvec_tvec(transform: Transform3D):
    rvec, _ = cv2.Rodrigues(np.asarray(transform.rotation, dtype=float))
    return rvec.reshape(3, 1), np.asarray(transform.translation, dtype=float).reshape(3, 1)


def reprojection_rms(object_points: np.ndarray, image_points: np.ndarray, camera_T_object: Transform3D,
                     camera: CameraModel) -> float:
    """RMS distance (px) between ``image_points`` and the projected ``object_points``."""
    rvec, tvec = _rvec_tvec(camera_T_object)
    projected, _ = cv2.projectPoints(object_points.reshape(-1, 1, 3), rvec, tvec, camera.matrix,
                                     camera.distortion)
    d = projected.reshape(-1, 2) - image_points.reshape(-1, 2)
    return float(math.sqrt(np.mean(np.sum(d * d, axis=1))))


class PoseCandidates(NamedTuple):
    """The solutions of a planar PnP, best first, with their RMS reprojection errors (px)."""

    poses: Tuple[Transform3D, ...]
    errors: Tuple[float, ...]


def solve_planar(object_points: np.ndarray, image_points: np.ndarray, camera: CameraModel,
                 square: bool) -> Optional[PoseCandidates]:
    """``solvePnPGeneric`` with IPPE_SQUARE (one marker, ``square``) or IPPE (coplanar points),
    each solution refined by Levenberg-Marquardt: up to two local minima of the reprojection
    error, best first. None when OpenCV finds none or they are behind the camera."""
    method = cv2.SOLVEPNP_IPPE_SQUARE if square else cv2.SOLVEPNP_IPPE
    try:
        n, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            object_points.reshape(-1, 1, 3).astype(np.float64),
            image_points.reshape(-1, 1, 2).astype(np.float64),
            camera.matrix, camera.distortion, flags=method)
    except cv2.error:
        return None
    if not n:
        return None
    found = []
    for rvec, tvec in zip(rvecs, tvecs):
        pose = _transform(rvec, tvec)
        if not (np.all(np.isfinite(pose.rotation)) and np.all(np.isfinite(pose.translation))):
            continue
        if pose.translation[2] <= 0.0:
            continue
        # IPPE decomposes a homography: close to, but not at, the least-squares pose (off by
        # several degrees for a frontal view); each solution is refined to its local minimum.
        pose = refine_pose(object_points, image_points, camera, pose)
        found.append((reprojection_rms(object_points, image_points, pose, camera), pose))
    if not found:
        # IPPE returns NaN for an exactly frontal square (a pure similarity): that view has one
        # solution, which the iterative (homography-initialised) solver finds.
        try:
            ok, rvec, tvec = cv2.solvePnP(object_points.reshape(-1, 1, 3).astype(np.float64),
                                          image_points.reshape(-1, 1, 2).astype(np.float64),
                                          camera.matrix, camera.distortion, flags=cv2.SOLVEPNP_ITERATIVE)
        except cv2.error:
            ok = False
        pose = _transform(rvec, tvec) if ok else None
        if (pose is None or not np.all(np.isfinite(pose.rotation)) or not np.all(np.isfinite(pose.translation))
                or pose.translation[2] <= 0.0):
            return None
        return PoseCandidates((pose,), (reprojection_rms(object_points, image_points, pose, camera),))
    found.sort(key=lambda e: e[0])
    return PoseCandidates(tuple(p for _, p in found), tuple(e for e, _ in found))


def refine_pose(object_points: np.ndarray, image_points: np.ndarray, camera: CameraModel,
                initial: Transform3D) -> Transform3D:
    """Levenberg-Marquardt refinement of ``initial`` (kept when the refinement fails)."""
    rvec, tvec = _rvec_tvec(initial)
    try:
        rvec, tvec = cv2.solvePnPRefineLM(object_points.reshape(-1, 1, 3).astype(np.float64),
                                          image_points.reshape(-1, 1, 2).astype(np.float64),
                                          camera.matrix, camera.distortion, rvec, tvec)
    except cv2.error:
        return initial
    refined = _transform(rvec, tvec)
    if not (np.all(np.isfinite(refined.rotation)) and np.all(np.isfinite(refined.translation))):
        return initial
    return refined


class Resolution(NamedTuple):
    pose: Optional[Transform3D]   # the chosen solution, None when dropped
    ratio: float                  # err_best / err_second (0 when there was one solution)
    how: str                      # "unique" | "ratio" | "close" | "upright" | "reference" | "ambiguous"
                                  # (| "levelled": levelled_solution, in MarkerDetector)


def upright_tilt(camera_R_station: np.ndarray) -> float:
    """The angle (rad) between the station's up axis (its z; a marker's y) seen in the camera
    optical frame and the camera's up (-y_optical): ~0 for a level camera and an upright station."""
    return math.acos(max(-1.0, min(1.0, -float(np.asarray(camera_R_station)[1, 2]))))


def resolve_ambiguity(candidates: PoseCandidates, ratio_limit: float, close_angle: float,
                      reference: Optional[np.ndarray] = None,
                      reference_angle: float = math.pi,
                      upright_limit: Optional[float] = None) -> Resolution:
    """Choose between the two IPPE solutions (rotations compared in the same frame).

    - one solution, or err_best / err_second < ``ratio_limit``: the best ("unique", "ratio");
    - the two rotations within ``close_angle`` (rad) of each other (a frontal view, where the
      mirror solutions nearly coincide): the best ("close");
    - ``upright_limit`` (rad) given, the poses being camera_T_station (station z up): when exactly
      one solution's up axis is within ``upright_limit`` of the camera's up (``upright_tilt``),
      that one ("upright": the station stands upright, the camera is mounted nearly level);
    - else the solution whose rotation is nearest ``reference`` (3x3, e.g. the station's pose
      from the other markers or the previous frame), if within ``reference_angle`` ("reference");
    - else none ("ambiguous").
    """
    poses, errors = candidates
    if len(poses) == 1:
        return Resolution(poses[0], 0.0, "unique")
    ratio = errors[0] / errors[1] if errors[1] > 0 else 1.0
    if ratio < ratio_limit:
        return Resolution(poses[0], ratio, "ratio")
    if rotation_angle(poses[0].rotation, poses[1].rotation) <= close_angle:
        return Resolution(poses[0], ratio, "close")
    if upright_limit is not None:
        upright = [i for i, p in enumerate(poses) if upright_tilt(p.rotation) <= upright_limit]
        if len(upright) == 1:
            return Resolution(poses[upright[0]], ratio, "upright")
    if reference is not None:
        angles = [rotation_angle(p.rotation, reference) for p in poses]
        i = int(np.argmin(angles))
        if angles[i] <= reference_angle:
            return Resolution(poses[i], ratio, "reference")
    return Resolution(None, ratio, "ambiguous")


def levelled_solution(candidates: PoseCandidates, object_points: np.ndarray, image_points: np.ndarray,
                      camera: CameraModel, upright_limit: float,
                      max_heading_difference: float) -> Optional[Transform3D]:
    """camera_T_station held upright, for the two-solution ambiguity that the upright rule of
    ``resolve_ambiguity`` cannot settle: a near-frontal view, whose two solutions are the pitch
    mirror of each other about the line of sight, tilted alike (by +-t) around the truth, with
    nearly the same heading. When both are within ``upright_limit`` (rad) of upright and their
    headings within ``max_heading_difference`` (rad) of each other: the
    rotation with the station's z along the camera's up (-y) and their mean heading, and the
    translation that best fits ``object_points`` (station frame) to ``image_points`` (px) with
    that rotation (linear least squares on the undistorted points). None otherwise."""
    poses = candidates.poses
    if len(poses) != 2 or any(upright_tilt(p.rotation) > upright_limit for p in poses):
        return None
    up = np.array([0.0, -1.0, 0.0])
    level = [p.rotation[:, 0] - (p.rotation[:, 0] @ up) * up for p in poses]   # headings
    if min(np.linalg.norm(h) for h in level) < 1e-6:
        return None
    cos = float(level[0] @ level[1]) / (np.linalg.norm(level[0]) * np.linalg.norm(level[1]))
    if math.acos(max(-1.0, min(1.0, cos))) > max_heading_difference:
        return None     # a heading (yaw) mirror, e.g. of one square marker: no prior settles it
    x = level[0] / np.linalg.norm(level[0]) + level[1] / np.linalg.norm(level[1])
    x = x / np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(up, x), up])
    q = np.asarray(object_points, dtype=np.float64).reshape(-1, 3) @ rotation.T
    uv = normalised_points(image_points, camera)
    a = np.zeros((2 * len(q), 3))
    a[0::2, 0] = 1.0
    a[1::2, 1] = 1.0
    a[0::2, 2] = -uv[:, 0]
    a[1::2, 2] = -uv[:, 1]
    b = np.empty(2 * len(q))
    b[0::2] = uv[:, 0] * q[:, 2] - q[:, 0]
    b[1::2] = uv[:, 1] * q[:, 2] - q[:, 1]
    t, *_ = np.linalg.lstsq(a, b, rcond=None)
    if not (np.all(np.isfinite(t)) and t[2] > 0):
        return None
    return Transform3D(rotation, t)


# --------------------------------------------------------------------------------------------
# Edge-based corner refinement
# --------------------------------------------------------------------------------------------

def normalised_points(pixels: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Undistorted normalised image coordinates (N, 2) of pixel coordinates (N, 2)."""
    src = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    if not np.any(camera.distortion):
        k = camera.matrix
        y = (src[:, 0, 1] - k[1, 2]) / k[1, 1]
        x = (src[:, 0, 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
        return np.column_stack([x, y])
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-10)
    if hasattr(cv2, "undistortPointsIter"):      # OpenCV 4.x
        out = cv2.undistortPointsIter(src, camera.matrix, camera.distortion, None, None, criteria)
    else:                                         # OpenCV 5.x: criteria moved into undistortPoints
        out = cv2.undistortPoints(src, camera.matrix, camera.distortion, None, None, criteria=criteria)
    return out.reshape(-1, 2)


def distorted_pixels(normalised: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Pixel coordinates (N, 2) of undistorted normalised coordinates (N, 2) (the lens applied)."""
    n = np.asarray(normalised, dtype=np.float64).reshape(-1, 2)
    pts = np.column_stack([n, np.ones(len(n))]).reshape(-1, 1, 3)
    out, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), camera.matrix, camera.distortion)
    return out.reshape(-1, 2)


def _bilinear(gray: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Bilinear samples (float) of ``gray`` at (x, y) px (pixel centres at integers), and a mask
    of the samples whose 2x2 neighbourhood lies inside the image."""
    h, w = gray.shape
    xf, yf = np.floor(x), np.floor(y)
    fx, fy = x - xf, y - yf
    xi, yi = xf.astype(np.intp), yf.astype(np.intp)
    inside = (xi >= 0) & (yi >= 0) & (xi < w - 1) & (yi < h - 1)
    xi, yi = np.clip(xi, 0, w - 2), np.clip(yi, 0, h - 2)
    a = gray[yi, xi].astype(np.float64)
    b = gray[yi, xi + 1].astype(np.float64)
    c = gray[yi + 1, xi].astype(np.float64)
    d = gray[yi + 1, xi + 1].astype(np.float64)
    return (a + (b - a) * fx) * (1.0 - fy) + (c + (d - c) * fx) * fy, inside


def _fit_lines(points: np.ndarray, weights: np.ndarray):
    """Total least-squares lines of point sets (L, N, 2) with 0/1 ``weights`` (L, N): unit
    normals (L, 2), offsets (L,) (n . p = c) and residuals (L, N)."""
    w = weights.astype(np.float64)
    count = np.maximum(w.sum(axis=1), 1.0)
    mean = (points * w[..., None]).sum(axis=1) / count[:, None]
    q = (points - mean[:, None, :]) * w[..., None]
    sxx = (q[..., 0] * q[..., 0]).sum(axis=1)
    syy = (q[..., 1] * q[..., 1]).sum(axis=1)
    sxy = (q[..., 0] * q[..., 1]).sum(axis=1)
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)          # the direction of largest spread
    normal = np.column_stack([-np.sin(theta), np.cos(theta)])
    offset = (normal * mean).sum(axis=1)
    residual = (points * normal[:, None, :]).sum(axis=2) - offset[:, None]
    return normal, offset, residual


# The edge profiles: samples along each edge normal (over +-half, see refine_corners_edges), and
# points along each edge; the least usable edge contrast (grey levels between a profile's ends).
_PROFILE_SAMPLES = 13
_EDGE_POINTS = 20
_EDGE_MIN_CONTRAST = 20.0


def refine_corners_edges(gray: np.ndarray, corners: np.ndarray, camera: CameraModel,
                         cells: int = 8, max_shift: float = 2.0, max_rms: float = 0.4) -> np.ndarray:
    """Corners of markers' black squares from lines fitted to their four outer edges.

    ``corners``: the detector's corners, (4, 2) or (M, 4, 2) px, ArUco order (clockwise in the
    image), pixel centres at integers, in ``gray`` (the image ``camera`` describes: a crop needs
    its principal point shifted); ``cells``: a marker's side in cells (bits + 2 border bits).
    Returns the same shape.

    Each edge: 20 points spaced along it (its ends near the corners skipped), at each the
    sub-pixel position of the edge on a profile along its normal (13 bilinear samples over
    +-0.75 cell, 2-5 px, so that neither the data bits inside nor the far side of the quiet zone
    is reached): where the profile crosses the grey level halfway between its dark inner and
    bright outer end (linear interpolation; of several crossings the steepest). The level
    crossing, unlike the peak of a gradient of bilinear samples, does not lock to the pixel grid.
    The points are undistorted (normalised coordinates, where the edges are straight), a line
    is fitted by total least squares and refitted once without the points beyond 2 sigma.
    Adjacent lines are intersected and the corners distorted back to px. A corner keeps its
    input position when either of its edges fits badly (fewer than half the points, RMS >
    ``max_rms`` px) or it would move more than ``max_shift`` px.
    """
    c_in = np.asarray(corners, dtype=np.float64)
    c = c_in.reshape(-1, 4, 2)
    m = c.shape[0]
    if m == 0:
        return c_in.copy()
    start = c.reshape(-1, 2)                                   # edge 4k+i: corner i -> i + 1
    end = np.roll(c, -1, axis=1).reshape(-1, 2)
    vec = end - start
    length = np.maximum(np.linalg.norm(vec, axis=1), 1e-9)
    along = vec / length[:, None]
    normal = np.column_stack([along[:, 1], -along[:, 0]])     # outward (clockwise corners, y down)
    side = np.repeat(length.reshape(m, 4).mean(axis=1), 4)     # px, per edge: its marker's mean side
    half = np.clip(0.75 * side / cells, 2.0, 5.0)              # px, profile half-length
    skip = np.maximum(half + 1.0, 0.1 * side)                  # px, ends of the edge left out
    u = np.linspace(0.0, 1.0, _EDGE_POINTS)
    t = np.linspace(-1.0, 1.0, _PROFILE_SAMPLES)
    step = 2.0 * half / (_PROFILE_SAMPLES - 1)                 # px
    pos = skip[:, None] + u[None, :] * (length - 2.0 * skip)[:, None]          # (E, N) along
    base = start[:, None, :] + along[:, None, :] * pos[..., None]               # (E, N, 2)
    off = half[:, None] * t[None, :]                                            # (E, K) normal
    px = base[:, :, None, :] + normal[:, None, None, :] * off[:, None, :, None]  # (E, N, K, 2)
    values, inside = _bilinear(gray, px[..., 0], px[..., 1])
    dark = values[..., :2].mean(axis=2)
    bright = values[..., -2:].mean(axis=2)
    level = 0.5 * (dark + bright)
    rise = values[..., 1:] - values[..., :-1]
    crossing = (values[..., :-1] <= level[..., None]) & (values[..., 1:] > level[..., None])
    k = np.argmax(np.where(crossing, rise, -1.0), axis=2)
    hit = np.take_along_axis(crossing, k[..., None], 2)[..., 0]
    r = np.take_along_axis(rise, k[..., None], 2)[..., 0]
    v0 = np.take_along_axis(values, k[..., None], 2)[..., 0]
    ok = hit & (bright - dark >= _EDGE_MIN_CONTRAST) & np.all(inside, axis=2) & (length[:, None] >= 8.0)
    frac = np.where(ok, (level - v0) / np.where(ok, r, 1.0), 0.0)
    s = np.take_along_axis(off, np.minimum(k, _PROFILE_SAMPLES - 1), 1) + frac * step[:, None]
    points = base + normal[:, None, :] * s[..., None]                           # (E, N, 2) px
    if not np.any(ok):
        return c_in.copy()
    flat = points.reshape(-1, 2)
    norm = np.zeros_like(flat)
    sel = ok.reshape(-1)
    norm[sel] = normalised_points(flat[sel], camera)
    norm = norm.reshape(points.shape)
    f = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])       # px per normalised unit
    need = _EDGE_POINTS // 2
    n1, d1, res = _fit_lines(norm, ok)
    sigma = np.sqrt((res * res * ok).sum(axis=1) / np.maximum(ok.sum(axis=1), 1))
    keep = ok & (np.abs(res) <= np.maximum(2.0 * sigma, 0.02 / f)[:, None])
    n1, d1, res = _fit_lines(norm, keep)
    rms = np.sqrt((res * res * keep).sum(axis=1) / np.maximum(keep.sum(axis=1), 1)) * f
    good = (keep.sum(axis=1) >= need) & (rms <= max_rms)                        # (E,)
    # Corner j of a marker: edges j - 1 and j.
    n1, d1, good = n1.reshape(m, 4, 2), d1.reshape(m, 4), good.reshape(m, 4)
    na, da, ga = np.roll(n1, 1, axis=1), np.roll(d1, 1, axis=1), np.roll(good, 1, axis=1)
    det = na[..., 0] * n1[..., 1] - na[..., 1] * n1[..., 0]
    use = ga & good & (np.abs(det) > 1e-6)
    det = np.where(use, det, 1.0)
    x = (da * n1[..., 1] - d1 * na[..., 1]) / det
    y = (na[..., 0] * d1 - n1[..., 0] * da) / det
    out = c.copy()
    if np.any(use):
        moved = distorted_pixels(np.column_stack([x[use], y[use]]), camera)
        shift = np.linalg.norm(moved - c[use], axis=1)
        fine = np.all(np.isfinite(moved), axis=1) & (shift <= max_shift)
        idx = np.argwhere(use)[fine]
        out[idx[:, 0], idx[:, 1]] = moved[fine]
    return out.reshape(c_in.shape)


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

class MarkerDetection(NamedTuple):
    """One station marker in one frame.

    ``camera_T_marker``: the reported pose - implied by the joint station pose when the joint
    solve of its station succeeded (``source`` "joint"), else its own gated IPPE solution
    ("single"). ``corners``: (4, 2) image px, ArUco order. ``reprojection_error``: px RMS of the
    reported pose on this marker's corners. ``ambiguity``: err_best / err_second of its own
    IPPE solutions.
    """

    marker_id: int
    station_name: str
    corners: np.ndarray
    camera_T_marker: Transform3D
    reprojection_error: float
    ambiguity: float
    source: str


class StationDetection(NamedTuple):
    """A station's pose in the camera optical frame from all its markers seen in one frame."""

    name: str
    camera_T_station: Transform3D
    marker_ids: Tuple[int, ...]
    reprojection_error: float     # px RMS over all the used corners
    joint: bool                   # True: the joint solve over >= 2 markers


@dataclass
class FrameResult:
    markers: List[MarkerDetection]
    stations: List[StationDetection]
    search: str                     # "roi" (tracked), "coarse+roi" or "full", "roi+" when the ROI failed first
    rejected: Dict[str, int]        # reason -> count in this frame


class PublishedMarker(NamedTuple):
    """One marker as nodes/marker_detector publishes it on /ar_pose_marker (ArMarker)."""

    marker_id: int
    camera_T_marker: Transform3D    # camera optical frame <- marker frame (msg/ArMarker.msg)
    confidence: int                 # 0..100


def published_markers(result: FrameResult, max_reprojection_error: float) -> List[PublishedMarker]:
    """The markers of one frame as /ar_pose_marker carries them, in the detector's order: every
    marker of ``result.markers`` at its reported pose (the one implied by its station's joint
    pose when the joint solve succeeded, else its own gated IPPE pose: MarkerDetection), with
    ``confidence`` 100 at zero reprojection error falling to 0 at ``max_reprojection_error`` (px
    RMS, DetectorParams). nodes/marker_detector and sim.rendered_camera both publish this."""
    return [PublishedMarker(m.marker_id, m.camera_T_marker,
                            int(round(100.0 * max(0.0, 1.0 - m.reprojection_error / max_reprojection_error))))
            for m in result.markers]


# --------------------------------------------------------------------------------------------
# Detector
# --------------------------------------------------------------------------------------------

def stations_dictionary(stations: StationDatabase, override: str = "") -> str:
    """The one dictionary to detect: ``override`` or the stations' common ``dictionary``."""
    if override:
        return override
    names = sorted({s.dictionary for s in stations})
    if len(names) != 1:
        raise ConfigError("stations", f"all stations must use one marker dictionary (one detector "
                                      f"reads one), got {names}")
    return names[0]


def make_aruco_detector(params: DetectorParams, dictionary_name: str, threshold_window: int = 0):
    """The cv2.aruco.ArucoDetector for ``dictionary_name`` and ``params``' corner refinement.
    ``threshold_window`` (px, odd) > 0: one adaptive-threshold pass with that window instead of
    OpenCV's three (3, 13, 23 px) - about 3x faster, enough where the marker size is known."""
    if dictionary_name not in DICTIONARIES:
        raise ConfigError("dictionary", f"must be one of {list(DICTIONARIES)}, got {dictionary_name!r}")
    if params.corner_refinement not in CORNER_REFINEMENTS:
        raise ConfigError("corner_refinement", f"must be one of {sorted(CORNER_REFINEMENTS)}, "
                                               f"got {params.corner_refinement!r}")
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
    dp = cv2.aruco.DetectorParameters()
    dp.cornerRefinementMethod = getattr(cv2.aruco, CORNER_REFINEMENTS[params.corner_refinement])
    # Small far markers: the default 3 % of the image's larger side (38 px at 1280) is ~1.7 m
    # for a 50 mm marker; 1.5 % lets the detector reach past Table 6.3's 2.5 m.
    dp.minMarkerPerimeterRate = 0.015
    if threshold_window:
        dp.adaptiveThreshWinSizeMin = dp.adaptiveThreshWinSizeMax = int(threshold_window)
    return cv2.aruco.ArucoDetector(dictionary, dp)


class MarkerDetector:
    """Detects the stations' markers in grey frames and tracks them between frames.

    State kept between frames: the region of the last detection (for the ROI search), the
    frames since the last full search, and each station's last pose (the ambiguity reference).
    """

    def __init__(self, stations: StationDatabase, params: DetectorParams = DetectorParams()):
        self.stations = stations
        self.params = params
        self.dictionary = stations_dictionary(stations, params.dictionary)
        self.aruco = make_aruco_detector(params, self.dictionary)
        self.aruco_roi = make_aruco_detector(params, self.dictionary, params.roi_threshold_window)
        self._objects = {s.name: self._station_points(s) for s in stations}
        self._roi: Optional[Tuple[int, int, int, int]] = None    # x0, y0, x1, y1 (px)
        self._since_full = 0
        self._last_pose: Dict[str, Tuple[float, Transform3D]] = {}
        self._image_size: Optional[Tuple[int, int]] = None
        self._camera: Optional[CameraModel] = None      # this frame's, for the edge refinement
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        self._cells = int(d.markerSize) + 2              # marker side in cells (1 border bit each side)

    @staticmethod
    def _station_points(station: Station) -> Dict[int, np.ndarray]:
        corners = marker_object_points(station.marker_size)
        return {m.id: np.array([m.station_T_marker().apply(c) for c in corners]) for m in station.markers}

    def reset(self) -> None:
        """Forget the tracked region and poses (e.g. after a camera change)."""
        self._roi = None
        self._since_full = 0
        self._last_pose.clear()

    # --- search ----------------------------------------------------------------------------
    def _detect(self, gray: np.ndarray, x0: int = 0, y0: int = 0, detector=None, refine: bool = True):
        """(ids, corners (N, 4, 2) full-image px) of the markers in ``gray`` (a crop at x0, y0).
        ``refine``: the edge refinement (corner_refinement "edges") of the station markers'
        corners; False for a downscaled image."""
        corners, ids, _ = (detector or self.aruco).detectMarkers(gray)
        if ids is None or len(ids) == 0:
            return [], []
        # CORNER_REFINE_APRILTAG returns the AprilTag library's corners, which sit +0.5 px (x and
        # y) from OpenCV's convention (pixel centres at integers): measured, and undone here.
        shift = -0.5 if self.params.corner_refinement == "apriltag" else 0.0
        c = [np.asarray(k, dtype=np.float64).reshape(4, 2) + (x0 + shift, y0 + shift) for k in corners]
        ids = [int(i) for i in np.asarray(ids).reshape(-1)]
        if refine and self.params.corner_refinement == "edges" and self._camera is not None:
            # On the crop (corners back in its px), undistorted with the full image's camera.
            crop_camera = CameraModel(self._camera.matrix - np.array([[0, 0, x0], [0, 0, y0], [0, 0, 0]]),
                                      self._camera.distortion)
            ours = [j for j, i in enumerate(ids) if self.stations.by_marker_id(i) is not None]
            if ours:
                refined = refine_corners_edges(gray, np.array([c[j] for j in ours]) - (x0, y0),
                                               crop_camera, self._cells) + (x0, y0)
                for j, k in zip(ours, refined):
                    c[j] = k
        if self.params.official_apriltag_images:
            # OpenCV's AprilTag bit patterns are the official images turned by 180 deg: for tags
            # printed from the official images, corner 0 is the official bottom-right.
            c = [np.roll(k, 2, axis=0) for k in c]
        return ids, c

    def _search_roi(self, gray: np.ndarray, roi):
        x0, y0, x1, y1 = roi
        crop = gray[y0:y1, x0:x1]
        if crop.shape[0] < 16 or crop.shape[1] < 16:
            return [], [], roi
        ids, corners = self._detect(crop, x0, y0, self.aruco_roi)
        return ids, corners, roi

    def _search_full(self, gray: np.ndarray, width: int, height: int):
        """The whole frame: at ``full_search_downscale`` first and, when that finds station
        markers, at full resolution in the ROI around them; else the whole frame at full
        resolution (the expensive case: small far markers, or nothing there)."""
        f = self.params.full_search_downscale
        if f < 1.0:
            small = cv2.resize(gray, (max(1, int(round(width * f))), max(1, int(round(height * f)))),
                               interpolation=cv2.INTER_AREA)
            ids, corners = self._detect(small, refine=False)
            ours = [c for i, c in zip(ids, corners) if self.stations.by_marker_id(i) is not None]
            if ours:
                # Back to full-resolution px (pixel centres: x = (x_small + 0.5) / f - 0.5).
                roi = self._next_roi([(c + 0.5) / f - 0.5 for c in ours], width, height, 2.0 / f)
                ids, corners, roi = self._search_roi(gray, roi)
                if any(self.stations.by_marker_id(i) is not None for i in ids):
                    return ids, corners, roi, "coarse+roi"
        ids, corners = self._detect(gray)
        return ids, corners, (0, 0, width, height), "full"

    def _next_roi(self, corners: Iterable[np.ndarray], width: int, height: int, extra: float = 0.0):
        """The box around ``corners`` (px), grown by ``roi_margin`` marker sides (at least
        ``roi_min_margin`` px) plus ``extra`` px, clipped to the image: (x0, y0, x1, y1)."""
        corners = list(corners)
        pts = np.concatenate([c.reshape(-1, 2) for c in corners])
        side = max(float(np.max(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1))) for c in corners)
        margin = max(self.params.roi_min_margin, self.params.roi_margin * side) + extra
        x0 = int(max(0, math.floor(pts[:, 0].min() - margin)))
        y0 = int(max(0, math.floor(pts[:, 1].min() - margin)))
        x1 = int(min(width, math.ceil(pts[:, 0].max() + margin) + 1))
        y1 = int(min(height, math.ceil(pts[:, 1].max() + margin) + 1))
        return x0, y0, x1, y1

    # --- one frame -------------------------------------------------------------------------
    def planned_roi(self) -> Optional[Tuple[int, int, int, int]]:
        """The region (x0, y0, x1, y1 px) the next ``process`` searches first, if its image has
        the size of the last one; None when it will search the whole frame (nothing tracked, or
        a full search is due)."""
        if self._roi is not None and self._since_full < self.params.full_search_period - 1:
            return self._roi
        return None

    def nothing_to_see(self, width: int, height: int) -> FrameResult:
        """What ``process`` gives for a ``width`` x ``height`` frame without any station marker
        in it, and the same change of the tracking (the track is lost), with no image: for a
        renderer that knows no marker is in view. (``process`` could still find a marker in the
        background of such an image: a false detection, never seen in our tests.)"""
        if self._image_size != (width, height):
            self._image_size = (width, height)
            self._roi = None
        search = ("roi+" if self.planned_roi() is not None else "") + "full"
        self._roi = None
        self._since_full = 0
        return FrameResult([], [], search, {})

    def process(self, gray: np.ndarray, camera: CameraModel, stamp: float = 0.0,
                full_frame: Optional[Callable[[], np.ndarray]] = None) -> FrameResult:
        """Detect, reject, solve and track in one grey frame taken at ``stamp`` (s).

        ``full_frame``: for an image made only where the detector looks (a rendered one):
        ``gray`` then needs to hold only the pixels of ``planned_roi()``, and the first time
        this frame's search goes beyond them it calls ``full_frame()`` for the whole frame (same
        size) and searches that instead. Without it ``gray`` is the whole frame.

        Raises ImageError for an empty or non-2D image, CameraInfoError when the image size
        differs from the camera_info's.
        """
        if gray is None or gray.ndim != 2 or gray.size == 0:
            raise ImageError("empty or non-grey image")
        height, width = gray.shape
        if camera.width and camera.height and (camera.width, camera.height) != (width, height):
            raise CameraInfoError(f"image is {width} x {height} px, camera_info says "
                                  f"{camera.width} x {camera.height}")
        if self._image_size != (width, height):
            self._image_size = (width, height)
            self._roi = None
        rejected: Dict[str, int] = {}
        p = self.params
        self._camera = camera

        found = None
        tried_roi = False
        if self.planned_roi() is not None:
            tried_roi = True
            ids, corners, roi = self._search_roi(gray, self._roi)
            kept = self._filter(ids, corners, width, height, roi, {})
            if kept:
                found = (ids, corners, roi, "roi")
                self._since_full += 1
        if found is None:
            if full_frame is not None:
                gray = full_frame()
                if gray is None or gray.shape != (height, width):
                    raise ImageError(f"full_frame() must return the whole {width} x {height} grey frame")
            ids, corners, roi, how = self._search_full(gray, width, height)
            found = (ids, corners, roi, ("roi+" if tried_roi else "") + how)
            self._since_full = 0
        ids, corners, roi, search = found
        kept = self._filter(ids, corners, width, height, roi, rejected)

        markers: List[MarkerDetection] = []
        stations: List[StationDetection] = []
        by_station: Dict[str, List[Tuple[int, np.ndarray]]] = {}
        for marker_id, c in kept:
            station = self.stations.by_marker_id(marker_id)
            by_station.setdefault(station.name, []).append((marker_id, c))
        for name, seen in by_station.items():
            m, s = self._solve_station(self.stations.get(name), seen, camera, stamp, rejected)
            markers.extend(m)
            if s is not None:
                stations.append(s)
                self._last_pose[name] = (stamp, s.camera_T_station)
        # The next ROI follows every station marker found, posed or not (an ambiguous far view
        # is still worth tracking).
        self._roi = self._next_roi([c for _, c in kept], width, height) if kept else None
        return FrameResult(markers, stations, search, rejected)

    def _filter(self, ids, corners, width, height, roi, rejected):
        """Drop ids of no station, markers cut by the image (or ROI) border, and repeated ids."""
        def count(reason):
            rejected[reason] = rejected.get(reason, 0) + 1

        b = self.params.border_margin
        x0, y0, x1, y1 = roi
        # A ROI edge inside the image cuts markers just like the image border.
        lo_x, lo_y = (x0 if x0 > 0 else 0) + b, (y0 if y0 > 0 else 0) + b
        hi_x, hi_y = (x1 if x1 < width else width) - 1 - b, (y1 if y1 < height else height) - 1 - b
        kept = []
        for marker_id, c in zip(ids, corners):
            if self.stations.by_marker_id(marker_id) is None:
                count("unknown_id")
                continue
            if (c[:, 0].min() < lo_x or c[:, 1].min() < lo_y or c[:, 0].max() > hi_x
                    or c[:, 1].max() > hi_y):
                count("at_border")
                continue
            kept.append((marker_id, c))
        counts: Dict[int, int] = {}
        for marker_id, _ in kept:
            counts[marker_id] = counts.get(marker_id, 0) + 1
        repeated = {i for i, n in counts.items() if n > 1}
        for i in repeated:
            rejected["repeated_id"] = rejected.get("repeated_id", 0) + counts[i]
        return [(i, c) for i, c in kept if i not in repeated]

    def _reference(self, name: str, stamp: float) -> Optional[Transform3D]:
        last = self._last_pose.get(name)
        if last is None or not (0.0 <= stamp - last[0] <= self.params.track_timeout):
            return None
        return last[1]

    def _solve_station(self, station: Station, seen, camera, stamp, rejected):
        p = self.params
        close = math.radians(p.ambiguity_max_angle_deg)
        within = math.radians(p.consistency_angle_deg)
        upright = math.radians(p.upright_max_tilt_deg) if p.upright_prior else None
        objects = self._objects[station.name]
        square = marker_object_points(station.marker_size)
        previous = self._reference(station.name, stamp)

        def count(reason, n=1):
            rejected[reason] = rejected.get(reason, 0) + n

        # Single-marker IPPE_SQUARE solutions, in the station frame (camera_T_station).
        singles = []   # (id, corners, candidates as station poses, marker candidates)
        for marker_id, c in seen:
            cand = solve_planar(square, c, camera, square=True)
            if cand is None or cand.errors[0] > p.max_reprojection_error:
                count("pose_failed")
                continue
            m_T_s = station.marker(marker_id).station_T_marker().inverse()
            as_station = PoseCandidates(tuple(q.compose(m_T_s) for q in cand.poses), cand.errors)
            singles.append((marker_id, c, as_station, cand))

        joint = None
        if len(singles) >= 2:
            obj = np.concatenate([objects[i] for i, _, _, _ in singles])
            img = np.concatenate([c for _, c, _, _ in singles])
            cand = solve_planar(obj, img, camera, square=False)
            if cand is not None:
                # Reference for the joint solve: the previous frame, else the unambiguous singles.
                reference = previous.rotation if previous is not None else None
                if reference is None:
                    sure = [s[2].poses[0] for s in singles
                            if len(s[2].poses) == 1 or s[2].errors[0] < p.ambiguity_ratio * s[2].errors[1]]
                    reference = sure[0].rotation if sure else None
                res = resolve_ambiguity(cand, p.joint_ambiguity_ratio, close, reference, within, upright)
                if res.pose is None and upright is not None:
                    level = levelled_solution(cand, obj, img, camera, upright, close)
                    if level is not None:
                        res = Resolution(level, res.ratio, "levelled")
                if res.pose is not None:
                    pose = res.pose
                    err = reprojection_rms(obj, img, pose, camera)
                    if err <= p.max_reprojection_error and pose.translation[2] > 0:
                        joint = StationDetection(station.name, pose,
                                                 tuple(sorted(i for i, _, _, _ in singles)), err, True)
                    else:
                        count("joint_error")
                else:
                    count("joint_ambiguous")

        markers = []
        if joint is not None:
            for marker_id, c, _, cand in singles:
                pose = joint.camera_T_station.compose(station.marker(marker_id).station_T_marker())
                err = reprojection_rms(square, c, pose, camera)
                ratio = cand.errors[0] / cand.errors[1] if len(cand.errors) > 1 and cand.errors[1] > 0 else 0.0
                markers.append(MarkerDetection(marker_id, station.name, c, pose, err, ratio, "joint"))
            return markers, joint

        # No joint pose: each marker on its own, tie-broken by the previous frame's station pose.
        reference = previous.rotation if previous is not None else None
        chosen = []
        for marker_id, c, as_station, cand in singles:
            res = resolve_ambiguity(as_station, p.ambiguity_ratio, close, reference, within, upright)
            if res.pose is None and upright is not None:
                level = levelled_solution(as_station, objects[marker_id], c, camera, upright, close)
                err = reprojection_rms(objects[marker_id], c, level, camera) if level is not None else math.inf
                if err <= p.max_reprojection_error:
                    pose = level.compose(station.marker(marker_id).station_T_marker())
                    markers.append(MarkerDetection(marker_id, station.name, c, pose, err, res.ratio, "single"))
                    chosen.append((err, marker_id, level))
                    continue
            if res.pose is None:
                count("ambiguous")
                continue
            k = next(j for j, q in enumerate(as_station.poses) if q is res.pose)
            markers.append(MarkerDetection(marker_id, station.name, c, cand.poses[k], cand.errors[k],
                                           res.ratio, "single"))
            chosen.append((cand.errors[k], marker_id, res.pose))
        if not chosen:
            return markers, None
        # The station pose from the best-fitting single marker (centre marker on a tie).
        chosen.sort(key=lambda e: (e[0], e[1] != station.centre_marker_id))
        err, _, pose = chosen[0]
        return markers, StationDetection(station.name, pose, tuple(sorted(e[1] for e in chosen)), err, False)
