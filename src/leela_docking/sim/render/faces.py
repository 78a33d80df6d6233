"""The station faces warped into the frame: each face (one plane: grey face + markers, a
FaceTexture) with ``cv2.warpPerspective`` from the texture level nearest the screen's density,
into the image region the face covers only, supersampled ``supersample`` x and reduced with
INTER_AREA; then bent by the lens distortion (``cv2.remap`` with the precomputed undistortion
map), motion-blurred, alpha-composited. And where a face is opaque over a region, so that what
lies behind it need not be rendered there.

Frames: ``camera_T_map`` maps the map into the REP-103 optical frame; face coordinates (y_s,
z_s) are the station frame's, metres. Pixels follow OpenCV; "pinhole px" are those of the
undistorted image with the same K.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import cv2
import numpy as np

from ...camera.model import CameraModel
from ...core.geometry import Transform3D
from ..fake_marker import map_T_station3d
from .effects import blur
from .params import RenderParams
from .scene import NEAR, clip_polygon, rays
from .textures import FaceTexture


class FaceWarp:
    """Draws FaceTextures into frames of ``camera`` (see the module docstring)."""

    def __init__(self, camera: CameraModel, params: RenderParams):
        self.camera, self.params = camera, params
        self.K = camera.matrix
        w, h = camera.width, camera.height
        # Full-resolution undistortion map: for each output pixel, where it is in the ideal
        # pinhole image (px). Used to bend the pinhole-rendered face by the lens.
        if camera.distorted:
            fx, fy = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
            r = rays(camera, np.stack([fx, fy], -1).reshape(-1, 2))
            pin = r[:, :2] * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]
            self.pinhole_map = pin.reshape(h, w, 2).astype(np.float32)
            self.pinhole_map_fixed = cv2.convertMaps(self.pinhole_map, None, cv2.CV_16SC2)
            self.pinhole_bounds = (float(pin[:, 0].min()), float(pin[:, 1].min()),
                                   float(pin[:, 0].max()), float(pin[:, 1].max()))
        else:
            self.pinhole_map = None
            self.pinhole_bounds = (0.0, 0.0, float(w - 1), float(h - 1))

    def draw(self, img: np.ndarray, camera_T_map: Transform3D, face: FaceTexture,
             kernel: Optional[np.ndarray], window: Optional[Tuple[int, int, int, int]] = None,
             opaque: bool = False, opaque_box: Optional[Tuple[int, int, int, int]] = None) -> None:
        """Warp ``face`` into ``img`` (in place; BGR or grey, the pixels ``window``, default the
        whole frame) where it is seen, blurred by ``kernel`` (motion_kernel). ``opaque``:
        ``covers`` found it opaque over the window, so its alpha is not computed and it replaces
        what is there; ``opaque_box``: it is opaque there (``opaque_box``), so its alpha is
        computed only around the box."""
        region = self._region(camera_T_map, face, kernel)
        if region is None:
            return
        R, t, cut, cam, pin, pad, (ox0, oy0, ox1, oy1) = region
        w, h = self.camera.width, self.camera.height
        # Of those, the window's pixels and the blur's reach around them (so that the blur sees
        # inside the window what it sees in the whole frame).
        wx0, wy0, wx1, wy1 = window or (0, 0, w, h)
        reach = kernel.shape[0] // 2 if kernel is not None else 0
        if min(ox1, wx1) <= max(ox0, wx0) or min(oy1, wy1) <= max(oy0, wy0):
            return                                            # not in the window
        ox0, oy0 = max(ox0, wx0 - reach), max(oy0, wy0 - reach)
        ox1, oy1 = min(ox1, wx1 + reach), min(oy1, wy1 + reach)
        level, ss = self.texture_level(face, R, t, cam)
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
            # Opaque in the box (``opaque_box``): alpha only around it, band by band.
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

    def _region(self, camera_T_map: Transform3D, face: FaceTexture, kernel: Optional[np.ndarray]):
        """Where ``face`` lands in the frame: (R, t of camera_T_station, whether the near plane
        cut it, its clipped polygon in the camera frame and in pinhole px, the pad (px) around
        it, its box (x0, y0, x1, y1) px in the image grown by the pad), or None when it is not
        seen (turned away, behind the camera, outside the image)."""
        camera_T_station = camera_T_map.compose(map_T_station3d(face.station))
        if camera_T_station.inverse().translation[0] <= 0.0:
            return None                                       # behind the face: back of the box
        R, t = camera_T_station.rotation, camera_T_station.translation
        # Face polygon (y_s, z_s), clipped to the near plane (depth is affine in y_s, z_s).
        poly = np.array([[face.y_left, face.z_top], [face.y_right, face.z_top],
                         [face.y_right, face.z_bottom], [face.y_left, face.z_bottom]])
        depth = t[2] + poly[:, 0] * R[2, 1] + poly[:, 1] * R[2, 2]
        poly, cut = clip_polygon(poly, depth, NEAR)
        if len(poly) < 3:
            return None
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
                return None
            inter = inter.reshape(-1, 2).astype(np.float64)
            ring = np.concatenate([a + np.linspace(0, 1, 9, endpoint=False)[:, None] * (b_ - a)
                                   for a, b_ in zip(inter, np.roll(inter, -1, axis=0))])
            norm = (ring - [self.K[0, 2], self.K[1, 2]]) / [self.K[0, 0], self.K[1, 1]]
            dist = self.camera.distort(norm)
            ox0, oy0 = dist.min(axis=0) - pad
            ox1, oy1 = dist.max(axis=0) + pad
        ox0, oy0 = max(0, int(math.floor(ox0))), max(0, int(math.floor(oy0)))
        ox1, oy1 = min(w, int(math.ceil(ox1)) + 1), min(h, int(math.ceil(oy1)) + 1)
        if ox1 <= ox0 or oy1 <= oy0:
            return None
        return R, t, cut, cam, pin, pad, (ox0, oy0, ox1, oy1)

    def image_box(self, camera_T_map: Transform3D, face: FaceTexture,
                  kernel: Optional[np.ndarray]) -> Optional[Tuple[int, int, int, int]]:
        """The box (x0, y0, x1, y1) px of the whole image that ``draw`` may change for ``face``
        (whatever its window), None when the face is not seen."""
        region = self._region(camera_T_map, face, kernel)
        return None if region is None else region[-1]

    def texture_level(self, face: FaceTexture, R: np.ndarray, t: np.ndarray, cam: np.ndarray) -> Tuple[int, int]:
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
        away or cut by the near plane (then it is masked, see draw)."""
        camera_T_station = camera_T_map.compose(map_T_station3d(face.station))
        if camera_T_station.inverse().translation[0] <= 0.0:
            return None
        R, t = camera_T_station.rotation, camera_T_station.translation
        poly = np.array([[face.y_left, face.z_top], [face.y_right, face.z_top],
                         [face.y_right, face.z_bottom], [face.y_left, face.z_bottom]])
        cam = t[None, :] + poly[:, :1] * R[:, 1] + poly[:, 1:] * R[:, 2]
        if np.any(cam[:, 2] < NEAR):
            return None
        rect = face.opaque_rect(self.texture_level(face, R, t, cam)[0])
        if rect is None:
            return None
        y0, y1, z0, z1 = rect
        quad = t[None, :] + np.array([[y0, z1], [y1, z1], [y1, z0], [y0, z0]]) @ np.column_stack([R[:, 1], R[:, 2]]).T
        return (quad[:, :2] / quad[:, 2:]) * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]

    def opaque_box(self, camera_T_map: Transform3D, face: FaceTexture, window: Tuple[int, int, int, int],
                   reach: int) -> Optional[Tuple[int, int, int, int]]:
        """A large box (x0, y0, x1, y1 px) inside ``window`` where ``face`` is opaque (``covers``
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
            ring = self.camera.distort(norm)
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
        # Worth it only for a tenth of the window; and only where covers confirms it.
        for _ in range(3):
            width, height = box[2] - box[0], box[3] - box[1]
            if not (width > 0 and height > 0 and
                    width * height >= 0.1 * (window[2] - window[0]) * (window[3] - window[1])):
                return None
            if self.covers(camera_T_map, face, box, reach):
                return box
            box = (box[0] + 4, box[1] + 4, box[2] - 4, box[3] - 4)
        return None

    def covers(self, camera_T_map: Transform3D, face: FaceTexture, window: Tuple[int, int, int, int],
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
