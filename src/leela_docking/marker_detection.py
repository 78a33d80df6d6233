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
from typing import Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import cv2
import numpy as np

from .errors import ConfigError
from .geometry import Transform3D
from .station import Station, StationDatabase, StationMarker

DICTIONARIES = ("DICT_4X4_50", "DICT_4X4_100", "DICT_4X4_250", "DICT_4X4_1000",
                "DICT_5X5_50", "DICT_5X5_100", "DICT_5X5_250", "DICT_5X5_1000",
                "DICT_6X6_50", "DICT_6X6_100", "DICT_6X6_250", "DICT_6X6_1000",
                "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9",
                "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11")
CORNER_REFINEMENTS = {"none": "CORNER_REFINE_NONE", "subpix": "CORNER_REFINE_SUBPIX",
                      "contour": "CORNER_REFINE_CONTOUR", "apriltag": "CORNER_REFINE_APRILTAG"}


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
    corner_refinement: str = "subpix"         # none | subpix | contour | apriltag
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


def _choice(options):
    return lambda v: None if v in options else f"must be one of {sorted(options)}"


DETECTOR_CHECKS = {
    "dictionary": lambda v: None if v == "" or v in DICTIONARIES else f"must be '' or one of {list(DICTIONARIES)}",
    "corner_refinement": _choice(CORNER_REFINEMENTS),
    "border_margin": lambda v: None if v >= 0 else "must be >= 0",
    "roi_margin": lambda v: None if v >= 0 else "must be >= 0",
    "roi_min_margin": lambda v: None if v >= 0 else "must be >= 0",
    "full_search_period": lambda v: None if v >= 1 else "must be >= 1",
    "full_search_downscale": lambda v: None if 0.1 <= v <= 1 else "must be in [0.1, 1]",
    "roi_threshold_window": lambda v: None if v >= 3 and v % 2 == 1 else "must be an odd number >= 3",
    "ambiguity_ratio": lambda v: None if 0 < v <= 1 else "must be in (0, 1]",
    "joint_ambiguity_ratio": lambda v: None if 0 < v <= 1 else "must be in (0, 1]",
    "ambiguity_max_angle_deg": lambda v: None if v >= 0 else "must be >= 0",
    "consistency_angle_deg": lambda v: None if 0 < v <= 180 else "must be in (0, 180]",
    "track_timeout": lambda v: None if v >= 0 else "must be >= 0",
    "max_reprojection_error": lambda v: None if v > 0 else "must be > 0",
}


@dataclass
class MarkerDetectorNodeParams:
    """Topics and frames of nodes/marker_detector (its private namespace)."""

    image_topic: str = "/cv_camera/image_raw"
    camera_info_topic: str = "/cv_camera/camera_info"
    output_topic: str = "/ar_pose_marker"
    camera_frame: str = ""            # "" = the image's header.frame_id
    station_frame_prefix: str = "station_"
    station_frame_suffix: str = "_detected"
    publish_tf: bool = True
    warn_period: float = 5.0          # s, throttle of the warnings about dropped frames


MARKER_DETECTOR_NODE_CHECKS = {"warn_period": lambda v: None if v > 0 else "must be > 0"}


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
    how: str                      # "unique" | "ratio" | "close" | "reference" | "ambiguous"


def resolve_ambiguity(candidates: PoseCandidates, ratio_limit: float, close_angle: float,
                      reference: Optional[np.ndarray] = None,
                      reference_angle: float = math.pi) -> Resolution:
    """Choose between the two IPPE solutions (rotations compared in the same frame).

    - one solution, or err_best / err_second < ``ratio_limit``: the best ("unique", "ratio");
    - the two rotations within ``close_angle`` (rad) of each other (a frontal view, where the
      mirror solutions nearly coincide): the best ("close");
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
    if reference is not None:
        angles = [rotation_angle(p.rotation, reference) for p in poses]
        i = int(np.argmin(angles))
        if angles[i] <= reference_angle:
            return Resolution(poses[i], ratio, "reference")
    return Resolution(None, ratio, "ambiguous")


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
    def _detect(self, gray: np.ndarray, x0: int = 0, y0: int = 0, detector=None):
        """(ids, corners (N, 4, 2) full-image px) of the markers in ``gray`` (a crop at x0, y0)."""
        corners, ids, _ = (detector or self.aruco).detectMarkers(gray)
        if ids is None or len(ids) == 0:
            return [], []
        # CORNER_REFINE_APRILTAG returns the AprilTag library's corners, which sit +0.5 px (x and
        # y) from OpenCV's convention (pixel centres at integers): measured, and undone here.
        shift = -0.5 if self.params.corner_refinement == "apriltag" else 0.0
        c = [np.asarray(k, dtype=np.float64).reshape(4, 2) + (x0 + shift, y0 + shift) for k in corners]
        if self.params.official_apriltag_images:
            # OpenCV's AprilTag bit patterns are the official images turned by 180 deg: for tags
            # printed from the official images, corner 0 is the official bottom-right.
            c = [np.roll(k, 2, axis=0) for k in c]
        return [int(i) for i in np.asarray(ids).reshape(-1)], c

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
            ids, corners = self._detect(small)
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
    def process(self, gray: np.ndarray, camera: CameraModel, stamp: float = 0.0) -> FrameResult:
        """Detect, reject, solve and track in one grey frame taken at ``stamp`` (s).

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

        found = None
        tried_roi = False
        if self._roi is not None and self._since_full < p.full_search_period - 1:
            tried_roi = True
            ids, corners, roi = self._search_roi(gray, self._roi)
            kept = self._filter(ids, corners, width, height, roi, {})
            if kept:
                found = (ids, corners, roi, "roi")
                self._since_full += 1
        if found is None:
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
                res = resolve_ambiguity(cand, p.joint_ambiguity_ratio, close, reference, within)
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
            res = resolve_ambiguity(as_station, p.ambiguity_ratio, close, reference, within)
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
