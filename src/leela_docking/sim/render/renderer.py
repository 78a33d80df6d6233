"""The simulator's camera: renders what the robot's webcam sees, so that the real marker
detector runs in the loop (SPEC 6). ``CameraRenderer`` puts the scene together; see the package
docstring for how a frame is made.

Frames: ``map_T_camera`` is the REP-103 optical frame (z forward, x right, y down) in the map.
Pixels follow OpenCV: the centre of pixel (0, 0) is at (0, 0), so a marker corner lands where
``cv2.projectPoints`` puts it (with the camera's distortion).
"""
from __future__ import annotations

import time
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from ...camera.model import CameraModel
from ...core.geometry import Transform3D
from ...core.station import Station
from ..fake_marker import map_T_marker
from ..occlusion import Prism, paint_order, station_prism
from .background import Background
from .effects import CameraEffects, motion_kernel
from .faces import FaceWarp
from .params import RenderParams, check_params
from .scene import NEAR, illumination, marker_corners_3d
from .textures import FaceTexture


def check_camera(camera: CameraModel) -> None:
    """Raise ValueError unless ``camera`` can be rendered: an image size, plumb_bob distortion
    (0, 4 or 5 coefficients)."""
    if not (camera.width > 0 and camera.height > 0):
        raise ValueError(f"image size must be > 0, got {camera.width} x {camera.height}")
    if camera.distortion_model != "plumb_bob" or len(camera.D) not in (0, 4, 5):
        raise ValueError(f"only plumb_bob distortion (4 or 5 coefficients) is rendered, got "
                         f"{camera.distortion_model} with {len(camera.D)}")


def _overlap(a: Tuple[int, int, int, int], b: Tuple[int, int, int, int]) -> bool:
    """Whether two pixel boxes (x0, y0, x1, y1) share a pixel."""
    return min(a[2], b[2]) > max(a[0], b[0]) and min(a[3], b[3]) > max(a[1], b[1])


class CameraRenderer:
    """Renders uint8 frames of ``stations`` seen by ``camera`` (see the package docstring).

    ``rng`` draws each frame's noise (seeded ``params.seed + 1``; a caller may replace it);
    ``timing`` holds the last frame's wall time per phase (s), ``last_window`` its rendered
    pixels. ``skip_hidden`` False renders what a face hides too (the same frame; for tests)."""

    def __init__(self, camera: CameraModel, stations: Iterable[Station],
                 params: Optional[RenderParams] = None):
        self.params = p = params if params is not None else RenderParams()
        check_params(p)
        check_camera(camera)
        if isinstance(stations, Station):
            stations = (stations,)
        self.camera = camera
        self.stations: Tuple[Station, ...] = tuple(stations)
        self.timing: Dict[str, float] = {}
        self.rng = np.random.default_rng(p.seed + 1)
        self.faces = [FaceTexture(s, p, lambda points: illumination(p, points)) for s in self.stations]
        self.background = Background(camera, self.stations, p, np.random.default_rng(p.seed))
        self.warp = FaceWarp(camera, p)
        self.effects = CameraEffects(camera, p)
        self.bodies = self.background.painter
        w, h = camera.width, camera.height
        self.last_window: Tuple[int, int, int, int] = (0, 0, w, h)   # px, the last frame's rendered pixels
        self.skip_hidden = True

    # --- geometry ----------------------------------------------------------------------------
    def project(self, map_T_camera: Transform3D, points: np.ndarray) -> np.ndarray:
        """(N, 2) pixel coordinates of map points (N, 3), as cv2.projectPoints puts them."""
        return self.camera.project(map_T_camera.inverse(), points)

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

    # --- rendering -----------------------------------------------------------------------------
    def render(self, map_T_camera: Transform3D, previous_map_T_camera: Optional[Transform3D] = None,
               gray: bool = False, region: Optional[Tuple[int, int, int, int]] = None,
               bodies: Sequence[Prism] = ()) -> np.ndarray:
        """One uint8 frame seen from ``map_T_camera`` (optical frame in the map);
        ``previous_map_T_camera``, the pose ``exposure_time`` earlier, blurs it.

        BGR (height x width x 3), or with ``gray`` the grey image (height x width) a detector
        makes of it with cv2.COLOR_BGR2GRAY, rendered directly at about a third of the cost:
        the same scene, the same up to rounding (and saturation of single channels), with the
        noise that survives the conversion (independent per channel, so GRAY_NOISE_FACTOR of
        it). ``region`` (x0, y0, x1, y1) px: only those pixels are rendered, the rest of the
        frame is 0; they are the whole frame's pixels (bit for bit; see test_sim_render), and
        the frame draws the same random numbers, so later frames do not depend on it.
        ``bodies``: prisms besides the stations' boxes (other robots, a person; map) that the
        frame shows and that hide what is behind them (painted far to near)."""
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
            self.effects.skip(self.rng)
            self.timing = {"background": 0.0, "faces": 0.0, "camera": 0.0, "total": time.perf_counter() - t0}
            return np.zeros((h, w) if gray else (h, w, 3), np.uint8)
        camera_T_map = map_T_camera.inverse()
        # Painter's algorithm: the stations (box, then face) and the other bodies far to near.
        n = len(self.stations)
        prisms = [station_prism(s) for s in self.stations] + list(bodies)
        distances = [float(np.linalg.norm(camera_T_map.apply((s.pose.x, s.pose.y, 0.0)))) for s in self.stations]
        distances += [float(np.linalg.norm(camera_T_map.apply((*b.polygon.mean(axis=0), 0.0)))) for b in bodies]
        items = paint_order(map_T_camera.translation[:2], [q.polygon for q in prisms], distances)
        order = [i for i in items if i < n]
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        # A body (a station's box, a robot, an obstacle) after a face it overlaps in the image is
        # painted over it at full resolution (elsewhere the background's drawing of it shows).
        # Decided on the whole image, so that a region's pixels are the whole frame's.
        plan = []                        # (item, painted over the faces before it)
        face_boxes: List[Tuple[int, int, int, int]] = []
        for k, i in enumerate(items):
            over = False
            if face_boxes:
                b = self.bodies.image_box(camera_T_map, prisms[i], reach)
                over = b is not None and any(_overlap(b, f) for f in face_boxes)
            if i < n and k < len(items) - 1:          # (the last one's face has nothing after it)
                f = self.warp.image_box(camera_T_map, self.faces[i], kernel)
                if f is not None:
                    face_boxes.append(f)
            plan.append((i, over))
        # Close to a station its face fills the frame (or the window): what lies behind it, the
        # background and farther faces and bodies, is not rendered at all.
        hidden = next((k for k in range(len(order) - 1, -1, -1)
                       if self.skip_hidden and self.warp.covers(camera_T_map, self.faces[order[k]], window, reach)), None)
        shape = (window[3] - window[1], window[2] - window[0])
        box = None
        if hidden is None and self.skip_hidden:
            # (face index, box) of the nearest face opaque over a large box of the window.
            box = next(((i, b) for i, b in ((i, self.warp.opaque_box(camera_T_map, self.faces[i], window, reach))
                                            for i in reversed(order)) if b is not None), None)
        background = [prisms[i] for i in items]
        if hidden is None and box is None:
            img = self.background.image(map_T_camera, motion, gray, window, background)
        else:
            img = np.zeros(shape if gray else shape + (3,), np.uint8)
        if box is not None:
            # The background around the box where a face hides it (a face nearer than any other
            # drawn over it later): the window less the box, in four bands.
            (wx0, wy0, wx1, wy1), (bx0, by0, bx1, by1) = window, box[1]
            for band in ((wx0, wy0, wx1, by0), (wx0, by1, wx1, wy1), (wx0, by0, bx0, by1), (bx1, by0, wx1, by1)):
                if band[2] > band[0] and band[3] > band[1]:
                    img[band[1] - wy0:band[3] - wy0, band[0] - wx0:band[2] - wx0] = \
                        self.background.image(map_T_camera, motion, gray, band, background)
        t1 = time.perf_counter()
        start = items.index(order[hidden]) if hidden is not None else 0
        for k, (i, over) in enumerate(plan):
            if k < start:
                continue
            if over and not (hidden is not None and k == start):   # (the hidden face covers its own box)
                self.bodies.draw_over(img, map_T_camera, prisms[i], kernel, window)
            if i < n:
                self.warp.draw(img, camera_T_map, self.faces[i], kernel, window,
                               opaque=hidden is not None and i == order[hidden],
                               opaque_box=box[1] if box is not None and box[0] == i else None)
        t2 = time.perf_counter()
        img = self.effects.apply(img, self.rng, gray, window)
        if window != (0, 0, w, h):
            full = np.zeros((h, w) if gray else (h, w, 3), np.uint8)
            full[window[1]:window[3], window[0]:window[2]] = img
            img = full
        t3 = time.perf_counter()
        self.timing = {"background": t1 - t0, "faces": t2 - t1, "camera": t3 - t2, "total": t3 - t0}
        return img

    def skip_frame(self) -> None:
        """Draw a frame's random numbers without rendering it (a frame nobody looks at), so that
        the frames after it are those they would have been."""
        self.effects.skip(self.rng)
