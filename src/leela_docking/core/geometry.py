"""Planar and spatial geometry shared by every module (REP-103: metres, radians, x forward, z up).

A ``Pose2D`` is the pose of a child frame in a parent frame: ``parent_T_child``. Composition reads
left to right like the frame names: ``map_T_station.compose(station_T_robot) == map_T_robot``.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence, Tuple

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Return ``angle`` (rad) wrapped to [-pi, pi)."""
    return (angle + math.pi) % TWO_PI - math.pi


def is_finite(*values: float) -> bool:
    """True when every value is a finite number (no NaN, no inf)."""
    return all(math.isfinite(v) for v in values)


class Pose2D(NamedTuple):
    """A planar pose: position (m) and heading ``yaw`` (rad, counter-clockwise from x)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    def compose(self, other: "Pose2D") -> "Pose2D":
        """``self`` ∘ ``other``: ``other`` is expressed in the frame that ``self`` places."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(self.x + c * other.x - s * other.y,
                      self.y + s * other.x + c * other.y,
                      wrap_angle(self.yaw + other.yaw))

    def inverse(self) -> "Pose2D":
        """The pose of the parent frame in the child frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.yaw))

    def transform_point(self, x: float, y: float) -> Tuple[float, float]:
        """A point given in the child frame, expressed in the parent frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * x - s * y, self.y + s * x + c * y

    def relative_to(self, reference: "Pose2D") -> "Pose2D":
        """This pose expressed in ``reference``'s frame (both given in the same parent):
        ``reference.inverse().compose(self)``, in one step."""
        c, s = math.cos(reference.yaw), math.sin(reference.yaw)
        dx, dy = self.x - reference.x, self.y - reference.y
        return Pose2D(c * dx + s * dy, -s * dx + c * dy, wrap_angle(self.yaw - reference.yaw))

    def distance_to(self, x: float, y: float) -> float:
        return math.hypot(x - self.x, y - self.y)

    def bearing_to(self, x: float, y: float) -> float:
        """Heading (rad, parent frame) of the ray from this pose's position to (x, y)."""
        return math.atan2(y - self.y, x - self.x)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (rotation about z) of a quaternion, ignoring roll and pitch."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> Tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (normalised first). Raises ValueError if it is zero."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 1e-9:
        raise ValueError("zero or non-finite quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quaternion_from_rotation(rotation: np.ndarray) -> Tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a 3x3 rotation matrix (Shepperd's method, w >= 0)."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s
    if q[3] < 0.0:
        q = tuple(-c for c in q)
    return q


class Transform3D(NamedTuple):
    """A rigid transform ``parent_T_child``: rotation (3x3) and translation (3,), metres."""

    rotation: np.ndarray
    translation: np.ndarray

    @staticmethod
    def from_quaternion(translation: Sequence[float], quaternion: Sequence[float]) -> "Transform3D":
        return Transform3D(rotation_from_quaternion(*quaternion), np.asarray(translation, dtype=float))

    @staticmethod
    def identity() -> "Transform3D":
        return Transform3D(np.eye(3), np.zeros(3))

    def compose(self, other: "Transform3D") -> "Transform3D":
        return Transform3D(self.rotation @ other.rotation,
                           self.rotation @ other.translation + self.translation)

    def inverse(self) -> "Transform3D":
        rt = self.rotation.T
        return Transform3D(rt, -rt @ self.translation)

    def apply(self, point: Sequence[float]) -> np.ndarray:
        return self.rotation @ np.asarray(point, dtype=float) + self.translation

    def quaternion(self) -> Tuple[float, float, float, float]:
        return quaternion_from_rotation(self.rotation)


def rigid_fit_2d(model: np.ndarray, observed: np.ndarray) -> Pose2D:
    """Least-squares rigid transform ``T`` with ``observed ≈ T(model)`` (2D Kabsch/Umeyama).

    ``model`` and ``observed`` are (N, 2) arrays (or sequences of pairs) of corresponding
    points, N >= 2.
    """
    model = np.asarray(model, dtype=float)
    observed = np.asarray(observed, dtype=float)
    if model.shape != observed.shape or model.ndim != 2 or model.shape[1] != 2 or len(model) < 2:
        raise ValueError("rigid_fit_2d needs two (N, 2) arrays with N >= 2")
    # Plain floats: N is a few markers, where numpy's per-call cost is all there is.
    mx, my = model[:, 0].tolist(), model[:, 1].tolist()
    ox, oy = observed[:, 0].tolist(), observed[:, 1].tolist()
    n = len(mx)
    cm = (sum(mx) / n, sum(my) / n)
    co = (sum(ox) / n, sum(oy) / n)
    ax, ay = [v - cm[0] for v in mx], [v - cm[1] for v in my]
    bx, by = [v - co[0] for v in ox], [v - co[1] for v in oy]
    # The optimal rotation angle maximises sum(b . R a): atan2 of the cross and dot sums.
    cross = sum(ax[i] * by[i] - ay[i] * bx[i] for i in range(n))
    dot = sum(ax[i] * bx[i] + ay[i] * by[i] for i in range(n))
    yaw = math.atan2(cross, dot)
    c, s = math.cos(yaw), math.sin(yaw)
    tx = co[0] - (c * cm[0] - s * cm[1])
    ty = co[1] - (s * cm[0] + c * cm[1])
    return Pose2D(tx, ty, yaw)


def circular_mean(angles: Sequence[float], weights: Sequence[float] = ()) -> float:
    """Weighted mean of angles (rad) on the circle."""
    w = list(weights) if weights else [1.0] * len(angles)
    s = sum(wi * math.sin(a) for a, wi in zip(angles, w))
    c = sum(wi * math.cos(a) for a, wi in zip(angles, w))
    return math.atan2(s, c)
