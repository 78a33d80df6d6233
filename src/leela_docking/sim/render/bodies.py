"""The bodies in the frame (``occlusion.Prism``: the stations' boxes, other robots, a person):
their surfaces turned to the camera as flat lit grey polygons, and painted over the faces they
stand in front of (the renderer's painter's algorithm, full resolution, motion-blurred and
alpha-composited like a face).

Frames: ``map_T_camera`` / ``camera_T_map`` REP-103 optical frame; the map (z up); pixels follow
OpenCV. Metres.
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

import cv2
import numpy as np

from ...camera.model import CameraModel
from ...core.geometry import Transform3D
from ..occlusion import Prism, convex_polygon
from .effects import blur
from .params import RenderParams
from .scene import NEAR, clip_polygon, illumination

TOP_SHADE = 1.15
BOTTOM_SHADE = 0.5


def surfaces(prism: Prism, viewer: np.ndarray, all_of_them: bool = False) -> List[Tuple[np.ndarray, float]]:
    """(corners (k, 3) in the map, shade) of the prism's surfaces turned to ``viewer`` (map, 3),
    or of every surface with ``all_of_them``: its sides (polygon edge i: shade ``side_shade(i)``),
    its top and, above the floor, its bottom."""
    poly = convex_polygon(prism.polygon)
    z0, z1 = prism.z_min, prism.z_max
    out = []
    nxt = np.roll(poly, -1, axis=0)
    for i, (a, b) in enumerate(zip(poly, nxt)):
        # Outward normal (counter-clockwise polygon): the side is seen from outside its plane.
        if all_of_them or (b[0] - a[0]) * (viewer[1] - a[1]) - (b[1] - a[1]) * (viewer[0] - a[0]) < 0.0:
            out.append((np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1], [a[0], a[1], z1]]),
                        prism.side_shade(i)))
    if all_of_them or viewer[2] > z1:
        out.append((np.column_stack([poly, np.full(len(poly), z1)]), TOP_SHADE))
    if z0 > 0.0 and (all_of_them or viewer[2] < z0):
        out.append((np.column_stack([poly, np.full(len(poly), z0)]), BOTTOM_SHADE))
    return out


def _ring(polygon: np.ndarray, points: int) -> np.ndarray:
    """A closed polygon's (k, d) boundary as ``points`` evenly spaced points per edge, in order."""
    f = np.arange(points) / points
    step = np.roll(polygon, -1, axis=0) - polygon
    return (polygon[:, None, :] + f[None, :, None] * step[:, None, :]).reshape(-1, polygon.shape[1])


def prisms_key(prisms) -> bytes:
    """Bytes that change when any of ``prisms`` (or their order) does: for caches."""
    return b"".join(np.asarray(p.polygon, np.float64).tobytes()
                    + np.array([p.z_min, p.z_max, p.reflectance], np.float64).tobytes()
                    + repr(p.shades).encode() for p in prisms)


def grey_level(params: RenderParams, prism: Prism, shade: float, corners: np.ndarray) -> float:
    """The display-encoded grey (0..255) of a surface: reflectance x shade x the light at its
    centre."""
    light = float(illumination(params, corners.mean(axis=0)[None])[0])
    return 255.0 * min(1.0, prism.reflectance * shade * light) ** (1.0 / params.gamma)


class BodyPainter:
    """Draws prisms into frames of ``camera`` (see the module docstring). ``norm_bounds``: the
    normalised coordinates (lo, hi) beyond which the lens model is not used (clamped there)."""

    RING = 16     # points per polygon edge, bent by the lens

    def __init__(self, camera: CameraModel, params: RenderParams, norm_bounds):
        self.camera, self.params = camera, params
        self.norm_bounds = norm_bounds

    def _pixels(self, cam: np.ndarray, points: int = RING) -> np.ndarray:
        """Pixel coordinates of a polygon (k, 3, camera frame, in front of the near plane) with
        ``points`` along each edge, through the lens."""
        ring = _ring(cam, points)
        lo, hi = self.norm_bounds
        norm = np.clip(ring[:, :2] / ring[:, 2:], lo, hi)
        return self.camera.distort(norm)

    def _clipped(self, camera_T_map: Transform3D, corners: np.ndarray) -> np.ndarray:
        cam = corners @ camera_T_map.rotation.T + camera_T_map.translation
        return clip_polygon(cam, cam[:, 2], NEAR)[0]

    def outline(self, camera_T_map: Transform3D, prism: Prism) -> Optional[np.ndarray]:
        """The prism's outline in the image (px, a closed polygon through the lens), None when
        it lies behind the camera."""
        poly = np.asarray(prism.polygon, dtype=float)
        corners = np.vstack([np.column_stack([poly, np.full(len(poly), z)]) for z in (prism.z_min, prism.z_max)])
        if np.all(corners @ camera_T_map.rotation[2] + camera_T_map.translation[2] < NEAR):
            return None                               # behind the camera
        parts = [self._clipped(camera_T_map, c) for c, _ in surfaces(prism, np.zeros(3), all_of_them=True)]
        cam = np.concatenate([p for p in parts if len(p)] or [np.zeros((0, 3))])
        if len(cam) < 3:
            return None
        lo, hi = self.norm_bounds
        norm = np.clip(cam[:, :2] / cam[:, 2:], lo, hi).astype(np.float32)
        hull = cv2.convexHull(norm).reshape(-1, 2).astype(np.float64)
        if len(hull) < 3:
            return None
        return self.camera.distort(_ring(hull, self.RING))

    def image_box(self, camera_T_map: Transform3D, prism: Prism,
                  reach: int = 0) -> Optional[Tuple[int, int, int, int]]:
        """The box (x0, y0, x1, y1) px of the whole image the prism covers, grown by ``reach``
        px (the blur) and 2; None when it is not in the image."""
        outline = self.outline(camera_T_map, prism)
        if outline is None:
            return None
        pad = reach + 2
        x0, y0 = (int(math.floor(v)) - pad for v in outline.min(axis=0))
        x1, y1 = (int(math.ceil(v)) + pad + 1 for v in outline.max(axis=0))
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(self.camera.width, x1), min(self.camera.height, y1)
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def draw_flat(self, img: np.ndarray, map_T_camera: Transform3D, prism: Prism, scale: int = 1,
                  origin: Tuple[int, int] = (0, 0)) -> None:
        """The prism's surfaces turned to the camera, flat grey, anti-aliased, straight into
        ``img`` (BGR or grey) at 1/``scale`` resolution, ``img`` being the crop at ``origin``
        (px of that resolution): the background's way."""
        camera_T_map = map_T_camera.inverse()
        for corners, shade in surfaces(prism, np.asarray(map_T_camera.translation)):
            cam = self._clipped(camera_T_map, corners)
            if len(cam) < 3:
                continue
            q = ((self._pixels(cam, 8) + 0.5) / scale - 0.5) * 16.0
            q = np.round(q).astype(np.int32) - np.array([16 * origin[0], 16 * origin[1]], np.int32)
            grey = grey_level(self.params, prism, shade, corners)
            cv2.fillPoly(img, [q], (grey,) * 3, cv2.LINE_AA, shift=4)

    def draw_over(self, img: np.ndarray, map_T_camera: Transform3D, prism: Prism,
                  kernel: Optional[np.ndarray], window: Tuple[int, int, int, int]) -> None:
        """Paint the prism over ``img`` (the pixels ``window`` of the frame, BGR or grey, in
        place) at full resolution: its outline's coverage (anti-aliased) as alpha, its surfaces
        as value, both blurred by ``kernel``, then composited. Pixels beyond the image are drawn
        too, so that the blur at the image's border sees the body going on."""
        camera_T_map = map_T_camera.inverse()
        outline = self.outline(camera_T_map, prism)
        if outline is None:
            return
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        wx0, wy0, wx1, wy1 = window
        x0 = max(int(math.floor(outline[:, 0].min())) - reach - 2, wx0 - reach)
        y0 = max(int(math.floor(outline[:, 1].min())) - reach - 2, wy0 - reach)
        x1 = min(int(math.ceil(outline[:, 0].max())) + reach + 3, wx1 + reach)
        y1 = min(int(math.ceil(outline[:, 1].max())) + reach + 3, wy1 + reach)
        if x1 <= x0 or y1 <= y0 or min(x1, wx1) <= max(x0, wx0) or min(y1, wy1) <= max(y0, wy0):
            return
        shift = np.array([16 * x0, 16 * y0], np.int32)

        def fixed(px: np.ndarray) -> np.ndarray:
            return np.round(px * 16.0).astype(np.int32) - shift

        alpha = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillPoly(alpha, [fixed(outline)], 255, cv2.LINE_AA, shift=4)
        drawn = [(self._clipped(camera_T_map, c), c, shade)
                 for c, shade in surfaces(prism, np.asarray(map_T_camera.translation))]
        drawn = [d for d in drawn if len(d[0]) >= 3]
        if not drawn:
            return
        greys = [grey_level(self.params, prism, shade, corners) for _, corners, shade in drawn]
        value = np.full(alpha.shape, int(round(greys[0])), np.uint8)   # the outline's edge pixels
        for (cam, _, _), grey in zip(drawn, greys):
            cv2.fillPoly(value, [fixed(self._pixels(cam))], grey, cv2.LINE_AA, shift=4)
        value = cv2.multiply(value, alpha, scale=1.0 / 255.0)          # premultiplied
        if kernel is not None:
            alpha = blur(alpha, kernel, cv2.BORDER_CONSTANT)
            value = blur(value, kernel, cv2.BORDER_CONSTANT)
        cx0, cy0, cx1, cy1 = max(x0, wx0), max(y0, wy0), min(x1, wx1), min(y1, wy1)
        a = alpha[cy0 - y0:cy1 - y0, cx0 - x0:cx1 - x0]
        v = value[cy0 - y0:cy1 - y0, cx0 - x0:cx1 - x0]
        roi = img[cy0 - wy0:cy1 - wy0, cx0 - wx0:cx1 - wx0]
        inv = cv2.bitwise_not(a)
        if roi.ndim == 3:
            inv, v = cv2.merge([inv] * 3), cv2.merge([v] * 3)
        roi[:] = cv2.add(cv2.multiply(roi, inv, scale=1.0 / 255.0), v)
