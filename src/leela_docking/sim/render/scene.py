"""The rendered scene's geometry: the markers' corners in the map (3D), the near and far planes,
the camera's rays, the room's light, and polygon clipping.

Frames: the map (z up, the floor at z = 0); the station frame is station.py's (x out of the
face, y to a viewer's right, z up); camera points in the REP-103 optical frame. Metres.
"""
from __future__ import annotations

import numpy as np

from ...camera.model import CameraModel
from ...camera.pnp import marker_object_points
from ...core.station import Station
from ..fake_marker import map_T_marker
from .params import RenderParams

NEAR = 0.005     # m, near clipping distance of the face warp
FAR = 30.0       # m, rays that hit nothing nearer see the far room colour


def marker_corners_3d(station: Station, marker) -> np.ndarray:
    """(4, 3) map coordinates of a marker's corners in the detector's order: top-left,
    top-right, bottom-right, bottom-left as seen by a viewer facing it."""
    t = map_T_marker(station, marker)
    return np.array([t.apply(p) for p in marker_object_points(station.marker_size)])


def rays(camera: CameraModel, pixels: np.ndarray) -> np.ndarray:
    """Directions (x, y, 1) in the camera frame (float32) of pixel coordinates (N, 2) in the
    distorted image, the lens undone to convergence."""
    n = camera.undistort(pixels, iterations=100, epsilon=1e-12)
    return np.concatenate([n, np.ones((len(n), 1))], axis=1).astype(np.float32)


def illumination(params: RenderParams, points: np.ndarray) -> np.ndarray:
    """Relative illumination (1) at map points (N, 3): 1 + gradient . p, kept in [0.2, 2]."""
    g = np.array([params.light_gradient_x, params.light_gradient_y, params.light_gradient_z], dtype=np.float32)
    return np.clip(1.0 + np.asarray(points, np.float32) @ g, 0.2, 2.0)


def clip_polygon(points: np.ndarray, depth: np.ndarray, near: float):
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
