"""The scene behind the station faces: the floor, a wall behind each station that stands against
one (the plane ``wall_gap`` behind its face, with posters, sockets and a skirting board), ray
cast at 1/``background_scale`` resolution, and the bodies (the stations' boxes, other robots,
obstacles: ``bodies``) drawn over them far to near, motion-blurred there and scaled up.

Frames: ``map_T_camera`` is the REP-103 optical frame in the map; pixels follow OpenCV.
"""
from __future__ import annotations

import math
from typing import Dict, Iterable, Optional, Sequence, Tuple

import cv2
import numpy as np

from ...camera.model import CameraModel
from ...core.geometry import Transform3D
from ...core.station import Station
from ..occlusion import Prism, station_prism
from .bodies import BodyPainter, prisms_key
from .effects import blur, motion_kernel
from .params import RenderParams
from .scene import FAR, rays
from .textures import floor_texture, wall_texture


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


class Background:
    """The background of a frame, or of a window of it (see the module docstring); the last
    camera pose's images are cached."""

    FLOOR_DENSITY = 200.0   # texels/m
    WALL_DENSITY = 150.0    # texels/m
    WALL_HEIGHT = 3.0       # m
    WALL_LENGTH = 6.0       # m, the wall texture repeats along the wall
    FAR_COLOUR = (0.45, 0.47, 0.48)   # BGR reflectance of rays that hit nothing

    def __init__(self, camera: CameraModel, stations: Iterable[Station], params: RenderParams,
                 texture_rng: np.random.Generator):
        """``texture_rng``: the floor's and then the wall's textures are drawn from it."""
        p = self.params = params
        self.camera = camera
        self.stations: Tuple[Station, ...] = tuple(stations)
        # The walls, each a point on it and x its normal into the room: a plane behind each
        # station that stands against one. (Not the room's four: each wall seen costs a remap of
        # the background, 15 ms a frame and more.)
        self.wall_poses = [s.wall_pose() for s in self.stations if s.wall_gap is not None]
        # Images are made in display encoding, 255 * linear^(1/gamma): multiplicative light,
        # vignetting and gain stay multiplications there, and 8 bits band less in the dark.
        encode = np.clip((np.arange(256) / 255.0) ** (1.0 / p.gamma) * 255.0 + 0.5, 0, 255).astype(np.uint8)
        self.floor_tex = cv2.LUT(floor_texture(texture_rng, p.clutter // 2, self.FLOOR_DENSITY), encode)
        self.wall_tex = cv2.LUT(wall_texture(texture_rng, p.clutter - p.clutter // 2, self.WALL_DENSITY,
                                             self.WALL_LENGTH, self.WALL_HEIGHT), encode)
        # Grey rendering (``render(gray=True)``) is the grey image the detector makes of the BGR
        # frame: every step after the textures is linear per channel (up to rounding and the
        # saturation at 255), so the textures' grey is taken first.
        self.floor_tex_gray = cv2.cvtColor(self.floor_tex, cv2.COLOR_BGR2GRAY)
        self.wall_tex_gray = cv2.cvtColor(self.wall_tex, cv2.COLOR_BGR2GRAY)
        # Background rays: unit-depth directions (camera frame) of the low-resolution pixel
        # centres, through the lens (undistorted), so the background is distorted as well.
        b = p.background_scale
        self.size = (int(math.ceil(camera.width / b)), int(math.ceil(camera.height / b)))
        gx, gy = np.meshgrid((np.arange(self.size[0]) + 0.5) * b - 0.5,
                             (np.arange(self.size[1]) + 0.5) * b - 0.5)
        r = rays(camera, np.stack([gx, gy], -1).reshape(-1, 2))
        self.norm = np.ascontiguousarray(r[:, :2].reshape(self.size[1], self.size[0], 2))
        margin = 0.05 * (r[:, :2].max(axis=0) - r[:, :2].min(axis=0))
        self.norm_bounds = (r[:, :2].min(axis=0) - margin, r[:, :2].max(axis=0) + margin)
        self._cache: Tuple[bytes, Dict[bytes, np.ndarray]] = (b"", {})   # pose -> window -> image
        self.painter = BodyPainter(camera, params, self.norm_bounds)

    def image(self, map_T_camera: Transform3D, motion: Tuple[float, float], gray: bool = False,
              window: Optional[Tuple[int, int, int, int]] = None,
              prisms: Optional[Sequence[Prism]] = None) -> np.ndarray:
        """The background seen from ``map_T_camera`` of the pixels ``window`` (x0, y0, x1, y1;
        the whole frame when None), blurred by the image ``motion`` (px) over the exposure: an
        image of the window's size, BGR, or grey with ``gray``. ``prisms``: the bodies to draw,
        far to near (default: the stations' boxes in their order)."""
        window = window or (0, 0, self.camera.width, self.camera.height)
        if prisms is None:
            prisms = [station_prism(s) for s in self.stations]
        key = (np.asarray(map_T_camera.rotation).tobytes() + np.asarray(map_T_camera.translation).tobytes()
               + np.array(motion).tobytes() + prisms_key(prisms))
        part = np.array(window + (gray,)).tobytes()
        if self._cache[0] != key:
            self._cache = (key, {})
        if part in self._cache[1]:
            return self._cache[1][part].copy()
        p = self.params
        bw, bh = self.size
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
        bg_norm = np.ascontiguousarray(self.norm[r0:r1, c0:c1])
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
        for prism in prisms:              # far to near
            self.painter.draw_flat(out, map_T_camera, prism, b, (c0, r0))
        if kernel is not None:
            out = blur(out, kernel, cv2.BORDER_REPLICATE)
        if b > 1:
            out = cv2.resize(out, (nw * b, nh * b), interpolation=cv2.INTER_LINEAR)
        full = np.ascontiguousarray(out[wy0 - r0 * b:wy1 - r0 * b, wx0 - c0 * b:wx1 - c0 * b])
        self._cache[1][part] = full
        return full.copy()
