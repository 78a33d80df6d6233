"""Sub-pixel marker corners from lines fitted to the four outer edges of each black square
(corner_refinement "edges": after cv2.aruco's SUBPIX corners).

Pixels follow OpenCV (pixel centres at integers); the edges are fitted where they are straight,
in the normalised coordinates of the camera model (the lens undone).
"""
from __future__ import annotations

import numpy as np

from .model import CameraModel


def _bilinear(gray: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Bilinear samples (float) of ``gray`` at (x, y) px (pixel centres at integers), and a mask
    of the samples whose 2x2 neighbourhood lies inside the image."""
    h, w = gray.shape
    xf, yf = np.floor(x), np.floor(y)
    fx, fy = x - xf, y - yf
    xi, yi = xf.astype(np.intp), yf.astype(np.intp)
    inside = (xi >= 0) & (yi >= 0) & (xi < w - 1) & (yi < h - 1)
    xi, yi = np.clip(xi, 0, w - 2), np.clip(yi, 0, h - 2)
    a = gray[yi, xi].astype(np.float64)
    b = gray[yi, xi + 1].astype(np.float64)
    c = gray[yi + 1, xi].astype(np.float64)
    d = gray[yi + 1, xi + 1].astype(np.float64)
    return (a + (b - a) * fx) * (1.0 - fy) + (c + (d - c) * fx) * fy, inside


def _fit_lines(points: np.ndarray, weights: np.ndarray):
    """Total least-squares lines of point sets (L, N, 2) with 0/1 ``weights`` (L, N): unit
    normals (L, 2), offsets (L,) (n . p = c) and residuals (L, N)."""
    w = weights.astype(np.float64)
    count = np.maximum(w.sum(axis=1), 1.0)
    mean = (points * w[..., None]).sum(axis=1) / count[:, None]
    q = (points - mean[:, None, :]) * w[..., None]
    sxx = (q[..., 0] * q[..., 0]).sum(axis=1)
    syy = (q[..., 1] * q[..., 1]).sum(axis=1)
    sxy = (q[..., 0] * q[..., 1]).sum(axis=1)
    theta = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)          # the direction of largest spread
    normal = np.column_stack([-np.sin(theta), np.cos(theta)])
    offset = (normal * mean).sum(axis=1)
    residual = (points * normal[:, None, :]).sum(axis=2) - offset[:, None]
    return normal, offset, residual


# The edge profiles: samples along each edge normal (over +-half, see refine_corners_edges), and
# points along each edge; the least usable edge contrast (grey levels between a profile's ends).
_PROFILE_SAMPLES = 13
_EDGE_POINTS = 20
_EDGE_MIN_CONTRAST = 20.0


def refine_corners_edges(gray: np.ndarray, corners: np.ndarray, camera: CameraModel,
                         cells: int = 8, max_shift: float = 2.0, max_rms: float = 0.4) -> np.ndarray:
    """Corners of markers' black squares from lines fitted to their four outer edges.

    ``corners``: the detector's corners, (4, 2) or (M, 4, 2) px, ArUco order (clockwise in the
    image), pixel centres at integers, in ``gray`` (the image ``camera`` describes: a crop needs
    its principal point shifted); ``cells``: a marker's side in cells (bits + 2 border bits).
    Returns the same shape.

    Each edge: 20 points spaced along it (its ends near the corners skipped), at each the
    sub-pixel position of the edge on a profile along its normal (13 bilinear samples over
    +-0.75 cell, 2-5 px, so that neither the data bits inside nor the far side of the quiet zone
    is reached): where the profile crosses the grey level halfway between its dark inner and
    bright outer end (linear interpolation; of several crossings the steepest). The level
    crossing, unlike the peak of a gradient of bilinear samples, does not lock to the pixel grid.
    The points are undistorted (normalised coordinates, where the edges are straight), a line
    is fitted by total least squares and refitted once without the points beyond 2 sigma.
    Adjacent lines are intersected and the corners distorted back to px. A corner keeps its
    input position when either of its edges fits badly (fewer than half the points, RMS >
    ``max_rms`` px) or it would move more than ``max_shift`` px.
    """
    c_in = np.asarray(corners, dtype=np.float64)
    c = c_in.reshape(-1, 4, 2)
    m = c.shape[0]
    if m == 0:
        return c_in.copy()
    start = c.reshape(-1, 2)                                   # edge 4k+i: corner i -> i + 1
    end = np.roll(c, -1, axis=1).reshape(-1, 2)
    vec = end - start
    length = np.maximum(np.linalg.norm(vec, axis=1), 1e-9)
    along = vec / length[:, None]
    normal = np.column_stack([along[:, 1], -along[:, 0]])     # outward (clockwise corners, y down)
    side = np.repeat(length.reshape(m, 4).mean(axis=1), 4)     # px, per edge: its marker's mean side
    half = np.clip(0.75 * side / cells, 2.0, 5.0)              # px, profile half-length
    skip = np.maximum(half + 1.0, 0.1 * side)                  # px, ends of the edge left out
    u = np.linspace(0.0, 1.0, _EDGE_POINTS)
    t = np.linspace(-1.0, 1.0, _PROFILE_SAMPLES)
    step = 2.0 * half / (_PROFILE_SAMPLES - 1)                 # px
    pos = skip[:, None] + u[None, :] * (length - 2.0 * skip)[:, None]          # (E, N) along
    base = start[:, None, :] + along[:, None, :] * pos[..., None]               # (E, N, 2)
    off = half[:, None] * t[None, :]                                            # (E, K) normal
    px = base[:, :, None, :] + normal[:, None, None, :] * off[:, None, :, None]  # (E, N, K, 2)
    values, inside = _bilinear(gray, px[..., 0], px[..., 1])
    dark = values[..., :2].mean(axis=2)
    bright = values[..., -2:].mean(axis=2)
    level = 0.5 * (dark + bright)
    rise = values[..., 1:] - values[..., :-1]
    crossing = (values[..., :-1] <= level[..., None]) & (values[..., 1:] > level[..., None])
    k = np.argmax(np.where(crossing, rise, -1.0), axis=2)
    hit = np.take_along_axis(crossing, k[..., None], 2)[..., 0]
    r = np.take_along_axis(rise, k[..., None], 2)[..., 0]
    v0 = np.take_along_axis(values, k[..., None], 2)[..., 0]
    ok = hit & (bright - dark >= _EDGE_MIN_CONTRAST) & np.all(inside, axis=2) & (length[:, None] >= 8.0)
    frac = np.where(ok, (level - v0) / np.where(ok, r, 1.0), 0.0)
    s = np.take_along_axis(off, np.minimum(k, _PROFILE_SAMPLES - 1), 1) + frac * step[:, None]
    points = base + normal[:, None, :] * s[..., None]                           # (E, N, 2) px
    if not np.any(ok):
        return c_in.copy()
    flat = points.reshape(-1, 2)
    norm = np.zeros_like(flat)
    sel = ok.reshape(-1)
    norm[sel] = camera.undistort(flat[sel])
    norm = norm.reshape(points.shape)
    f = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])       # px per normalised unit
    need = _EDGE_POINTS // 2
    n1, d1, res = _fit_lines(norm, ok)
    sigma = np.sqrt((res * res * ok).sum(axis=1) / np.maximum(ok.sum(axis=1), 1))
    keep = ok & (np.abs(res) <= np.maximum(2.0 * sigma, 0.02 / f)[:, None])
    n1, d1, res = _fit_lines(norm, keep)
    rms = np.sqrt((res * res * keep).sum(axis=1) / np.maximum(keep.sum(axis=1), 1)) * f
    good = (keep.sum(axis=1) >= need) & (rms <= max_rms)                        # (E,)
    # Corner j of a marker: edges j - 1 and j.
    n1, d1, good = n1.reshape(m, 4, 2), d1.reshape(m, 4), good.reshape(m, 4)
    na, da, ga = np.roll(n1, 1, axis=1), np.roll(d1, 1, axis=1), np.roll(good, 1, axis=1)
    det = na[..., 0] * n1[..., 1] - na[..., 1] * n1[..., 0]
    use = ga & good & (np.abs(det) > 1e-6)
    det = np.where(use, det, 1.0)
    x = (da * n1[..., 1] - d1 * na[..., 1]) / det
    y = (na[..., 0] * d1 - n1[..., 0] * da) / det
    out = c.copy()
    if np.any(use):
        moved = camera.distort(np.column_stack([x[use], y[use]]))
        shift = np.linalg.norm(moved - c[use], axis=1)
        fine = np.all(np.isfinite(moved), axis=1) & (shift <= max_shift)
        idx = np.argwhere(use)[fine]
        out[idx[:, 0], idx[:, 1]] = moved[fine]
    return out.reshape(c_in.shape)
