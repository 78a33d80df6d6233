"""A camera for the simulator: renders what the robot's webcam sees, so the real marker detector
runs in the loop (SPEC 6). Pure numpy + OpenCV, no ROS.

Scene (all static, seeded): the floor (z = 0, tiled, stained), one wall behind each station that
stands against one (the plane ``wall_gap`` behind its face, with posters, sockets and a skirting
board; none behind a free-standing station; room.check_room makes it the room's wall there), each
station as a grey box (its body from config/stations.yaml: ``face_width`` x ``depth`` x
``height``) whose face carries its markers, each a white quiet zone around the dictionary's
black-bordered pattern (``marker_size`` is the black square's side, as in stations.yaml).
Lighting is a world-space gain + gradient; the camera adds vignetting, an exposure
curve (gain, gamma, saturation at 255), motion blur and sensor noise.

Frames: ``map_T_camera`` is the REP-103 optical frame (z forward, x right, y down) in the map;
the station frame is station.py's (x out of the face, y to a viewer's right, z up). Pixels follow
OpenCV: the centre of pixel (0, 0) is at (0, 0), so a marker corner lands where
``cv2.projectPoints`` puts it (with the camera's distortion).

How a frame is made (``CameraRenderer.render``), cheap where it may be and exact where the
detector looks:
1. background at 1/``background_scale`` resolution by ray casting (floor, walls, station boxes),
   motion-blurred there, scaled up (and cached while the camera pose does not change);
2. per station in front of the camera, its face (one plane: grey face + markers) warped with
   ``cv2.warpPerspective`` from a texture pyramid whose texels are exact area averages of the
   face pattern (box-filtered, so no aliasing), into the image region the face covers only,
   supersampled ``supersample`` x and reduced with INTER_AREA; then bent by the lens distortion
   (``cv2.remap`` with the precomputed undistortion map), motion-blurred, alpha-composited;
3. vignetting, exposure curve (a LUT), then gaussian + shot-like noise
   (sigma^2 = noise_sigma^2 + shot_noise * value, in output grey levels).
What the nearest face hides (all of the frame close to the station) is left out of steps 1-2:
the frame is the same, only cheaper. ``render(gray=True)`` makes the grey frame a detector
would make of the BGR one; ``render(region=...)`` only the pixels of a region (those the
detector will search: sim/rendered_camera.py), bit for bit as in the whole frame.

Motion blur: the image is the mean over the exposure ``[t - exposure_time, t]``; the caller
passes the camera pose at ``t - exposure_time`` and the blur is a line kernel along the image
motion of the visible markers' centres between the two poses (the same kernel everywhere).

Randomness: the textures come from ``seed``; the per-frame noise from a generator seeded with
``seed + 1`` (noise is drawn from a precomputed pool of gaussian samples at a random offset, so
a frame costs no random-number generation). Same seed, same calls: the same images.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Tuple

import cv2
import numpy as np

from ..config import in_range, non_negative, one_of, positive, probability
from ..geometry import Transform3D
from ..station import Station, body_home
from .camera_model import map_T_marker

NEAR = 0.005     # m, near clipping distance of the face warp
FAR = 30.0       # m, rays that hit nothing nearer see the far room colour
# cv2.COLOR_BGR2GRAY's weights, and how much of a channel's independent noise survives in grey.
GRAY_WEIGHTS = (0.114, 0.587, 0.299)
GRAY_NOISE_FACTOR = math.sqrt(sum(w * w for w in GRAY_WEIGHTS))


# --------------------------------------------------------------------------------------------
# Camera calibration (sensor_msgs/CameraInfo, camera_calibration's YAML)
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CameraInfo:
    """What CameraInfo says of the camera: image size (px), K (3x3 row-major, px), plumb_bob
    distortion D (k1, k2, p1, p2, k3), R (3x3) and P (3x4). The renderer applies K and D."""

    width: int
    height: int
    K: Tuple[float, ...]
    D: Tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    R: Tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    P: Tuple[float, ...] = ()
    distortion_model: str = "plumb_bob"
    camera_name: str = "camera"

    def __post_init__(self):
        if not (self.width > 0 and self.height > 0):
            raise ValueError(f"image size must be > 0, got {self.width} x {self.height}")
        if len(self.K) != 9 or not (self.K[0] > 0 and self.K[4] > 0):
            raise ValueError(f"K must be 9 numbers with fx, fy > 0, got {self.K}")
        if self.distortion_model != "plumb_bob" or len(self.D) not in (0, 4, 5):
            raise ValueError(f"only plumb_bob distortion (4 or 5 coefficients) is rendered, got "
                             f"{self.distortion_model} with {len(self.D)}")
        if not self.P:
            k = self.K
            object.__setattr__(self, "P", (k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0,
                                           0.0, 0.0, 1.0, 0.0))

    @property
    def matrix(self) -> np.ndarray:
        return np.array(self.K, dtype=float).reshape(3, 3)

    @property
    def distortion(self) -> np.ndarray:
        return np.array(tuple(self.D) + (0.0,) * (5 - len(self.D)), dtype=float)

    @property
    def distorted(self) -> bool:
        return any(d != 0.0 for d in self.D)

    @property
    def horizontal_fov_deg(self) -> float:
        return math.degrees(2.0 * math.atan2(self.width / 2.0, self.K[0]))

    @staticmethod
    def from_fov(width: int = 1280, height: int = 720, horizontal_fov_deg: float = 60.0,
                 distortion: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0)) -> "CameraInfo":
        """An ideal camera: square pixels, principal point at the image centre."""
        f = (width / 2.0) / math.tan(math.radians(horizontal_fov_deg) / 2.0)
        return CameraInfo(width, height, (f, 0.0, (width - 1) / 2.0, 0.0, f, (height - 1) / 2.0,
                                          0.0, 0.0, 1.0), tuple(float(d) for d in distortion))

    @staticmethod
    def from_calibration(data: Mapping[str, Any]) -> "CameraInfo":
        """From camera_calibration's YAML (image_width, image_height, camera_name, camera_matrix,
        distortion_model, distortion_coefficients, rectification_matrix, projection_matrix).
        Raises ValueError naming the bad key."""
        def matrix(key, rows, cols, required=True):
            m = data.get(key)
            if m is None and not required:
                return ()
            try:
                values = tuple(float(v) for v in m["data"])
                shape = (int(m["rows"]), int(m["cols"]))
            except (TypeError, KeyError, ValueError):
                raise ValueError(f"{key}: must be {{rows, cols, data}}, got {m!r}")
            if (rows and shape != (rows, cols)) or len(values) != shape[0] * shape[1] or \
                    not all(math.isfinite(v) for v in values):
                raise ValueError(f"{key}: must be {rows or 'n'} x {cols or 'n'} finite numbers, got {m!r}")
            return values
        try:
            width, height = int(data["image_width"]), int(data["image_height"])
        except (TypeError, KeyError, ValueError):
            raise ValueError("image_width and image_height: must be integers")
        distortion = matrix("distortion_coefficients", 0, 0, False)
        return CameraInfo(width, height, matrix("camera_matrix", 3, 3), distortion or (0.0,) * 5,
                          matrix("rectification_matrix", 3, 3, False) or CameraInfo.R,
                          matrix("projection_matrix", 3, 4, False),
                          str(data.get("distortion_model", "plumb_bob")),
                          str(data.get("camera_name", "camera")))

    @staticmethod
    def from_yaml_file(path: str) -> "CameraInfo":
        import yaml  # PyYAML ships with ROS; imported here so the module loads without it
        with open(path) as f:
            return CameraInfo.from_calibration(yaml.safe_load(f))


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

@dataclass
class RenderParams:
    """Scene, lighting and camera effects (config/camera_renderer.yaml). Reflectances are
    linear (0 black .. 1 white); grey levels are of the 8-bit output."""

    dictionary: str = ""                 # cv2.aruco dictionary; "" = each station's own
    marker_border_bits: int = 1          # cells, black border of each marker pattern
    quiet_zone: float = 0.01             # m, white margin around each marker's black square
    face_reflectance: float = 0.35       # 1, station face and body (grey)
    marker_white: float = 0.85           # 1, paper white
    marker_black: float = 0.04           # 1, printed black
    clutter: int = 14                    # number of posters/stains/boxes painted on walls and floor
    seed: int = 0                        # textures; the per-frame noise uses seed + 1
    light_gain: float = 1.0              # 1, global illumination (x exposure: >1 saturates)
    light_gradient_x: float = 0.05       # 1/m, relative change of illumination along map x
    light_gradient_y: float = -0.08      # 1/m, ... along map y
    light_gradient_z: float = -0.15      # 1/m, ... with height (lamps, shadow under desks)
    vignetting: float = 0.25             # 1, relative light loss at the image corners
    gamma: float = 2.2                   # 1, output = 255 * (gain * linear)^(1/gamma), clipped at 255
    exposure_time: float = 0.02          # s, motion blur integrates over this
    noise_sigma: float = 2.0             # grey levels, gaussian (read) noise
    shot_noise: float = 0.06             # grey levels, variance added per grey level of signal
    supersample: int = 2                 # 1, face region rendered this many times finer, then averaged ...
    supersample_below: float = 50.0      # px, ... while the largest marker side is shorter than this
    background_scale: int = 2            # 1, background rendered at 1/scale resolution


def _dictionary_name(v):
    return None if v == "" or (isinstance(getattr(cv2.aruco, v, None), int) and v.startswith("DICT_")) \
        else "must be '' (the station's) or a cv2.aruco predefined dictionary (DICT_APRILTAG_36h11, ...)"


RENDER_CHECKS = {
    "dictionary": _dictionary_name,
    "marker_border_bits": in_range(1, 4),
    "quiet_zone": non_negative,
    "face_reflectance": probability,
    "marker_white": probability,
    "marker_black": probability,
    "clutter": non_negative,
    "light_gain": positive,
    "vignetting": in_range(0, 1, high_open=True),
    "gamma": positive,
    "exposure_time": non_negative,
    "noise_sigma": non_negative,
    "shot_noise": non_negative,
    "supersample": in_range(1, 4),
    "supersample_below": non_negative,
    "background_scale": in_range(1, 8),
}


# Former parameters of camera_renderer/render: the stations' bodies are their own now.
RENDER_MOVED = {"face_width": body_home("face_width"), "face_height": body_home("height"),
                "station_depth": body_home("depth") + " and its wall_gap (the wall behind it)"}


def check_params(params: RenderParams) -> None:
    """Raise ValueError naming the first bad parameter (the node checks with the same table)."""
    for name, check in RENDER_CHECKS.items():
        problem = check(getattr(params, name))
        if problem:
            raise ValueError(f"{name}: {problem}, got {getattr(params, name)!r}")


# --------------------------------------------------------------------------------------------
# Small geometry helpers
# --------------------------------------------------------------------------------------------

def map_T_station3d(station: Station) -> Transform3D:
    c, s = math.cos(station.pose.yaw), math.sin(station.pose.yaw)
    return Transform3D(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                       np.array([station.pose.x, station.pose.y, 0.0]))


def marker_corners_3d(station: Station, marker) -> np.ndarray:
    """(4, 3) map coordinates of a marker's corners in the detector's order: top-left,
    top-right, bottom-right, bottom-left as seen by a viewer facing it."""
    h = station.marker_size / 2.0
    t = map_T_marker(station, marker)
    return np.array([t.apply(p) for p in ((-h, h, 0.0), (h, h, 0.0), (h, -h, 0.0), (-h, -h, 0.0))])


def _rvec_tvec(camera_T_map: Transform3D):
    rvec, _ = cv2.Rodrigues(np.asarray(camera_T_map.rotation, dtype=np.float64))
    return rvec, np.asarray(camera_T_map.translation, dtype=np.float64).reshape(3, 1)


def _clip_polygon(points: np.ndarray, depth: np.ndarray, near: float):
    """Sutherland-Hodgman against depth >= near, for a polygon whose depth is affine in its
    2D coordinates. Returns (clipped points, whether anything was cut)."""
    out = []
    n = len(points)
    cut = False
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        da, db = depth[i], depth[(i + 1) % n]
        if da >= near:
            out.append(a)
        else:
            cut = True
        if (da >= near) != (db >= near):
            t = (near - da) / (db - da)
            out.append(a + t * (b - a))
    return np.array(out).reshape(-1, points.shape[1]), cut


def _coverage(lo: float, hi: float, n: int) -> Tuple[int, np.ndarray]:
    """Fraction of each texel [i, i + 1) covered by [lo, hi) (texel units): (first index, fractions)."""
    i0 = max(0, int(math.floor(lo)))
    i1 = min(n, int(math.ceil(hi)))
    if i1 <= i0:
        return i0, np.zeros(0)
    edges = np.arange(i0, i1 + 1, dtype=np.float64)
    return i0, np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, 1.0)


def undistort_points(pixels: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Normalised (x', y') of distorted pixel coordinates (N, 2), iterated to convergence
    (OpenCV's default is 5 iterations: not enough toward the corners)."""
    src = np.asarray(pixels, np.float64).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    if hasattr(cv2, "undistortPointsIter"):      # OpenCV 4.x
        out = cv2.undistortPointsIter(src, K, D, None, None, criteria)
    else:                                         # OpenCV 5.x: criteria moved into undistortPoints
        out = cv2.undistortPoints(src, K, D, None, None, criteria=criteria)
    return out.reshape(-1, 2)


def motion_kernel(motion: Tuple[float, float]) -> Optional[np.ndarray]:
    """Line kernel (for cv2.filter2D, anchor at its centre) that smears each point along
    ``-motion`` px, i.e. back to where it was at the start of the exposure; None when the motion
    is under a tenth of a pixel. Anti-aliased by bilinear splatting of points along the line."""
    mx, my = float(motion[0]), float(motion[1])
    length = math.hypot(mx, my)
    if not length > 0.1:
        return None
    r = int(math.ceil(length)) + 1
    k = np.zeros((2 * r + 1, 2 * r + 1), np.float32)
    n = max(2, int(math.ceil(4 * length)))
    for lam in (np.arange(n) + 0.5) / n:
        # filter2D correlates: dst(p) = sum k(q) src(p + q - anchor); a sample at offset
        # +lam * motion puts the source's point p_t at p_t - lam * motion.
        x, y = r + lam * mx, r + lam * my
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        k[y0, x0] += (1 - fx) * (1 - fy)
        k[y0, x0 + 1] += fx * (1 - fy)
        k[y0 + 1, x0] += (1 - fx) * fy
        k[y0 + 1, x0 + 1] += fx * fy
    return k / k.sum()


def blur(img: np.ndarray, kernel: np.ndarray, border: int) -> np.ndarray:
    """cv2.filter2D with ``motion_kernel``'s kernel cut to its non-zero rows and columns (the
    anchor moved with them): a line is thin, so this costs a fraction of the square kernel."""
    rows, cols = np.nonzero(np.any(kernel != 0, axis=1))[0], np.nonzero(np.any(kernel != 0, axis=0))[0]
    r = kernel.shape[0] // 2
    cut = kernel[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    return cv2.filter2D(img, -1, cut, anchor=(r - int(cols[0]), r - int(rows[0])), borderType=border)


def _remap_tiled(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """``texture`` repeated over the plane, sampled at ``uv`` (h, w, 2 float32 texel
    coordinates). Wrapped here first: cv2.remap's BORDER_WRAP is slow far outside the texture."""
    size = np.array([texture.shape[1], texture.shape[0]], np.float32)
    np.clip(uv, -1e6, 1e6, out=uv)
    tiles = np.multiply(uv, 1.0 / size, dtype=np.float32)
    np.floor(tiles, out=tiles)
    tiles *= size
    uv -= tiles
    return cv2.remap(texture, uv, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)


# --------------------------------------------------------------------------------------------
# Textures
# --------------------------------------------------------------------------------------------

class FaceTexture:
    """The station face (grey rectangle + markers with quiet zones) as a pyramid of 2-channel
    uint8 textures (premultiplied radiance, alpha), each texel the exact area average of the
    pattern, lit by the world-space illumination. Levels are built when first needed."""

    # texels/m, 100 .. 6400 in steps of 2^(1/4): the level nearest the screen's density keeps
    # texels within 9 % of a pixel, which is what makes the box filter a pixel's area average.
    DENSITIES = tuple(100.0 * 2.0 ** (k / 4.0) for k in range(25))

    def __init__(self, station: Station, params: RenderParams, illumination):
        self.station = station
        self.params = params
        self.illumination = illumination
        p = params
        half = station.marker_size / 2.0 + p.quiet_zone
        ys = [-station.face_width / 2.0, station.face_width / 2.0] + [m.y + s * half for m in station.markers for s in (-1, 1)]
        zs = [0.0, station.height] + [m.z + s * half for m in station.markers for s in (-1, 1)]
        self.y_left, self.y_right = min(ys), max(ys)
        self.z_bottom, self.z_top = max(0.0, min(zs)), max(zs)
        dictionary_name = p.dictionary or station.dictionary
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
        cells = dictionary.markerSize + 2 * p.marker_border_bits
        self.bits = {}
        for m in station.markers:
            if m.id >= len(dictionary.bytesList):
                raise ValueError(f"marker id {m.id} of station {station.name} is not in {dictionary_name}")
            img = cv2.aruco.generateImageMarker(dictionary, m.id, cells, borderBits=p.marker_border_bits)
            self.bits[m.id] = (img > 127).astype(np.float64)
        self.levels: Dict[int, Tuple[np.ndarray, np.ndarray]] = {}
        self._planes: Dict[int, Tuple[np.ndarray, np.ndarray]] = {}
        self._opaque: Dict[int, Optional[Tuple[float, float, float, float]]] = {}

    def level_for(self, density: float) -> int:
        """The level whose texel density is nearest ``density`` (texels/m), in ratio."""
        k = int(round(4.0 * math.log2(max(density, 1e-9) / self.DENSITIES[0])))
        return min(max(k, 0), len(self.DENSITIES) - 1)

    def tex_from_face(self, level: int) -> np.ndarray:
        """3x3 affine: face coordinates (y_s, z_s, 1) -> texel coordinates (u, v, 1), OpenCV
        pixel centres; one texel of margin on every side."""
        d = self.DENSITIES[level]
        return np.array([[d, 0.0, -self.y_left * d + 0.5], [0.0, -d, self.z_top * d + 0.5], [0.0, 0.0, 1.0]])

    def texture(self, level: int) -> np.ndarray:
        if level not in self.levels:
            self.levels[level] = self._build(level)
        return self.levels[level]

    def opaque_rect(self, level: int) -> Optional[Tuple[float, float, float, float]]:
        """(y0, y1, z0, z1), station face coordinates (m): a rectangle where the level's texels
        and every bilinear sample between them are opaque (alpha 255), found in the texture
        itself (the run of opaque texels through its centre, checked whole), less one texel on
        every side; None when there is none."""
        if level not in self._opaque:
            opaque = self.planes(level)[1] == 255
            rows, cols = opaque.shape
            r, c = rows // 2, cols // 2
            rect = None
            if opaque[r, c]:
                def run(line, i):
                    """The first and last index of the run of True through ``line[i]``."""
                    before, after = line[i::-1], line[i:]
                    lo = i - (int(np.argmin(before)) - 1 if not before.all() else i)
                    hi = i + (int(np.argmin(after)) - 1 if not after.all() else len(after) - 1)
                    return lo, hi
                c0, c1 = run(opaque[r], c)
                r0, r1 = run(opaque[:, c], r)
                if opaque[r0:r1 + 1, c0:c1 + 1].all() and c1 - c0 > 2 and r1 - r0 > 2:
                    face_from_tex = np.linalg.inv(self.tex_from_face(level))
                    (ya, za, _), (yb, zb, _) = (face_from_tex @ np.array([[c0 + 1, r0 + 1, 1.0], [c1 - 1, r1 - 1, 1.0]]).T).T
                    rect = (min(ya, yb), max(ya, yb), min(za, zb), max(za, zb))
            self._opaque[level] = rect
        return self._opaque[level]

    def planes(self, level: int) -> Tuple[np.ndarray, np.ndarray]:
        """The level's value and alpha as two contiguous 1-channel images."""
        if level not in self._planes:
            tex = self.texture(level)
            self._planes[level] = (np.ascontiguousarray(tex[..., 0]), np.ascontiguousarray(tex[..., 1]))
        return self._planes[level]

    def _build(self, level: int) -> np.ndarray:
        p, st = self.params, self.station
        d = self.DENSITIES[level]
        # Texel edges at integers; texel 0 is the margin, the face starts at edge 1.
        width = int(math.ceil((self.y_right - self.y_left) * d)) + 2
        height = int(math.ceil((self.z_top - self.z_bottom) * d)) + 2
        u = lambda y: (y - self.y_left) * d + 1.0   # noqa: E731  (texel-edge coordinate)
        v = lambda z: (self.z_top - z) * d + 1.0    # noqa: E731
        value = np.zeros((height, width), np.float64)
        alpha = np.zeros((height, width), np.float64)

        def rect_cov(y0, y1, z0, z1):
            c0, cx = _coverage(u(y0), u(y1), width)
            r0, cy = _coverage(v(z1), v(z0), height)
            return r0, c0, np.outer(cy, cx)

        r0, c0, cov = rect_cov(-st.face_width / 2.0, st.face_width / 2.0, 0.0, st.height)
        alpha[r0:r0 + cov.shape[0], c0:c0 + cov.shape[1]] = cov
        value += p.face_reflectance * alpha
        s = st.marker_size
        for m in st.markers:
            hq = s / 2.0 + p.quiet_zone
            r0, c0, cov = rect_cov(m.y - hq, m.y + hq, m.z - hq, m.z + hq)
            sl = (slice(r0, r0 + cov.shape[0]), slice(c0, c0 + cov.shape[1]))
            # The quiet zone may stick out of the face: there it is opaque too.
            value[sl] += (p.marker_white - p.face_reflectance * alpha[sl]) * cov
            alpha[sl] = np.maximum(alpha[sl], cov) if p.quiet_zone > 0 else alpha[sl]
            # The pattern, cell by cell: texels = Cy @ (bits - white) @ Cx^T (exact areas).
            bits = self.bits[m.id]
            n = bits.shape[0]
            cell = s / n
            x_edges = [u(m.y - s / 2.0 + i * cell) for i in range(n + 1)]
            y_edges = [v(m.z + s / 2.0 - i * cell) for i in range(n + 1)]
            c0 = max(0, int(math.floor(x_edges[0])))
            c1 = min(width, int(math.ceil(x_edges[-1])))
            r0 = max(0, int(math.floor(y_edges[0])))
            r1 = min(height, int(math.ceil(y_edges[-1])))
            cx = np.zeros((c1 - c0, n))
            cy = np.zeros((r1 - r0, n))
            for i in range(n):
                k0, f = _coverage(x_edges[i], x_edges[i + 1], width)
                cx[k0 - c0:k0 - c0 + len(f), i] = f
                k0, f = _coverage(y_edges[i], y_edges[i + 1], height)
                cy[k0 - r0:k0 - r0 + len(f), i] = f
            levels = p.marker_black + bits * (p.marker_white - p.marker_black) - p.marker_white
            value[r0:r1, c0:c1] += cy @ levels @ cx.T
        # Light at texel centres (smooth: sampling it is exact enough).
        yc = self.y_left + (np.arange(width) - 0.5) / d
        zc = self.z_top - (np.arange(height) - 0.5) / d
        yy, zz = np.meshgrid(yc, zc)
        pts = map_T_station3d(st).rotation @ np.stack([np.zeros_like(yy).ravel(), yy.ravel(), zz.ravel()])
        pts = pts.T + map_T_station3d(st).translation
        light = self.illumination(pts).reshape(height, width)
        tex = np.empty((height, width, 2), np.uint8)
        # Display encoding after the (linear) area average; premultiplied by alpha.
        with np.errstate(divide="ignore", invalid="ignore"):
            linear = np.where(alpha > 0, value * light / np.maximum(alpha, 1e-12), 0.0)
        tex[..., 0] = np.clip(alpha * np.clip(linear, 0, 1) ** (1.0 / p.gamma) * 255.0 + 0.5, 0, 255)
        tex[..., 1] = np.clip(alpha * 255.0 + 0.5, 0, 255)
        return tex


def _noise_texture(rng: np.random.Generator, size: Tuple[int, int], scale: int) -> np.ndarray:
    """Smooth seeded noise in [-1, 1] that tiles (wraps) seamlessly."""
    h, w = size
    small = rng.standard_normal((max(2, h // scale), max(2, w // scale))).astype(np.float32)
    big = cv2.resize(np.tile(small, (3, 3)), (3 * w, 3 * h), interpolation=cv2.INTER_CUBIC)[h:2 * h, w:2 * w]
    return big / (np.abs(big).max() + 1e-6)


def floor_texture(rng: np.random.Generator, clutter: int, density: float, size_m: float = 2.0) -> np.ndarray:
    """BGR uint8 linear reflectance x 255 of a square floor tile of ``size_m`` (wraps): 0.5 m
    tiles of varying shade, grout, mottling, and ``clutter`` stains/papers/cables."""
    n = int(size_m * density)
    base = np.array([0.30, 0.33, 0.36])       # BGR, beige-grey linoleum
    tex = np.ones((n, n, 3), np.float32) * base
    tile = int(0.5 * density)
    for i in range(n // tile):
        for j in range(n // tile):
            tex[i * tile:(i + 1) * tile, j * tile:(j + 1) * tile] *= 1.0 + 0.12 * rng.uniform(-1, 1)
    tex *= (1.0 + 0.15 * _noise_texture(rng, (n, n), 16))[..., None]
    tex *= (1.0 + 0.06 * _noise_texture(rng, (n, n), 3))[..., None]
    grout = max(1, int(0.01 * density))
    for k in range(0, n, tile):
        tex[k:k + grout, :] *= 0.55
        tex[:, k:k + grout] *= 0.55
    img = np.clip(tex * 255.0, 0, 255).astype(np.uint8)
    for _ in range(clutter):
        colour = tuple(int(c) for c in rng.uniform(10, 200, 3))
        c = (int(rng.uniform(0, n)), int(rng.uniform(0, n)))
        kind = rng.integers(3)
        if kind == 0:   # stain
            axes = (int(rng.uniform(0.03, 0.15) * density), int(rng.uniform(0.03, 0.1) * density))
            cv2.ellipse(img, c, axes, float(rng.uniform(0, 180)), 0, 360, colour, -1, cv2.LINE_AA)
        elif kind == 1:  # sheet of paper
            box = ((float(c[0]), float(c[1])), (0.21 * density, 0.297 * density), float(rng.uniform(0, 180)))
            cv2.fillConvexPoly(img, cv2.boxPoints(box).astype(np.int32), (200, 205, 210), cv2.LINE_AA)
        else:            # cable
            pts = np.cumsum(rng.normal(0, 0.08 * density, (6, 2)), axis=0) + c
            cv2.polylines(img, [pts.astype(np.int32)], False, (15, 15, 15), max(1, int(0.008 * density)), cv2.LINE_AA)
    return img


def wall_texture(rng: np.random.Generator, clutter: int, density: float,
                 width_m: float = 6.0, height_m: float = 3.0) -> np.ndarray:
    """BGR uint8 of a wall strip ``width_m`` long (wraps) from the floor (bottom row) to
    ``height_m``: off-white paint, a skirting board, sockets, posters, a door frame."""
    w, h = int(width_m * density), int(height_m * density)
    tex = np.ones((h, w, 3), np.float32) * np.array([0.62, 0.66, 0.68])
    tex *= (1.0 + 0.08 * _noise_texture(rng, (h, w), 20))[..., None]
    tex *= (1.0 + 0.03 * _noise_texture(rng, (h, w), 2))[..., None]
    img = np.clip(tex * 255.0, 0, 255).astype(np.uint8)
    row = lambda z: int(h - z * density)   # noqa: E731
    cv2.rectangle(img, (0, row(0.08)), (w, h), (40, 45, 50), -1)                 # skirting
    door = int(rng.uniform(0.3, 0.7) * w)
    cv2.rectangle(img, (door, row(2.0)), (door + int(0.9 * density), h), (60, 90, 120), -1)
    cv2.rectangle(img, (door, row(2.0)), (door + int(0.9 * density), h), (30, 40, 50), max(1, int(0.04 * density)))
    for _ in range(clutter):
        x = int(rng.uniform(0, w))
        kind = rng.integers(3)
        if kind == 0:   # poster with a few blocks of colour and text lines
            pw, ph = int(rng.uniform(0.3, 0.8) * density), int(rng.uniform(0.4, 0.9) * density)
            y = row(rng.uniform(1.0, 1.9))
            cv2.rectangle(img, (x, y), (x + pw, y + ph), tuple(int(c) for c in rng.uniform(60, 230, 3)), -1)
            for _k in range(4):
                a = (x + int(rng.uniform(0, pw)), y + int(rng.uniform(0, ph)))
                cv2.circle(img, a, int(rng.uniform(0.03, 0.12) * density),
                           tuple(int(c) for c in rng.uniform(0, 255, 3)), -1, cv2.LINE_AA)
            for k in range(5):
                yy = y + int((0.6 + 0.07 * k) * ph)
                cv2.line(img, (x + pw // 10, yy), (x + pw * 8 // 10, yy), (30, 30, 30), 1, cv2.LINE_AA)
        elif kind == 1:  # socket
            s = int(0.08 * density)
            y = row(0.3)
            cv2.rectangle(img, (x, y - s), (x + s, y), (215, 220, 220), -1)
            cv2.circle(img, (x + s // 3, y - s // 2), max(1, s // 10), (30, 30, 30), -1)
            cv2.circle(img, (x + 2 * s // 3, y - s // 2), max(1, s // 10), (30, 30, 30), -1)
        else:            # shelf / box against the wall
            bw, bh = int(rng.uniform(0.3, 1.0) * density), int(rng.uniform(0.2, 0.8) * density)
            cv2.rectangle(img, (x, h - bh), (x + bw, h), tuple(int(c) for c in rng.uniform(20, 120, 3)), -1)
    return img


# --------------------------------------------------------------------------------------------
# The renderer
# --------------------------------------------------------------------------------------------

class CameraRenderer:
    """Renders BGR uint8 frames of ``stations`` seen by ``camera`` (see the module docstring)."""

    FLOOR_DENSITY = 200.0   # texels/m
    WALL_DENSITY = 150.0    # texels/m
    WALL_HEIGHT = 3.0       # m
    WALL_LENGTH = 6.0       # m, the wall texture repeats along the wall
    FAR_COLOUR = (0.45, 0.47, 0.48)   # BGR reflectance of rays that hit nothing

    def __init__(self, camera: CameraInfo, stations: Iterable[Station],
                 params: Optional[RenderParams] = None):
        self.params = p = params if params is not None else RenderParams()
        check_params(p)
        if isinstance(stations, Station):
            stations = (stations,)
        self.camera = camera
        self.stations: Tuple[Station, ...] = tuple(stations)
        self.K = camera.matrix
        self.D = camera.distortion
        self.timing: Dict[str, float] = {}
        texture_rng = np.random.default_rng(p.seed)
        self.rng = np.random.default_rng(p.seed + 1)
        self.faces = [FaceTexture(s, p, self.illumination) for s in self.stations]
        # The walls, each a point on it and x its normal into the room: a plane behind each
        # station that stands against one. (Not the room's four: each wall seen costs a remap of
        # the background, 15 ms a frame and more.)
        self.wall_poses = [s.wall_pose() for s in self.stations if s.wall_gap is not None]
        # Images are made in display encoding, 255 * linear^(1/gamma): multiplicative light,
        # vignetting and gain stay multiplications there, and 8 bits band less in the dark.
        self.encode = np.clip((np.arange(256) / 255.0) ** (1.0 / p.gamma) * 255.0 + 0.5, 0, 255).astype(np.uint8)
        self.floor_tex = cv2.LUT(floor_texture(texture_rng, p.clutter // 2, self.FLOOR_DENSITY), self.encode)
        self.wall_tex = cv2.LUT(wall_texture(texture_rng, p.clutter - p.clutter // 2, self.WALL_DENSITY,
                                             self.WALL_LENGTH, self.WALL_HEIGHT), self.encode)
        # Grey rendering (``render(gray=True)``) is the grey image the detector makes of the BGR
        # frame: every step after the textures is linear per channel (up to rounding and the
        # saturation at 255), so the textures' grey is taken first.
        self.floor_tex_gray = cv2.cvtColor(self.floor_tex, cv2.COLOR_BGR2GRAY)
        self.wall_tex_gray = cv2.cvtColor(self.wall_tex, cv2.COLOR_BGR2GRAY)
        w, h = camera.width, camera.height
        # Background rays: unit-depth directions (camera frame) of the low-resolution pixel
        # centres, through the lens (undistorted), so the background is distorted as well.
        b = p.background_scale
        self.bg_size = (int(math.ceil(w / b)), int(math.ceil(h / b)))
        gx, gy = np.meshgrid((np.arange(self.bg_size[0]) + 0.5) * b - 0.5,
                             (np.arange(self.bg_size[1]) + 0.5) * b - 0.5)
        rays = self._rays(np.stack([gx, gy], -1).reshape(-1, 2))
        self.bg_norm = np.ascontiguousarray(rays[:, :2].reshape(self.bg_size[1], self.bg_size[0], 2))
        margin = 0.05 * (rays[:, :2].max(axis=0) - rays[:, :2].min(axis=0))
        self.norm_bounds = (rays[:, :2].min(axis=0) - margin, rays[:, :2].max(axis=0) + margin)
        # Full-resolution undistortion map: for each output pixel, where it is in the ideal
        # pinhole image (px). Used to bend the pinhole-rendered face by the lens.
        if camera.distorted:
            fx, fy = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
            rays = self._rays(np.stack([fx, fy], -1).reshape(-1, 2))
            pin = rays[:, :2] * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]
            self.pinhole_map = pin.reshape(h, w, 2).astype(np.float32)
            self.pinhole_map_fixed = cv2.convertMaps(self.pinhole_map, None, cv2.CV_16SC2)
            self.pinhole_bounds = (float(pin[:, 0].min()), float(pin[:, 1].min()),
                                   float(pin[:, 0].max()), float(pin[:, 1].max()))
        else:
            self.pinhole_map = None
            self.pinhole_bounds = (0.0, 0.0, float(w - 1), float(h - 1))
        # Vignetting (x 128 fixed point for cv2.multiply with saturation), exposure LUT, noise.
        xx, yy = np.meshgrid((np.arange(w) - self.K[0, 2]) / (w / 2.0), (np.arange(h) - self.K[1, 2]) / (h / 2.0))
        r2 = (xx ** 2 + yy ** 2) / 2.0
        # Exposure: light_gain and vignetting (a loss of light v) scale linear light, so the
        # display-encoded image by (gain * v)^(1/gamma); the uint8 saturation is the clipping.
        self.gain_map = self.gain_map_gray = None
        if p.vignetting > 0 or p.light_gain != 1.0:
            v = (p.light_gain * np.clip(1.0 - p.vignetting * r2, 0.0, 1.0)) ** (1.0 / p.gamma)
            self.gain_map_gray = np.ascontiguousarray(v.astype(np.float32))
            self.gain_map = cv2.merge([self.gain_map_gray] * 3)
        self.sigma_lut = np.sqrt(p.noise_sigma ** 2 + p.shot_noise * np.arange(256)).astype(np.float32)
        # Independent noise in B, G, R averages down in their grey (0.114 B + 0.587 G + 0.299 R):
        # sigma times the root of the sum of the squared weights.
        self.sigma_lut_gray = (self.sigma_lut * GRAY_NOISE_FACTOR).astype(np.float32)
        self.noisy = p.noise_sigma > 0 or p.shot_noise > 0
        self.noise_pool = None
        if self.noisy:
            self.noise_pool = np.random.default_rng(p.seed + 2).standard_normal(
                (h + h // 2, 3 * w + 96), dtype=np.float32)
        self._bg_cache: Tuple[bytes, Dict[bytes, np.ndarray]] = (b"", {})   # pose -> window -> image
        self.last_window: Tuple[int, int, int, int] = (0, 0, w, h)   # px, the last frame's rendered pixels
        self.skip_hidden = True   # False renders what a face hides too (the same frame; for tests)

    # --- geometry ----------------------------------------------------------------------------
    def _rays(self, pixels: np.ndarray) -> np.ndarray:
        """Directions (x, y, 1) in the camera frame of distorted pixel coordinates (N, 2)."""
        if self.camera.distorted:
            n = undistort_points(pixels, self.K, self.D)
        else:
            n = (pixels - [self.K[0, 2], self.K[1, 2]]) / [self.K[0, 0], self.K[1, 1]]
        return np.concatenate([n, np.ones((len(n), 1))], axis=1).astype(np.float32)

    def project(self, map_T_camera: Transform3D, points: np.ndarray) -> np.ndarray:
        """(N, 2) pixel coordinates of map points (N, 3), as cv2.projectPoints puts them."""
        rvec, tvec = _rvec_tvec(map_T_camera.inverse())
        px, _ = cv2.projectPoints(np.asarray(points, np.float64).reshape(-1, 1, 3), rvec, tvec, self.K, self.D)
        return px.reshape(-1, 2)

    def marker_corners(self, map_T_camera: Transform3D, margin: float = 0.0) -> Dict[int, np.ndarray]:
        """Marker id -> (4, 2) px corners (detector order) of every marker in front of the camera,
        facing it, with all four corners inside the image grown by ``margin`` px."""
        camera_T_map = map_T_camera.inverse()
        out = {}
        for st in self.stations:
            for m in st.markers:
                corners = marker_corners_3d(st, m)
                cam = np.array([camera_T_map.apply(c) for c in corners])
                normal = camera_T_map.rotation @ map_T_marker(st, m).rotation[:, 2]
                if np.any(cam[:, 2] <= NEAR) or float(np.dot(normal, cam.mean(axis=0))) >= 0:
                    continue
                px = self.project(map_T_camera, corners)
                if np.all((px >= -0.5 - margin) & (px <= [self.camera.width - 0.5 + margin,
                                                           self.camera.height - 0.5 + margin])):
                    out[m.id] = px
        return out

    def image_motion(self, map_T_camera: Transform3D, previous: Optional[Transform3D]) -> Tuple[float, float]:
        """Mean image motion (px) of the visible markers' centres from ``previous`` (the pose an
        exposure earlier) to ``map_T_camera``; without markers in view, of the point 1.5 m ahead
        on the optical axis. (0, 0) without a previous pose."""
        if previous is None:
            return 0.0, 0.0
        camera_T_map = map_T_camera.inverse()
        prev_T_map = previous.inverse()
        centres = []
        for st in self.stations:
            for m in st.markers:
                c = map_T_marker(st, m).translation
                a, b = camera_T_map.apply(c), prev_T_map.apply(c)
                if a[2] > NEAR and b[2] > NEAR:
                    px = self.project(map_T_camera, c[None])[0]
                    if 0 <= px[0] < self.camera.width and 0 <= px[1] < self.camera.height:
                        centres.append(c)
        if not centres:
            centres = [map_T_camera.apply((0.0, 0.0, 1.5))]
        pts = np.array(centres)
        now = self.project(map_T_camera, pts)
        before = self.project(previous, pts)
        d = (now - before).mean(axis=0)
        return float(d[0]), float(d[1])

    def illumination(self, points: np.ndarray) -> np.ndarray:
        """Relative illumination (1) at map points (N, 3): 1 + gradient . p, kept in [0.2, 2]."""
        p = self.params
        g = np.array([p.light_gradient_x, p.light_gradient_y, p.light_gradient_z], dtype=np.float32)
        return np.clip(1.0 + np.asarray(points, np.float32) @ g, 0.2, 2.0)

    # --- rendering -----------------------------------------------------------------------------
    def render(self, map_T_camera: Transform3D, previous_map_T_camera: Optional[Transform3D] = None,
               gray: bool = False, region: Optional[Tuple[int, int, int, int]] = None) -> np.ndarray:
        """One uint8 frame seen from ``map_T_camera`` (optical frame in the map);
        ``previous_map_T_camera``, the pose ``exposure_time`` earlier, blurs it.

        BGR (height x width x 3), or with ``gray`` the grey image (height x width) a detector
        makes of it with cv2.COLOR_BGR2GRAY, rendered directly at about a third of the cost:
        the same scene, the same up to rounding (and saturation of single channels), with the
        noise that survives the conversion (independent per channel, so GRAY_NOISE_FACTOR of
        it). ``region`` (x0, y0, x1, y1) px: only those pixels are rendered, the rest of the
        frame is 0; they are the whole frame's pixels (bit for bit; see test_sim_render), and
        the frame draws the same random numbers, so later frames do not depend on it."""
        w, h = self.camera.width, self.camera.height
        if region is None:
            window = (0, 0, w, h)
        else:
            x0, y0, x1, y1 = (int(v) for v in region)
            window = (max(0, x0), max(0, y0), min(w, x1), min(h, y1))
        self.last_window = window
        t0 = time.perf_counter()
        motion = self.image_motion(map_T_camera, previous_map_T_camera) if self.params.exposure_time > 0 else (0.0, 0.0)
        kernel = motion_kernel(motion)
        if window[2] <= window[0] or window[3] <= window[1]:
            if self.noisy:
                self._noise_offset()
            self.timing = {"background": 0.0, "faces": 0.0, "camera": 0.0, "total": time.perf_counter() - t0}
            return np.zeros((h, w) if gray else (h, w, 3), np.uint8)
        camera_T_map = map_T_camera.inverse()
        order = sorted(range(len(self.stations)),
                       key=lambda i: -np.linalg.norm(camera_T_map.apply((self.stations[i].pose.x, self.stations[i].pose.y, 0.0))))
        # Close to a station its face fills the frame (or the window): what lies behind it, the
        # background and farther faces, is not rendered at all.
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        hidden = next((k for k in range(len(order) - 1, -1, -1)
                       if self.skip_hidden and self._covers(camera_T_map, self.faces[order[k]], window, reach)), None)
        shape = (window[3] - window[1], window[2] - window[0])
        box = None
        if hidden is None and self.skip_hidden:
            # (face index, box) of the nearest face opaque over a large box of the window.
            box = next(((i, b) for i, b in ((i, self._opaque_box(camera_T_map, self.faces[i], window, reach))
                                            for i in reversed(order)) if b is not None), None)
        if hidden is None and box is None:
            img = self._background(map_T_camera, motion, gray, window)
        else:
            img = np.zeros(shape if gray else shape + (3,), np.uint8)
        if box is not None:
            # The background around the box where a face hides it (a face nearer than any other
            # drawn over it later): the window less the box, in four bands.
            (wx0, wy0, wx1, wy1), (bx0, by0, bx1, by1) = window, box[1]
            for band in ((wx0, wy0, wx1, by0), (wx0, by1, wx1, wy1), (wx0, by0, bx0, by1), (bx1, by0, wx1, by1)):
                if band[2] > band[0] and band[3] > band[1]:
                    img[band[1] - wy0:band[3] - wy0, band[0] - wx0:band[2] - wx0] = \
                        self._background(map_T_camera, motion, gray, band)
        t1 = time.perf_counter()
        for k, i in enumerate(order):
            if hidden is None or k >= hidden:
                self._face(img, camera_T_map, self.faces[i], kernel, window, opaque=k == hidden,
                           opaque_box=box[1] if box is not None and box[0] == i else None)
        t2 = time.perf_counter()
        img = self._camera_effects(img, gray, window)
        if window != (0, 0, w, h):
            full = np.zeros((h, w) if gray else (h, w, 3), np.uint8)
            full[window[1]:window[3], window[0]:window[2]] = img
            img = full
        t3 = time.perf_counter()
        self.timing = {"background": t1 - t0, "faces": t2 - t1, "camera": t3 - t2, "total": t3 - t0}
        return img

    def _background(self, map_T_camera: Transform3D, motion: Tuple[float, float], gray: bool = False,
                    window: Optional[Tuple[int, int, int, int]] = None) -> np.ndarray:
        """The background of the pixels ``window`` (x0, y0, x1, y1; the whole frame when None),
        an image of the window's size: BGR, or grey with ``gray``."""
        window = window or (0, 0, self.camera.width, self.camera.height)
        key = (np.asarray(map_T_camera.rotation).tobytes() + np.asarray(map_T_camera.translation).tobytes()
               + np.array(motion).tobytes())
        part = np.array(window + (gray,)).tobytes()
        if self._bg_cache[0] != key:
            self._bg_cache = (key, {})
        if part in self._bg_cache[1]:
            return self._bg_cache[1][part].copy()
        p = self.params
        bw, bh = self.bg_size
        b = p.background_scale
        kernel = motion_kernel((motion[0] / b, motion[1] / b))
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        # The low-resolution pixels the window's pixels are interpolated from (a full-resolution
        # x sits at (x + 0.5) / b - 0.5 low-resolution px), and the blur's reach around them.
        wx0, wy0, wx1, wy1 = window
        c0 = max(0, int(math.floor((wx0 + 0.5) / b - 0.5)) - 1 - reach)
        r0 = max(0, int(math.floor((wy0 + 0.5) / b - 0.5)) - 1 - reach)
        c1 = min(bw, int(math.ceil((wx1 - 0.5) / b - 0.5)) + 2 + reach)
        r1 = min(bh, int(math.ceil((wy1 - 0.5) / b - 0.5)) + 2 + reach)
        bg_norm = np.ascontiguousarray(self.bg_norm[r0:r1, c0:c1])
        nh, nw = bg_norm.shape[:2]
        R = np.asarray(map_T_camera.rotation, np.float64)
        c = np.asarray(map_T_camera.translation, np.float64)
        g = np.array([p.light_gradient_x, p.light_gradient_y, p.light_gradient_z])
        # Every quantity below is linear (or projective) in a pixel's normalised coordinates
        # r = (x', y', 1), so one cv2.transform / perspectiveTransform per surface does it.
        walls = []
        for wall in self.wall_poses:
            cy_, sy_ = math.cos(wall.yaw), math.sin(wall.yaw)
            n = np.array([cy_, sy_, 0.0])                     # the wall's normal into the room, map
            m = np.array([-sy_, cy_, 0.0])                    # along the wall
            cxs, cys = float(n @ (c - [wall.x, wall.y, 0.0])), float(m @ (c - [wall.x, wall.y, 0.0]))
            if cxs > 0.0:
                walls.append((n @ R, m @ R, -cxs, cys))

        def linear(v):
            """v . (x', y', 1) per pixel (float32), in one pass."""
            return cv2.transform(bg_norm, np.array([v], np.float64)).reshape(nh, nw)

        def ray_parameter(numerator, denominator):
            """numerator / denominator where positive, FAR elsewhere (float32)."""
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.float32(numerator) / denominator
                np.copyto(t, np.float32(FAR), where=~(t > 0))
            return t

        best = ray_parameter(-c[2], linear(R[2]))            # floor z = 0
        np.minimum(best, np.float32(FAR), out=best)
        floor = best < FAR
        wall_hit = []
        for nR, mR, B, cys in walls:
            tw = ray_parameter(B, linear(nR))
            hit = tw < best
            np.copyto(best, tw, where=hit)
            floor &= ~hit
            for earlier in wall_hit:
                earlier[0] &= ~hit
            wall_hit.append([hit, nR, mR, B, cys])
        far = np.empty((1, 1, 3), np.uint8)
        far[:] = (np.array(self.FAR_COLOUR) ** (1.0 / p.gamma)) * 255.0
        if gray:
            out = np.full((nh, nw), cv2.cvtColor(far, cv2.COLOR_BGR2GRAY)[0, 0], np.uint8)
        else:
            out = np.tile(far, (nh, nw, 1))

        def paint(texture, H, hit):
            """``texture`` through the homography H (normalised coordinates -> texels) where
            ``hit``, within the box around it only (the floor is the lower part of a frame)."""
            rows, cols = np.flatnonzero(hit.any(axis=1)), np.flatnonzero(hit.any(axis=0))
            if len(rows) == 0:
                return
            box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
            norm = np.ascontiguousarray(bg_norm[box])
            uv = cv2.perspectiveTransform(norm.reshape(-1, 1, 2), H).reshape(norm.shape)
            cv2.copyTo(_remap_tiled(texture, uv), np.ascontiguousarray(hit[box]).view(np.uint8), out[box])

        d = self.FLOOR_DENSITY
        paint(self.floor_tex_gray if gray else self.floor_tex,
              np.array([d * (c[0] * R[2] - c[2] * R[0]), d * (c[1] * R[2] - c[2] * R[1]), R[2]]), floor)
        for hit, nR, mR, B, cys in wall_hit:
            d = self.WALL_DENSITY
            # along = cys + t (m.R r), height = c_z + t (R_2 r), t = B / (n.R r): times (n.R r).
            Hw = np.array([d * (cys * nR + B * mR),
                           (self.WALL_HEIGHT * d - 0.5) * nR - d * (c[2] * nR + B * R[2]),
                           nR])
            paint(self.wall_tex_gray if gray else self.wall_tex, Hw, hit)
        # Light 1 + g.(c + t d) at the hit point (1 where nothing is hit), display-encoded.
        if np.any(g != 0):
            light = np.float32(1.0 + g @ c) + best * linear(g @ R)
            np.copyto(light, np.float32(1.0), where=best >= FAR)
            np.clip(light, 0.2, 2.0, out=light)
            light = cv2.pow(light, 1.0 / p.gamma)
            out = cv2.multiply(out, light if gray else cv2.merge([light] * 3), dtype=cv2.CV_8U)
        for st in self.stations:
            self._draw_box(out, map_T_camera, st, (c0, r0))
        if kernel is not None:
            out = blur(out, kernel, cv2.BORDER_REPLICATE)
        if b > 1:
            out = cv2.resize(out, (nw * b, nh * b), interpolation=cv2.INTER_LINEAR)
        full = np.ascontiguousarray(out[wy0 - r0 * b:wy1 - r0 * b, wx0 - c0 * b:wx1 - c0 * b])
        self._bg_cache[1][part] = full
        return full.copy()

    def _draw_box(self, small: np.ndarray, map_T_camera: Transform3D, st: Station,
                  origin: Tuple[int, int] = (0, 0)) -> None:
        """The station's box (face, sides, top: flat grey, lit at their centres) into the
        low-resolution background (a crop of it at ``origin``, low-resolution px); faces turned
        away from the camera are skipped."""
        p = self.params
        to_map = map_T_station3d(st)
        camera_T_map = map_T_camera.inverse()
        hw, fh, dp = st.face_width / 2.0, st.height, st.depth
        cam_s = to_map.inverse().apply(map_T_camera.translation)
        faces = (((0, -hw, 0), (0, hw, 0), (0, hw, fh), (0, -hw, fh), 1.0, cam_s[0] > 0),
                 ((0, hw, 0), (-dp, hw, 0), (-dp, hw, fh), (0, hw, fh), 0.75, cam_s[1] > hw),
                 ((0, -hw, 0), (-dp, -hw, 0), (-dp, -hw, fh), (0, -hw, fh), 0.75, cam_s[1] < -hw),
                 ((0, -hw, fh), (0, hw, fh), (-dp, hw, fh), (-dp, -hw, fh), 1.15, cam_s[2] > fh))
        b = p.background_scale
        for *corners, shade, facing in faces:
            if not facing:
                continue
            pts = np.array([to_map.apply(q) for q in corners])
            cam = np.array([camera_T_map.apply(q) for q in pts])
            cam, _cut = _clip_polygon(cam, cam[:, 2], NEAR)
            if len(cam) < 3:
                continue
            ring = np.concatenate([q0 + np.linspace(0, 1, 8, endpoint=False)[:, None] * (q1 - q0)
                                   for q0, q1 in zip(cam, np.roll(cam, -1, axis=0))])
            norm = ring[:, :2] / ring[:, 2:]
            lo, hi = self.norm_bounds
            norm = np.clip(norm, lo, hi)                      # the lens model holds only in view
            px, _ = cv2.projectPoints(np.concatenate([norm, np.ones((len(norm), 1))], 1).reshape(-1, 1, 3),
                                      np.zeros(3), np.zeros(3), self.K, self.D)
            q = ((px.reshape(-1, 2) + 0.5) / b - 0.5) * 16.0
            light = float(self.illumination(pts.mean(axis=0)[None])[0])
            colour = (255.0 * min(1.0, p.face_reflectance * shade * light) ** (1.0 / p.gamma),) * 3
            q = np.round(q).astype(np.int32) - np.array([16 * origin[0], 16 * origin[1]], np.int32)
            cv2.fillPoly(small, [q], colour, cv2.LINE_AA, shift=4)

    def _face(self, img: np.ndarray, camera_T_map: Transform3D, face: FaceTexture,
              kernel: Optional[np.ndarray], window: Optional[Tuple[int, int, int, int]] = None,
              opaque: bool = False, opaque_box: Optional[Tuple[int, int, int, int]] = None) -> None:
        """Warp ``face`` into ``img`` (in place; BGR or grey, the pixels ``window``, default the
        whole frame) where it is seen. ``opaque``: ``_covers`` found it opaque over the window,
        so its alpha is not computed and it replaces what is there; ``opaque_box``: it is opaque there
        (``_opaque_box``), so its alpha is computed only around the box."""
        st = face.station
        camera_T_station = camera_T_map.compose(map_T_station3d(st))
        if camera_T_station.inverse().translation[0] <= 0.0:
            return                                            # behind the face: back of the box
        R, t = camera_T_station.rotation, camera_T_station.translation
        # Face polygon (y_s, z_s), clipped to the near plane (depth is affine in y_s, z_s).
        poly = np.array([[face.y_left, face.z_top], [face.y_right, face.z_top],
                         [face.y_right, face.z_bottom], [face.y_left, face.z_bottom]])
        depth = t[2] + poly[:, 0] * R[2, 1] + poly[:, 1] * R[2, 2]
        poly, cut = _clip_polygon(poly, depth, NEAR)
        if len(poly) < 3:
            return
        cam = t[None, :] + poly[:, :1] * R[:, 1] + poly[:, 1:] * R[:, 2]
        pin = (cam[:, :2] / cam[:, 2:]) * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]
        bx0, by0, bx1, by1 = self.pinhole_bounds
        w, h = self.camera.width, self.camera.height
        pad = (kernel.shape[0] // 2 if kernel is not None else 0) + 2
        # Output region (distorted image): bbox of the face polygon inside the pinhole image.
        if self.pinhole_map is None:
            ox0, oy0 = pin.min(axis=0) - pad
            ox1, oy1 = pin.max(axis=0) + pad
        else:
            box = np.array([[bx0, by0], [bx1, by0], [bx1, by1], [bx0, by1]], np.float32)
            _area, inter = cv2.intersectConvexConvex(pin.astype(np.float32), box)
            if inter is None or len(inter) < 3:
                return
            inter = inter.reshape(-1, 2).astype(np.float64)
            ring = np.concatenate([a + np.linspace(0, 1, 9, endpoint=False)[:, None] * (b_ - a)
                                   for a, b_ in zip(inter, np.roll(inter, -1, axis=0))])
            norm = (ring - [self.K[0, 2], self.K[1, 2]]) / [self.K[0, 0], self.K[1, 1]]
            pts = np.concatenate([norm, np.ones((len(norm), 1))], axis=1).reshape(-1, 1, 3)
            dist, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), self.K, self.D)
            dist = dist.reshape(-1, 2)
            ox0, oy0 = dist.min(axis=0) - pad
            ox1, oy1 = dist.max(axis=0) + pad
        ox0, oy0 = max(0, int(math.floor(ox0))), max(0, int(math.floor(oy0)))
        ox1, oy1 = min(w, int(math.ceil(ox1)) + 1), min(h, int(math.ceil(oy1)) + 1)
        # Of those, the window's pixels and the blur's reach around them (so that the blur sees
        # inside the window what it sees in the whole frame).
        wx0, wy0, wx1, wy1 = window or (0, 0, w, h)
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        if min(ox1, wx1) <= max(ox0, wx0) or min(oy1, wy1) <= max(oy0, wy0):
            return                                            # not in the window
        ox0, oy0 = max(ox0, wx0 - reach), max(oy0, wy0 - reach)
        ox1, oy1 = min(ox1, wx1 + reach), min(oy1, wy1 + reach)
        level, ss = self._texture_level(face, R, t, cam)
        # image (pinhole px) <- face (y_s, z_s): K [r_y r_z t]; then into the supersampled patch.
        img_from_tex = self.K @ np.column_stack([R[:, 1], R[:, 2], t]) @ np.linalg.inv(face.tex_from_face(level))
        value_tex, alpha_tex = face.planes(level)

        def plane(tex: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> Optional[np.ndarray]:
            """``tex`` warped to the output pixels (x0, y0, x1, y1) (clipped to the face's
            region above), through the lens and blurred; right where the region's own edges
            (the blur sees zeros beyond them) are at least ``reach`` away. None: none there."""
            x0, y0, x1, y1 = max(x0, ox0), max(y0, oy0), min(x1, ox1), min(y1, oy1)
            if x1 <= x0 or y1 <= y0:
                return None
            # Pinhole patch covering those output pixels.
            if self.pinhole_map is None:
                px0, py0, px1, py1 = x0, y0, x1, y1
            else:
                # The lens map is smooth and monotonic: its extremes over a box lie on the border.
                sub = self.pinhole_map[y0:y1, x0:x1]
                border = np.concatenate([sub[0], sub[-1], sub[:, 0], sub[:, -1]])
                lo = np.maximum(border.min(axis=0), pin.min(axis=0) - pad)
                hi = np.minimum(border.max(axis=0), pin.max(axis=0) + pad)
                if np.any(hi < lo):
                    return np.zeros((y1 - y0, x1 - x0), np.uint8)
                px0, py0 = int(math.floor(lo[0])) - 1, int(math.floor(lo[1])) - 1
                px1, py1 = int(math.ceil(hi[0])) + 2, int(math.ceil(hi[1])) + 2
            pw, ph = px1 - px0, py1 - py0
            patch_from_img = np.array([[ss, 0.0, ss * (0.5 - px0) - 0.5], [0.0, ss, ss * (0.5 - py0) - 0.5], [0, 0, 1.0]])
            # One plane at a time: OpenCV's warps and remaps of 2-channel images have no vector
            # code and take 4-5x as long as two 1-channel ones (same results).
            patch = cv2.warpPerspective(tex, patch_from_img @ img_from_tex, (pw * ss, ph * ss), flags=cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            if cut:
                # Rays that meet the face plane behind the camera warp to spurious texels: keep
                # only the projected (clipped) polygon.
                mask = np.zeros((ph * ss, pw * ss), np.uint8)
                q = (pin - [px0, py0] + 0.5) * ss - 0.5
                cv2.fillConvexPoly(mask, np.round(q * 16).astype(np.int32), 1, cv2.LINE_8, shift=4)
                patch *= mask
            if ss > 1:
                patch = cv2.resize(patch, (pw, ph), interpolation=cv2.INTER_AREA)
            if self.pinhole_map is not None:
                # Fixed-point map (integer part + interpolation table index): shifting it by the
                # patch's integer origin is one int16 subtraction.
                m1 = cv2.subtract(self.pinhole_map_fixed[0][y0:y1, x0:x1], (float(px0), float(py0), 0.0, 0.0))
                patch = cv2.remap(patch, m1, self.pinhole_map_fixed[1][y0:y1, x0:x1], cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            else:
                patch = patch[:y1 - y0, :x1 - x0]
            if kernel is not None:
                # Beyond the patch the face is transparent (zero), except beyond the image
                # border, where it goes on: the border pixels repeated (no dark fringe there).
                edges = (reach if y0 == 0 else 0, reach if y1 == h else 0, reach if x0 == 0 else 0, reach if x1 == w else 0)
                if any(edges):
                    patch = cv2.copyMakeBorder(patch, *edges, cv2.BORDER_REPLICATE)
                patch = blur(patch, kernel, cv2.BORDER_CONSTANT)[edges[0]:edges[0] + y1 - y0, edges[2]:edges[2] + x1 - x0]
            return patch

        # Composite where the face's region and the window meet.
        cx0, cy0, cx1, cy1 = max(ox0, wx0), max(oy0, wy0), min(ox1, wx1), min(oy1, wy1)
        value = plane(value_tex, ox0, oy0, ox1, oy1)[cy0 - oy0:cy1 - oy0, cx0 - ox0:cx1 - ox0]
        roi = img[cy0 - wy0:cy1 - wy0, cx0 - wx0:cx1 - wx0]
        if opaque:
            roi[:] = value if roi.ndim == 2 else cv2.merge([value] * 3)   # alpha 255 all over
            return
        if opaque_box is None:
            alpha = plane(alpha_tex, ox0, oy0, ox1, oy1)[cy0 - oy0:cy1 - oy0, cx0 - ox0:cx1 - ox0]
        else:
            # Opaque in the box (``_opaque_box``): alpha only around it, band by band.
            alpha = np.full(value.shape, 255, np.uint8)
            bx0, by0, bx1, by1 = opaque_box
            for x0, y0, x1, y1 in ((cx0, cy0, cx1, by0), (cx0, by1, cx1, cy1), (cx0, by0, bx0, by1), (bx1, by0, cx1, by1)):
                x0, y0, x1, y1 = max(x0, cx0), max(y0, cy0), min(x1, cx1), min(y1, cy1)
                if x1 > x0 and y1 > y0:
                    part = plane(alpha_tex, x0 - reach, y0 - reach, x1 + reach, y1 + reach)
                    gx0, gy0 = max(x0 - reach, ox0), max(y0 - reach, oy0)
                    alpha[y0 - cy0:y1 - cy0, x0 - cx0:x1 - cx0] = part[y0 - gy0:y1 - gy0, x0 - gx0:x1 - gx0]
        inv = cv2.bitwise_not(alpha)                          # 255 - alpha
        if roi.ndim == 3:
            inv, value = cv2.merge([inv] * 3), cv2.merge([value] * 3)
        roi[:] = cv2.add(cv2.multiply(roi, inv, scale=1.0 / 255.0), value)

    def _texture_level(self, face: FaceTexture, R: np.ndarray, t: np.ndarray, cam: np.ndarray) -> Tuple[int, int]:
        """(texture level, supersampling) for the face seen at camera_T_station = (R, t);
        ``cam``: its (clipped) polygon in the camera frame."""
        p, st = self.params, face.station
        # Texture level: texels per metre >= screen pixels per metre at the markers.
        density = 0.0
        for m in st.markers:
            hs = st.marker_size / 2.0
            mc = np.array([[m.y - hs, m.z + hs], [m.y + hs, m.z + hs], [m.y + hs, m.z - hs], [m.y - hs, m.z - hs]])
            mcam = t[None, :] + mc[:, :1] * R[:, 1] + mc[:, 1:] * R[:, 2]
            if np.any(mcam[:, 2] <= NEAR):
                continue
            mp = (mcam[:, :2] / mcam[:, 2:]) * [self.K[0, 0], self.K[1, 1]]
            density = max(density, float(np.mean(np.linalg.norm(mp - np.roll(mp, 1, axis=0), axis=1))) / st.marker_size)
        # Large markers alias little (the texture is prefiltered): supersample small ones only.
        ss = p.supersample if density * st.marker_size < p.supersample_below else 1
        if density == 0.0:
            density = self.K[0, 0] / max(NEAR, float(np.min(cam[:, 2])))
        return face.level_for(density * ss), ss

    def _opaque_quad(self, camera_T_map: Transform3D, face: FaceTexture) -> Optional[np.ndarray]:
        """The corners (4, 2; pinhole px, clockwise in the image) of ``face``'s opaque rectangle
        (FaceTexture.opaque_rect at the level it is drawn with), None when the face is turned
        away or cut by the near plane (then it is masked, see _face)."""
        camera_T_station = camera_T_map.compose(map_T_station3d(face.station))
        if camera_T_station.inverse().translation[0] <= 0.0:
            return None
        R, t = camera_T_station.rotation, camera_T_station.translation
        poly = np.array([[face.y_left, face.z_top], [face.y_right, face.z_top],
                         [face.y_right, face.z_bottom], [face.y_left, face.z_bottom]])
        cam = t[None, :] + poly[:, :1] * R[:, 1] + poly[:, 1:] * R[:, 2]
        if np.any(cam[:, 2] < NEAR):
            return None
        rect = face.opaque_rect(self._texture_level(face, R, t, cam)[0])
        if rect is None:
            return None
        y0, y1, z0, z1 = rect
        quad = t[None, :] + np.array([[y0, z1], [y1, z1], [y1, z0], [y0, z0]]) @ np.column_stack([R[:, 1], R[:, 2]]).T
        return (quad[:, :2] / quad[:, 2:]) * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]

    def _opaque_box(self, camera_T_map: Transform3D, face: FaceTexture, window: Tuple[int, int, int, int],
                    reach: int) -> Optional[Tuple[int, int, int, int]]:
        """A large box (x0, y0, x1, y1 px) inside ``window`` where ``face`` is opaque (``_covers``
        holds for it), or None: the largest axis-aligned box between the rows of the face's
        opaque quad seen through the lens (searched over 24 rows), shrunk by the blur's reach."""
        quad = self._opaque_quad(camera_T_map, face)
        if quad is None:
            return None
        bx0, by0, bx1, by1 = self.pinhole_bounds
        frame = np.array([[bx0, by0], [bx1, by0], [bx1, by1], [bx0, by1]], np.float32)
        _area, inter = cv2.intersectConvexConvex(quad.astype(np.float32), frame)
        if inter is None or len(inter) < 3:
            return None
        inter = inter.reshape(-1, 2).astype(np.float64)
        ring = np.concatenate([a + np.linspace(0, 1, 16, endpoint=False)[:, None] * (b - a)
                               for a, b in zip(inter, np.roll(inter, -1, axis=0))])
        if self.pinhole_map is not None:                  # through the lens
            norm = (ring - [self.K[0, 2], self.K[1, 2]]) / [self.K[0, 0], self.K[1, 1]]
            px, _ = cv2.projectPoints(np.concatenate([norm, np.ones((len(norm), 1))], 1).reshape(-1, 1, 3),
                                      np.zeros(3), np.zeros(3), self.K, self.D)
            ring = px.reshape(-1, 2)
        # Where each of 24 rows crosses the ring: its leftmost and rightmost crossing.
        a, b = ring, np.roll(ring, -1, axis=0)
        top, bottom = max(ring[:, 1].min(), window[1]), min(ring[:, 1].max(), window[3] - 1)
        if not bottom - top > 8:
            return None
        rows = np.linspace(top, bottom, 24)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (rows[None, :] - a[:, 1:2]) / (b[:, 1:2] - a[:, 1:2])
        crosses = (u >= 0) & (u <= 1)
        x = a[:, :1] + u * (b[:, :1] - a[:, :1])
        left = np.where(crosses, x, 1e9).min(axis=0)          # 1e9 > -1e9: a row it misses
        right = np.where(crosses, x, -1e9).max(axis=0)
        best, found = 0.0, None
        for i in range(len(rows) - 1):
            lo, hi = np.maximum.accumulate(left[i:]), np.minimum.accumulate(right[i:])
            area = (np.minimum(hi, window[2]) - np.maximum(lo, window[0])) * (rows[i:] - rows[i])
            j = int(np.argmax(area))
            if area[j] > best:
                best, found = float(area[j]), (lo[j], rows[i], hi[j], rows[i + j])
        if found is None:
            return None
        m = reach + 3
        box = (max(window[0], int(math.ceil(found[0])) + m), max(window[1], int(math.ceil(found[1])) + m),
               min(window[2], int(math.floor(found[2])) - m), min(window[3], int(math.floor(found[3])) - m))
        # Worth it only for a tenth of the window; and only where _covers confirms it.
        for _ in range(3):
            width, height = box[2] - box[0], box[3] - box[1]
            if not (width > 0 and height > 0 and
                    width * height >= 0.1 * (window[2] - window[0]) * (window[3] - window[1])):
                return None
            if self._covers(camera_T_map, face, box, reach):
                return box
            box = (box[0] + 4, box[1] + 4, box[2] - 4, box[3] - 4)
        return None

    def _covers(self, camera_T_map: Transform3D, face: FaceTexture, window: Tuple[int, int, int, int],
                reach: int) -> bool:
        """Whether ``face`` is opaque (alpha 255 after warp, lens and blur) over all of ``window``:
        then nothing behind it shows there, and the frame there is the face alone. Conservative:
        the window grown by the blur's ``reach`` (px), through the lens, must lie 2.5 pinhole px
        inside the texture's opaque rectangle (FaceTexture.opaque_rect) seen by the camera."""
        quad = self._opaque_quad(camera_T_map, face)
        if quad is None:
            return False
        w, h = self.camera.width, self.camera.height
        x0, y0_, x1, y1_ = max(0, window[0] - reach), max(0, window[1] - reach), \
            min(w, window[2] + reach), min(h, window[3] + reach)
        if x1 <= x0 or y1_ <= y0_:
            return False
        if self.pinhole_map is None:
            border = np.array([[x0, y0_], [x1 - 1, y0_], [x1 - 1, y1_ - 1], [x0, y1_ - 1]], np.float64)
        else:
            sub = self.pinhole_map[y0_:y1_, x0:x1]
            border = np.concatenate([sub[0], sub[-1], sub[:, 0], sub[:, -1]]).astype(np.float64)
        # Inside the convex quad (clockwise in the image: y down) by the margin, on every edge.
        for a, b in zip(quad, np.roll(quad, -1, axis=0)):
            edge = b - a
            length = math.hypot(edge[0], edge[1])
            if length == 0.0:
                return False
            inward = np.array([-edge[1], edge[0]]) / length
            if float(np.min((border - a) @ inward)) < 2.5:
                return False
        return True

    def skip_frame(self) -> None:
        """Draw a frame's random numbers without rendering it (a frame nobody looks at), so that
        the frames after it are those they would have been."""
        if self.noisy:
            self._noise_offset()

    def _noise_offset(self) -> Tuple[int, int]:
        """This frame's place in the noise pool (row, column): two random numbers per frame."""
        h, w = self.camera.height, self.camera.width
        oy = int(self.rng.integers(0, self.noise_pool.shape[0] - h + 1))
        ox = int(self.rng.integers(0, self.noise_pool.shape[1] - 3 * w + 1))
        return oy, ox

    def _camera_effects(self, img: np.ndarray, gray: bool = False,
                        window: Optional[Tuple[int, int, int, int]] = None) -> np.ndarray:
        """Vignetting, exposure and noise of the pixels ``window`` (default the whole frame)."""
        wx0, wy0, wx1, wy1 = window or (0, 0, self.camera.width, self.camera.height)
        gain = self.gain_map_gray if gray else self.gain_map
        if gain is not None:
            img = cv2.multiply(img, gain[wy0:wy1, wx0:wx1], dtype=cv2.CV_8U)
        if self.noisy:
            oy, ox = self._noise_offset()
            c = 1 if gray else 3                              # pool columns per pixel
            noise = self.noise_pool[oy + wy0:oy + wy1, ox + c * wx0:ox + c * wx1]
            flat = img.reshape(wy1 - wy0, c * (wx1 - wx0))
            sigma = cv2.LUT(flat, self.sigma_lut_gray if gray else self.sigma_lut)
            img = cv2.add(flat, cv2.multiply(noise, sigma), dtype=cv2.CV_8U).reshape(img.shape)
        return img


# --------------------------------------------------------------------------------------------
# The node's own parameters (nodes/camera_renderer), here so a unit test can check the YAML
# --------------------------------------------------------------------------------------------

@dataclass
class CameraRendererNodeParams:
    rate: float = 14.0                    # Hz (sim time), frame rate (thesis: 14 Hz webcam)
    encoding: str = "bgr8"                # bgr8 (a webcam) or mono8
    map_frame: str = "map"                # ground truth: map -> base_link is the true pose here
    base_frame: str = "base_link"
    camera_frame: str = "camera_optical_frame"
    camera_info_file: str = ""            # "" = this package's config/camera_info.yaml
    # The real camera sits a little off its calibrated mount (as fake_marker's camera/mount_*).
    mount_yaw_error_deg: float = 0.5      # deg, sigma of the camera's yaw off the nominal mount
    mount_lateral_error: float = 0.002    # m, sigma of its sideways offset
    mount_seed: int = 0                   # 1, seed of the mount error drawn once at start


CAMERA_RENDERER_NODE_CHECKS = {
    "mount_yaw_error_deg": non_negative,
    "mount_lateral_error": non_negative,
    "rate": in_range(0, 100, low_open=True),
    "encoding": one_of(("bgr8", "mono8"), "must be bgr8 or mono8"),
}
