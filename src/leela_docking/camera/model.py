"""The camera model: one calibrated camera (sensor_msgs/CameraInfo, camera_calibration's YAML),
its intrinsics, lens distortion and projection - the one the marker detector reads images with
and the simulator's renderer draws them with.

Frames (REP-103): points in the camera optical frame (z forward, x right, y down), metres.
Pixels follow OpenCV: the centre of pixel (0, 0) is at (0, 0). Normalised coordinates are
(x / z, y / z) of a ray, i.e. the undistorted pinhole image at unit focal length.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Mapping, Sequence, Tuple

import cv2
import numpy as np

from ..core.geometry import Transform3D

IDENTITY_3X3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")


class CameraInfoError(ValueError):
    """A calibration that cannot be used (zero focal length, unknown distortion model...)."""


def rvec_tvec(transform: Transform3D) -> Tuple[np.ndarray, np.ndarray]:
    """OpenCV's rotation vector and translation, each (3, 1), of ``transform`` (e.g.
    camera_T_object)."""
    rvec, _ = cv2.Rodrigues(np.asarray(transform.rotation, dtype=np.float64))
    return rvec.reshape(3, 1), np.asarray(transform.translation, dtype=np.float64).reshape(3, 1)


def transform_from_rvec_tvec(rvec, tvec) -> Transform3D:
    """The transform of OpenCV's rotation vector and translation (the inverse of rvec_tvec)."""
    rotation, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))
    return Transform3D(rotation, np.asarray(tvec, dtype=float).reshape(3))


def _floats(values) -> Tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(() if values is None else values, dtype=float).reshape(-1))


def _read_only(values: Tuple[float, ...]) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class CameraModel:
    """A calibrated camera as sensor_msgs/CameraInfo says it: image size (px; 0 = not given, not
    checked), K (3x3 row-major, px), distortion D in OpenCV's order (k1, k2, p1, p2[, k3[, ...]])
    of ``distortion_model`` (plumb_bob or rational_polynomial; any name without D), R (3x3) and
    P (3x4; default [K | 0]). Raises CameraInfoError.

    ``matrix`` (3x3) and ``distortion`` (D, zeros added up to 5 coefficients) are K and D as
    read-only arrays for OpenCV."""

    width: int
    height: int
    K: Tuple[float, ...]
    D: Tuple[float, ...] = ()
    distortion_model: str = "plumb_bob"
    R: Tuple[float, ...] = IDENTITY_3X3
    P: Tuple[float, ...] = ()
    camera_name: str = "camera"
    matrix: np.ndarray = field(init=False, repr=False, compare=False)
    distortion: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        k, d = _floats(self.K), _floats(self.D)
        if len(k) != 9 or not all(math.isfinite(v) for v in k):
            raise CameraInfoError(f"K must be 9 finite numbers, got {list(k)}")
        if not (k[0] > 0 and k[4] > 0):
            raise CameraInfoError(f"focal length must be > 0, got fx={k[0]}, fy={k[4]} (uncalibrated camera?)")
        if not all(math.isfinite(v) for v in d):
            raise CameraInfoError(f"D must be finite, got {list(d)}")
        if d and self.distortion_model not in DISTORTION_MODELS:
            raise CameraInfoError(f"distortion_model '{self.distortion_model}' is not supported "
                                  f"({', '.join(DISTORTION_MODELS)})")
        if len(d) not in (0, 4, 5, 8, 12, 14):
            raise CameraInfoError(f"D must have 0, 4, 5, 8, 12 or 14 coefficients, got {len(d)}")
        if int(self.width) < 0 or int(self.height) < 0:
            raise CameraInfoError(f"image size must be >= 0 (0: not given), got {self.width} x {self.height}")
        # Frozen: the fields are normalised (and the arrays made) once, here.
        normalised = {"width": int(self.width), "height": int(self.height), "K": k, "D": d, "R": _floats(self.R),
                      "P": _floats(self.P) or (k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0),
                      "matrix": _read_only(k).reshape(3, 3), "distortion": _read_only(d + (0.0,) * (5 - len(d)))}
        for name, value in normalised.items():
            object.__setattr__(self, name, value)

    @staticmethod
    def from_camera_info(K: Sequence[float], D: Sequence[float], distortion_model: str = "plumb_bob",
                         width: int = 0, height: int = 0) -> "CameraModel":
        """From CameraInfo's K (9, row-major), D, distortion_model and image size."""
        return CameraModel(width, height, K, D, distortion_model)

    @staticmethod
    def from_fov(width: int = 1280, height: int = 720, horizontal_fov_deg: float = 60.0,
                 distortion: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0)) -> "CameraModel":
        """An ideal camera: square pixels, the principal point in the image centre."""
        f = (width / 2.0) / math.tan(math.radians(horizontal_fov_deg) / 2.0)
        return CameraModel(width, height, (f, 0.0, (width - 1) / 2.0, 0.0, f, (height - 1) / 2.0, 0.0, 0.0, 1.0),
                           distortion)

    @staticmethod
    def from_calibration(data: Mapping[str, Any]) -> "CameraModel":
        """From camera_calibration's YAML (image_width, image_height, camera_name, camera_matrix,
        distortion_model, distortion_coefficients, rectification_matrix, projection_matrix).
        Raises CameraInfoError naming the bad key."""
        def matrix(key, rows, cols, required=True):
            m = data.get(key)
            if m is None and not required:
                return ()
            try:
                values = tuple(float(v) for v in m["data"])
                shape = (int(m["rows"]), int(m["cols"]))
            except (TypeError, KeyError, ValueError):
                raise CameraInfoError(f"{key}: must be {{rows, cols, data}}, got {m!r}")
            if (rows and shape != (rows, cols)) or len(values) != shape[0] * shape[1] or \
                    not all(math.isfinite(v) for v in values):
                raise CameraInfoError(f"{key}: must be {rows or 'n'} x {cols or 'n'} finite numbers, got {m!r}")
            return values
        try:
            width, height = int(data["image_width"]), int(data["image_height"])
        except (TypeError, KeyError, ValueError):
            raise CameraInfoError("image_width and image_height: must be integers")
        return CameraModel(width, height, matrix("camera_matrix", 3, 3),
                           matrix("distortion_coefficients", 0, 0, False) or (0.0,) * 5,
                           str(data.get("distortion_model", "plumb_bob")),
                           matrix("rectification_matrix", 3, 3, False) or IDENTITY_3X3,
                           matrix("projection_matrix", 3, 4, False),
                           str(data.get("camera_name", "camera")))

    def to_calibration(self) -> Dict[str, Any]:
        """camera_calibration's YAML mapping of this camera (from_calibration reads it back)."""
        def matrix(values, rows, cols):
            return {"rows": rows, "cols": cols, "data": list(values)}
        return {"image_width": self.width, "image_height": self.height, "camera_name": self.camera_name,
                "camera_matrix": matrix(self.K, 3, 3), "distortion_model": self.distortion_model,
                "distortion_coefficients": matrix(self.D, 1, len(self.D)),
                "rectification_matrix": matrix(self.R, 3, 3), "projection_matrix": matrix(self.P, 3, 4)}

    @staticmethod
    def from_yaml_file(path: str) -> "CameraModel":
        """From a camera_calibration YAML file (from_calibration)."""
        import yaml  # PyYAML ships with ROS; imported here so the module loads without it
        with open(path) as f:
            return CameraModel.from_calibration(yaml.safe_load(f))

    @property
    def distorted(self) -> bool:
        """Whether the lens bends the image (a non-zero distortion coefficient)."""
        return any(d != 0.0 for d in self.D)

    @property
    def horizontal_fov_deg(self) -> float:
        """The full horizontal field of view (deg) of the pinhole K."""
        return math.degrees(2.0 * math.atan2(self.width / 2.0, self.K[0]))

    def crop(self, x0: int, y0: int, width: int, height: int) -> "CameraModel":
        """The camera of the ``width`` x ``height`` px region of this one's image at (x0, y0) px:
        the principal point moved by (-x0, -y0)."""
        k, p = list(self.K), list(self.P)
        k[2], k[5], p[2], p[6] = k[2] - x0, k[5] - y0, p[2] - x0, p[6] - y0
        return replace(self, width=width, height=height, K=tuple(k), P=tuple(p))

    def project(self, camera_T_points: Transform3D, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of points (N, 3) given in the frame ``camera_T_points``
        maps into the camera optical frame, through the lens (cv2.projectPoints)."""
        rvec, tvec = rvec_tvec(camera_T_points)
        px, _ = cv2.projectPoints(np.asarray(points, np.float64).reshape(-1, 1, 3), rvec, tvec,
                                  self.matrix, self.distortion)
        return px.reshape(-1, 2)

    def distort(self, normalised: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) of normalised coordinates (N, 2): the lens and K applied."""
        n = np.asarray(normalised, dtype=np.float64).reshape(-1, 2)
        pts = np.column_stack([n, np.ones(len(n))]).reshape(-1, 1, 3)
        out, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.matrix, self.distortion)
        return out.reshape(-1, 2)

    def undistort(self, pixels: np.ndarray, iterations: int = 20, epsilon: float = 1e-10) -> np.ndarray:
        """Normalised coordinates (N, 2) of pixel coordinates (N, 2): the inverse of ``distort``,
        iterated at most ``iterations`` times to a change below ``epsilon`` (OpenCV's default of 5
        is not enough toward the image corners)."""
        src = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if not self.distorted:
            k = self.matrix
            y = (src[:, 0, 1] - k[1, 2]) / k[1, 1]
            x = (src[:, 0, 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
            return np.column_stack([x, y])
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, epsilon)
        if hasattr(cv2, "undistortPointsIter"):      # OpenCV 4.x
            out = cv2.undistortPointsIter(src, self.matrix, self.distortion, None, None, criteria)
        else:                                         # OpenCV 5.x: criteria moved into undistortPoints
            out = cv2.undistortPoints(src, self.matrix, self.distortion, None, None, criteria=criteria)
        return out.reshape(-1, 2)
