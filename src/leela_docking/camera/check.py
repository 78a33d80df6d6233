"""The camera intrinsics check (nodes/check_camera, docs/calibration.md): one camera_info and a few
grey images in, pass/fail lines out. No rospy.

Lines: ``camera_info size`` (the calibration's image size is the images'), ``focal length``
(fx / fy near 1 for square pixels, a plausible field of view), ``principal point`` (inside the
image, near its centre), ``distortion`` (a model the detector reads); and with a measured
``distance`` (m, the lens to the face of a marker sheet or station held square to the camera):
``marker seen``, ``distance`` (the reference marker's distance read by the detector),
``marker side`` (the reference marker's width and height read from its four corners at the
measured distance, i.e. the image scale along x and y) and ``marker spacing`` (two markers of one
station the printed distance apart, at the measured distance: the scale away from the centre).

The reference marker is the station's centre marker when seen, else the one nearest the image
centre. Frames (REP-103): camera optical frame (z forward, x right, y down), metres, pixels.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np

from ..core.config import in_range, positive
from ..core.station import StationDatabase
from .detector import DetectorParams, MarkerDetection, MarkerDetector
from .model import DISTORTION_MODELS, CameraInfoError, CameraModel

PASS, SKIP, FAIL = "pass", "skip", "FAIL"

FIX_SIZE = ("the calibration is of another resolution: set cv_camera's image_width/image_height to the "
            "calibration's, or calibrate at this resolution (docs/calibration.md)")
FIX_CALIBRATE = "recalibrate with camera_calibration (docs/calibration.md) and install its camera_info.yaml"
FIX_MODEL = (f"calibrate with the default plumb_bob model (the detector reads {', '.join(DISTORTION_MODELS)}); "
             "cv_camera's camera_info_url must name the calibration file")
FIX_VIEW = ("hold the marker sheet (or stand the robot before a station) square to the camera, all its markers "
            "in the image, at the measured distance")


@dataclass
class CheckCameraParams:
    """Parameters of nodes/check_camera (private ``~name`` or ``name:=value`` on its command line)."""

    image_topic: str = "cv_camera/image_raw"          # sensor_msgs/Image
    camera_info_topic: str = "cv_camera/camera_info"  # sensor_msgs/CameraInfo
    # Measured with a tape from the lens to the marker face, the face square to the optical axis;
    # 0 skips the marker lines (intrinsics only).
    distance: float = 0.0            # m, lens to the reference marker's centre
    tolerance: float = 0.02          # 1, relative error allowed of distance, side and spacing
    images: int = 5                  # images read (the median of their markers is judged)
    timeout: float = 10.0            # s (wall), for the camera_info and the images
    # A webcam's pixels are square to well under 1 %; a calibration off by more fitted badly.
    max_aspect_error: float = 0.02   # 1, |fx / fy - 1|
    # Plausible fields of view of the thesis' kind of camera; outside, fx is not of this image.
    min_fov_deg: float = 20.0        # deg, horizontal
    max_fov_deg: float = 150.0       # deg, horizontal
    # A calibrated principal point sits within a few % of the centre; farther is a bad fit.
    max_principal_offset: float = 0.15   # 1, of the image width / height, from the image centre


CHECK_CAMERA_CHECKS = {
    "distance": in_range(0.0, None),
    "tolerance": in_range(0.0, 0.5, low_open=True),
    "images": in_range(1, None),
    "timeout": positive,
    "max_aspect_error": positive,
    "min_fov_deg": in_range(0.0, 180.0, low_open=True),
    "max_fov_deg": in_range(0.0, 180.0, low_open=True),
    "max_principal_offset": in_range(0.0, 0.5, low_open=True),
}


@dataclass(frozen=True)
class CheckLine:
    """One line of the report: the check, pass/skip/FAIL, what was measured, the fix of a FAIL."""

    name: str
    status: str
    value: str
    fix: str = ""

    def text(self) -> str:
        line = f"{self.status:<4}  {self.name:<17} {self.value}"
        return line + (f"\n      fix: {self.fix}" if self.fix else "")


@dataclass(frozen=True)
class CameraInfoFields:
    """The sensor_msgs/CameraInfo fields the check reads."""

    width: int
    height: int
    K: Tuple[float, ...]
    D: Tuple[float, ...]
    distortion_model: str


def command_line_params(argv: Sequence[str]) -> dict:
    """``name:=value`` arguments (values read as YAML: 0.50 a number), leaving out private
    parameters (``_name:=``, rospy's) and names with a slash (topic remaps)."""
    import yaml  # PyYAML ships with ROS; imported here so the module loads without it
    out = {}
    for arg in argv:
        name, sep, value = arg.partition(":=")
        if sep and name and not name.startswith("_") and "/" not in name:
            out[name] = yaml.safe_load(value) if value != "" else ""
    return out


def failed(lines: Iterable[CheckLine]) -> List[CheckLine]:
    return [line for line in lines if line.status == FAIL]


def report(lines: Iterable[CheckLine]) -> str:
    lines = list(lines)
    bad = failed(lines)
    summary = f"check_camera: {len(bad)} failed: {', '.join(line.name for line in bad)}" if bad else \
        "check_camera: all checks passed"
    return "\n".join([line.text() for line in lines] + [summary])


# -- intrinsics --------------------------------------------------------------------------------
def judge_intrinsics(info: CameraInfoFields, image_sizes: Sequence[Tuple[int, int]],
                     p: CheckCameraParams) -> Tuple[List[CheckLine], Optional[CameraModel]]:
    """The intrinsics lines, and the camera model when the marker lines can use it (its size is
    the images', its K and D readable)."""
    lines = []
    sizes = sorted(set((int(w), int(h)) for w, h in image_sizes))
    given = (int(info.width), int(info.height))
    if not sizes:
        lines.append(CheckLine("camera_info size", FAIL, f"{given[0]} x {given[1]}, no image received",
                               "start the camera (cv_camera) and check image_topic"))
    elif sizes != [given]:
        seen = ", ".join(f"{w} x {h}" for w, h in sizes)
        lines.append(CheckLine("camera_info size", FAIL, f"camera_info {given[0]} x {given[1]}, images {seen}", FIX_SIZE))
    else:
        lines.append(CheckLine("camera_info size", PASS, f"{given[0]} x {given[1]}, as the images"))
    k = tuple(float(v) for v in info.K)
    w, h = given
    if len(k) != 9 or not all(math.isfinite(v) for v in k) or k[0] <= 0 or k[4] <= 0:
        lines.append(CheckLine("focal length", FAIL, f"K = {list(k)} (uncalibrated: fx, fy must be > 0)", FIX_CALIBRATE))
        return lines, None
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    aspect = fx / fy
    fov = math.degrees(2.0 * math.atan2(w / 2.0, fx)) if w > 0 else float("nan")
    what = f"fx {fx:.1f}, fy {fy:.1f} px: fx/fy {aspect:.4f}, horizontal FOV {fov:.1f} deg"
    if abs(aspect - 1.0) > p.max_aspect_error:
        lines.append(CheckLine("focal length", FAIL, what + f" (square pixels: fx/fy within {p.max_aspect_error:.0%} of 1)",
                               FIX_CALIBRATE))
    elif not (p.min_fov_deg <= fov <= p.max_fov_deg):
        lines.append(CheckLine("focal length", FAIL, what + f" (plausible {p.min_fov_deg:g}-{p.max_fov_deg:g} deg)",
                               FIX_CALIBRATE + "; or the calibration is of another resolution"))
    else:
        lines.append(CheckLine("focal length", PASS, what))
    what = f"({cx:.1f}, {cy:.1f}) px in {w} x {h}"
    if not (0.0 <= cx < w and 0.0 <= cy < h):
        lines.append(CheckLine("principal point", FAIL, what + ": outside the image", FIX_CALIBRATE))
    else:
        off = max(abs(cx - (w - 1) / 2.0) / w, abs(cy - (h - 1) / 2.0) / h)
        status = FAIL if off > p.max_principal_offset else PASS
        lines.append(CheckLine("principal point", status,
                               what + f", {off:.1%} of the image from its centre (<= {p.max_principal_offset:.0%})",
                               FIX_CALIBRATE if status == FAIL else ""))
    try:
        camera = CameraModel.from_camera_info(k, tuple(info.D), info.distortion_model or "plumb_bob", w, h)
    except CameraInfoError as error:
        lines.append(CheckLine("distortion", FAIL, str(error), FIX_MODEL))
        return lines, None
    coefficients = ", ".join(f"{d:.4g}" for d in camera.D) or "none"
    lines.append(CheckLine("distortion", PASS, f"{camera.distortion_model}: {coefficients}"))
    return lines, (camera if sizes == [given] else None)


# -- scale from the markers ----------------------------------------------------------------------
class _Plane:
    """The marker face: through ``point`` with unit ``normal`` (camera frame)."""

    def __init__(self, point: np.ndarray, normal: np.ndarray):
        self.point, self.normal = point, normal / np.linalg.norm(normal)

    def intersect(self, rays: np.ndarray) -> np.ndarray:
        """Points (N, 3) where rays (N, 3) through the camera centre meet the plane."""
        s = (self.point @ self.normal) / (rays @ self.normal)
        return rays * s[:, None]


def _rays(camera: CameraModel, pixels: np.ndarray) -> np.ndarray:
    n = camera.undistort(np.asarray(pixels, dtype=float).reshape(-1, 2))
    return np.column_stack([n, np.ones(len(n))])


def _reference(detections: Sequence[MarkerDetection], stations: StationDatabase,
               camera: CameraModel) -> MarkerDetection:
    centres = [s.centre_marker_id for s in stations]
    seen = [d for d in detections if d.marker_id in centres]
    if seen:
        return seen[0]
    c = np.array([camera.K[2], camera.K[5]])
    return min(detections, key=lambda d: float(np.linalg.norm(d.corners.mean(axis=0) - c)))


def measure_frame(detections: Sequence[MarkerDetection], stations: StationDatabase, camera: CameraModel,
                  distance: float) -> Optional[dict]:
    """What one frame reads of the reference marker, ``distance`` (m) being the measured one:
    ``id``, ``distance`` (m, the detector's), ``width``/``height`` (m, mean of the two sides
    along x / y, on the face at the measured distance) and ``spacing``: (id, id, read, printed)
    of the reference's station markers farthest apart (m). None without a marker."""
    if not detections:
        return None
    ref = _reference(detections, stations, camera)
    station = stations.by_marker_id(ref.marker_id)
    pose = ref.camera_T_marker
    centre = np.asarray(pose.translation, dtype=float)
    plane = _Plane(centre * (distance / float(np.linalg.norm(centre))), pose.rotation[:, 2])
    c = plane.intersect(_rays(camera, ref.corners))      # top-left, top-right, bottom-right, bottom-left
    width = (np.linalg.norm(c[1] - c[0]) + np.linalg.norm(c[2] - c[3])) / 2.0
    height = (np.linalg.norm(c[3] - c[0]) + np.linalg.norm(c[2] - c[1])) / 2.0
    out = {"id": ref.marker_id, "station": station.name if station else "", "distance": float(np.linalg.norm(centre)),
           "width": float(width), "height": float(height), "spacing": None}
    mates = [d for d in detections if station is not None and d.marker_id != ref.marker_id
             and station.marker(d.marker_id) is not None]
    if mates:
        points = {d.marker_id: plane.intersect(_rays(camera, d.corners)).mean(axis=0) for d in mates + [ref]}
        ids = sorted(points)
        pairs = [(a, b) for i, a in enumerate(ids) for b in ids[i + 1:]]

        def printed(a, b):
            ma, mb = station.marker(a), station.marker(b)
            return math.hypot(ma.y - mb.y, ma.z - mb.z)
        a, b = max(pairs, key=lambda ab: printed(*ab))
        out["spacing"] = (a, b, float(np.linalg.norm(points[a] - points[b])), printed(a, b))
    return out


def detect_frames(grays: Sequence[np.ndarray], camera: CameraModel, stations: StationDatabase,
                  detector_params: Optional[DetectorParams] = None) -> List[List[MarkerDetection]]:
    """The detector's markers of each grey image (a fresh detector, frames as a sequence). By
    default its reprojection gate is wide: a wrong calibration fits the corners worse, and this
    check is to measure it, not to drop the markers."""
    detector = MarkerDetector(stations, detector_params or DetectorParams(max_reprojection_error=20.0))
    return [detector.process(g, camera, stamp=0.1 * i).markers for i, g in enumerate(grays)]


def _ratio_fix(ratio_x: Optional[float], ratio_y: Optional[float], tolerance: float) -> str:
    """The fix for an image scale off by ``ratio_x`` along x and ``ratio_y`` along y (read / true;
    None: not measured along that axis): a camera_info focal length f reads sizes as
    true * f_true / f, so the ratios are f_true / f."""
    bad = {axis: r for axis, r in (("fx", ratio_x), ("fy", ratio_y)) if r is not None and abs(r - 1.0) > tolerance}
    which = " and ".join(bad) + (" are" if len(bad) > 1 else " is")
    measured = ", ".join(f"{axis} x{r:.3f}" for axis, r in (("fx", ratio_x), ("fy", ratio_y)) if r is not None)
    return (f"the focal length {which} off (the true {measured} of camera_info's): "
            f"{FIX_CALIBRATE}; or the distance was measured wrong, or the sheet printed scaled (its 100 mm line)")


def _along(station, pair, ratio: float) -> Tuple[Optional[float], Optional[float]]:
    """(ratio along x, along y) of a scale ``ratio`` read between the markers ``pair``: side by
    side it tells fx only, one above the other fy only (None: not measured)."""
    a, b = station.marker(pair[0]), station.marker(pair[1])
    if abs(a.z - b.z) < 1e-6:
        return ratio, None
    if abs(a.y - b.y) < 1e-6:
        return None, ratio
    return ratio, ratio


def judge_markers(frames: Sequence[Sequence[MarkerDetection]], stations: StationDatabase,
                  camera: Optional[CameraModel], p: CheckCameraParams) -> List[CheckLine]:
    """The marker lines of the detections in ``frames`` at the measured ``p.distance``."""
    names = ("marker seen", "distance", "marker side", "marker spacing")
    if p.distance <= 0.0:
        return [CheckLine(n, SKIP, "no distance:=... given (m, lens to the marker face)") for n in names]
    if camera is None:
        return [CheckLine(n, SKIP, "needs a usable camera_info of the images' size (above)") for n in names]
    measured = [m for m in (measure_frame(f, stations, camera, p.distance) for f in frames) if m is not None]
    if not measured:
        return [CheckLine("marker seen", FAIL, f"no station marker in {len(frames)} images", FIX_VIEW)] + \
               [CheckLine(n, SKIP, "no marker seen") for n in names[1:]]
    ids = [m["id"] for m in measured]
    ref = max(set(ids), key=ids.count)
    ms = [m for m in measured if m["id"] == ref]
    station = stations.by_marker_id(ref)
    size = station.marker_size
    lines = [CheckLine("marker seen", PASS, f"marker {ref} of {station.name} in {len(ms)} of {len(frames)} images")]
    tol = p.tolerance
    d = float(np.median([m["distance"] for m in ms]))
    err = d / p.distance - 1.0
    what = f"marker {ref} at {d:.3f} m, measured {p.distance:.3f} m ({err:+.1%}, within {tol:.0%})"
    lines.append(CheckLine("distance", PASS, what) if abs(err) <= tol else
                 CheckLine("distance", FAIL, what, _ratio_fix(1.0 / (1.0 + err), 1.0 / (1.0 + err), tol)))
    wx = float(np.median([m["width"] for m in ms]))
    hy = float(np.median([m["height"] for m in ms]))
    rx, ry = wx / size, hy / size
    what = (f"marker {ref} {wx * 1000:.1f} x {hy * 1000:.1f} mm (width x height) at {p.distance:.3f} m, "
            f"printed {size * 1000:.1f} mm ({rx - 1:+.1%}, {ry - 1:+.1%})")
    ok = abs(rx - 1.0) <= tol and abs(ry - 1.0) <= tol
    lines.append(CheckLine("marker side", PASS, what) if ok else
                 CheckLine("marker side", FAIL, what, _ratio_fix(rx, ry, tol)))
    spacings = [m["spacing"] for m in ms if m["spacing"] is not None]
    if not spacings:
        lines.append(CheckLine("marker spacing", SKIP, f"one marker of {station.name} seen: no pair to measure"))
    else:
        pairs = [(a, b) for a, b, _, _ in spacings]
        pair = max(set(pairs), key=pairs.count)
        read = float(np.median([r for a, b, r, _ in spacings if (a, b) == pair]))
        printed = next(q for a, b, _, q in spacings if (a, b) == pair)
        r = read / printed
        what = (f"markers {pair[0]}-{pair[1]} {read * 1000:.1f} mm apart at {p.distance:.3f} m, "
                f"printed {printed * 1000:.1f} mm ({r - 1:+.1%})")
        lines.append(CheckLine("marker spacing", PASS, what) if abs(r - 1.0) <= tol else
                     CheckLine("marker spacing", FAIL, what,
                               "the scale differs away from the image centre: the distortion coefficients are "
                               f"off, {FIX_CALIBRATE}" if ok else _ratio_fix(*_along(station, pair, r), tol)))
    return lines


def check_camera(info: CameraInfoFields, grays: Sequence[np.ndarray], stations: StationDatabase,
                 p: CheckCameraParams, detector_params: Optional[DetectorParams] = None) -> List[CheckLine]:
    """All the lines for one camera_info and the grey images taken with it."""
    lines, camera = judge_intrinsics(info, [(g.shape[1], g.shape[0]) for g in grays], p)
    frames = detect_frames(grays, camera, stations, detector_params) if camera is not None and p.distance > 0 else []
    return lines + judge_markers(frames, stations, camera, p)
