"""The scene's textures: each station face as a pyramid of exactly area-averaged levels (its
markers with their quiet zones), and the seeded floor and wall tiles.

Texture pixels are texels; OpenCV's convention (the centre of texel (0, 0) at (0, 0)). Face
coordinates (y_s, z_s) are the station frame's (station.py), metres.
"""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

import cv2
import numpy as np

from ...core.station import Station
from ..fake_marker import map_T_station3d
from .params import RenderParams


def _coverage(lo: float, hi: float, n: int) -> Tuple[int, np.ndarray]:
    """Fraction of each texel [i, i + 1) covered by [lo, hi) (texel units): (first index, fractions)."""
    i0 = max(0, int(math.floor(lo)))
    i1 = min(n, int(math.ceil(hi)))
    if i1 <= i0:
        return i0, np.zeros(0)
    edges = np.arange(i0, i1 + 1, dtype=np.float64)
    return i0, np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, 1.0)


class FaceTexture:
    """The station face (grey rectangle + markers with quiet zones) as a pyramid of 2-channel
    uint8 textures (premultiplied radiance, alpha), each texel the exact area average of the
    pattern, lit by ``illumination`` (map points (N, 3) -> relative light (N,), e.g.
    scene.illumination). Levels are built when first needed."""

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
        """The level's 2-channel texture (premultiplied value, alpha), built when first asked."""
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
