"""Camera images -> station markers and the station's pose (the Alvar replacement, SPEC 3 and 6):
``MarkerDetector``, its parameters, and what nodes/marker_detector publishes of a frame.

Pipeline of one frame (``MarkerDetector.process``):

1. ``images.image_to_gray`` (by the caller): raw ``sensor_msgs/Image`` bytes -> 8-bit grey image.
2. Marker search with ``cv2.aruco.ArucoDetector``: in a region of interest around the last
   detection (full resolution, one threshold pass), or over the whole frame every
   ``full_search_period`` frames, when nothing was tracked, or when the ROI search found no
   station marker. A full search runs on the image downscaled by ``full_search_downscale``
   first, then at full resolution in the ROI around what it found, and over the whole frame at
   full resolution only when the coarse pass found nothing (small far markers, or none).
3. Rejections (each counted in ``FrameResult.rejected``): ids of no station, markers cut by the
   image border (a corner within ``border_margin`` px of it), an id seen twice in one frame.
4. Per marker (``pnp``): ``cv2.solvePnPGeneric`` with ``SOLVEPNP_IPPE_SQUARE`` gives the two
   planar solutions; the ambiguity gate (``resolve_ambiguity``) accepts the best one only when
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
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, List, NamedTuple, Optional, Tuple

import cv2
import numpy as np

from ..core.config import at_least, in_range, non_negative, one_of, positive
from ..core.errors import ConfigError
from ..core.geometry import Transform3D
from ..core.station import Station, StationDatabase
from .corners import refine_corners_edges
from .images import ImageError
from .model import CameraInfoError, CameraModel
from .pnp import (PoseCandidates, Resolution, levelled_solution, marker_object_points, reprojection_rms,
                  resolve_ambiguity, solve_planar)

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


@dataclass
class DetectorParams:
    """Detection and pose estimation (the ``detector`` namespace of nodes/marker_detector). The defaults
    and these comments are written to config/marker_detector.yaml from here (config_files)."""
    # Chosen by measurement (synthetic 1280x720 renders, 60 deg HFOV, blur 0.8 px, noise 3 grey
    # levels, bearing +-20 deg, one core): a 50 mm marker is detected >= 90 % of the time up to
    # 3.25 m with DICT_APRILTAG_36h11 and 2.75 m with DICT_4X4_50 (Alvar, Table 6.3: 2.5 m); no
    # false detection of either on 60 noise / clutter / random-grid images; same time per frame.
    # 36h11's minimum Hamming distance of 11 (4x4_50: 4) makes a misread id far less likely.
    # The family itself is the station's (config/stations.yaml: dictionary); a name here overrides
    # it for experiments.
    dictionary: str = ""                      # cv2.aruco dictionary; "" = the stations' own (stations.yaml)
    # subpix: joint station yaw error 0.38 deg rms at 0.5-1 m (100 views), single marker 0.9 deg;
    # apriltag 0.32 deg joint but 4.1 deg single marker and ~30x slower; contour 1.1; none 0.8 deg.
    # edges (subpix, then lines fitted to the black square's four outer edges on undistorted
    # points, intersected): corner error against the simulator's true corners 0.165 px median
    # (subpix 0.358) on 34 rendered frames at 0.3-1 m; bash bench/detector (300 frames): joint
    # yaw error 0.044 deg median (subpix 0.101, AprilTag 3 library 0.066), position 0.66 mm
    # (0.88, 0.69); 3.98 ms per frame (subpix 3.25), 7.5x faster than AprilTag 3 (decimate 2).
    corner_refinement: str = "edges"          # none | subpix | contour | apriltag | edges
    # Print the markers with OpenCV (cv2.aruco.generateImageMarker). OpenCV's 36h11 images are the
    # official AprilTag images turned by 180 deg: for tags printed from the official images set
    # official_apriltag_images: true (else every pose is turned 180 deg about the marker normal).
    official_apriltag_images: bool = False    # markers printed from the AprilTag library's images
    border_margin: float = 3.0                # px, a corner this close to the image border drops the marker
    # 2.5 sides: a neighbour missed by the coarse pass (markers 2 sides apart, centre to centre)
    # still lies wholly inside the ROI.
    roi_margin: float = 2.5                   # marker sides added around the last detection's bounding box
    roi_min_margin: float = 24.0              # px, the least margin of the ROI
    full_search_period: int = 15              # frames, a full-frame search at least this often
                                              #   (0.5 s at 30 fps)
    full_search_downscale: float = 0.5        # 1, a full search first runs on the image scaled by this
    roi_threshold_window: int = 7             # px (odd), the ROI search's one adaptive-threshold window
    # IPPE's two planar solutions: the best is accepted when err_best / err_second < ambiguity_ratio,
    # or when the two rotations are within ambiguity_max_angle_deg (a frontal view); otherwise the
    # one within consistency_angle_deg of a reference (the station's joint pose, or its pose in the
    # previous frame no older than track_timeout), otherwise the marker is dropped.
    ambiguity_ratio: float = 0.2              # 1, the gate for one marker (4 corners)
    # The joint solve over >= 8 corners separates its two solutions better: in 103 ambiguous-looking
    # views at 1-3 m (solutions > 3 deg apart) the best one was never the wrong one below a ratio
    # of 0.7 (56 views); 0.5 keeps a margin.
    joint_ambiguity_ratio: float = 0.5        # 1, the same gate for the joint solve (>= 2 markers,
                                              #   8-12 corners)
    ambiguity_max_angle_deg: float = 3.0      # deg, ambiguous solutions this close: take the best
    consistency_angle_deg: float = 25.0       # deg, tie-break by a reference rotation within this
    track_timeout: float = 0.5                # s, the previous station pose serves as reference this long
    max_reprojection_error: float = 2.0       # px RMS, a worse single or joint pose is dropped
    # Upright prior (the station stands upright, the camera is mounted nearly level): of two
    # ambiguous solutions the one whose station up axis is within upright_max_tilt_deg of the
    # camera's up (-y optical), when exactly one is; when both are (a far frontal view: the pitch
    # mirror about the line of sight, tilted +-t around the truth) and their headings agree within
    # ambiguity_max_angle_deg, the levelled solution (held upright, their heading, translation
    # fitted). Straight on at 1.5-2.5 m, no previous frame (100 frames, simulator renders): station
    # pose output 86 % -> 100 %, centre marker alone 11 % -> 100 %, |yaw error| median 0.49 ->
    # 0.51 deg, max 4.9 -> 4.3 deg. Set false on a camera that is not level.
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
    """Topics and frames of nodes/marker_detector (its private namespace). The defaults and these
    comments are written to config/marker_detector.yaml from here (config_files)."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    # Topics are relative: under a robot's namespace (robot:=leela2) they are /leela2/cv_camera/...
    image_topic: str = "cv_camera/image_raw"       # sensor_msgs/Image (cv_camera, thesis 7.2)
    camera_info_topic: str = "cv_camera/camera_info"  # sensor_msgs/CameraInfo (calibration, thesis 6.1.2)
    output_topic: str = "ar_pose_marker"           # leela_docking/ArMarkers, what fake_marker also publishes
    camera_frame: str = ""            # frame_id of the output; "" = the image's header.frame_id (else put
                                      #   under the robot's tf_prefix, as the tf frames below)
    station_frame_prefix: str = "station_"    # tf child frame = prefix + station name + suffix,
    station_frame_suffix: str = "_detected"   #   e.g. station_room301_detected, parent = the camera frame
    publish_tf: bool = True
    warn_period: float = 5.0          # s, a repeated warning (dropped frames, markers) at most this often


MARKER_DETECTOR_NODE_CHECKS = {"warn_period": positive}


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
            crop_camera = self._camera.crop(x0, y0, gray.shape[1], gray.shape[0])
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
