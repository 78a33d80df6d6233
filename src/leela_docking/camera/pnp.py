"""Planar PnP for the station markers and its two-solution ambiguity.

A planar target seen by a calibrated camera has up to two poses that fit its image nearly
equally well (IPPE: the mirror solutions about the line of sight). ``solve_planar`` finds both,
best first; ``resolve_ambiguity`` and ``levelled_solution`` choose between them.

Frames (REP-103): ``camera_T_*`` is in the camera optical frame (z forward, x right, y down).
Marker frame as msg/ArMarker.msg (x right, y up for a viewer facing it, z out of the face);
station frame as station.py (origin on the floor under the centre marker, x out of the face,
z up). Metres, radians, pixels where named.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional, Tuple

import cv2
import numpy as np

from ..core.geometry import Transform3D
from .model import CameraModel, rvec_tvec, transform_from_rvec_tvec


def marker_object_points(size: float) -> np.ndarray:
    """The corners (4, 3) of a marker of side ``size`` (m) in the marker frame, in ArUco's order
    (top-left, top-right, bottom-right, bottom-left as seen facing it) = IPPE_SQUARE's order."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def rotation_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (rad) of the rotation between two 3x3 rotation matrices."""
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def reprojection_rms(object_points: np.ndarray, image_points: np.ndarray, camera_T_object: Transform3D,
                     camera: CameraModel) -> float:
    """RMS distance (px) between ``image_points`` and the projected ``object_points``."""
    d = camera.project(camera_T_object, object_points) - image_points.reshape(-1, 2)
    return float(math.sqrt(np.mean(np.sum(d * d, axis=1))))


class PoseCandidates(NamedTuple):
    """The solutions of a planar PnP, best first, with their RMS reprojection errors (px)."""

    poses: Tuple[Transform3D, ...]
    errors: Tuple[float, ...]


def solve_planar(object_points: np.ndarray, image_points: np.ndarray, camera: CameraModel,
                 square: bool) -> Optional[PoseCandidates]:
    """``solvePnPGeneric`` with IPPE_SQUARE (one marker, ``square``) or IPPE (coplanar points),
    each solution refined by Levenberg-Marquardt: up to two local minima of the reprojection
    error, best first. None when OpenCV finds none or they are behind the camera."""
    method = cv2.SOLVEPNP_IPPE_SQUARE if square else cv2.SOLVEPNP_IPPE
    try:
        n, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            object_points.reshape(-1, 1, 3).astype(np.float64),
            image_points.reshape(-1, 1, 2).astype(np.float64),
            camera.matrix, camera.distortion, flags=method)
    except cv2.error:
        return None
    if not n:
        return None
    found = []
    for rvec, tvec in zip(rvecs, tvecs):
        pose = transform_from_rvec_tvec(rvec, tvec)
        if not (np.all(np.isfinite(pose.rotation)) and np.all(np.isfinite(pose.translation))):
            continue
        if pose.translation[2] <= 0.0:
            continue
        # IPPE decomposes a homography: close to, but not at, the least-squares pose (off by
        # several degrees for a frontal view); each solution is refined to its local minimum.
        pose = refine_pose(object_points, image_points, camera, pose)
        found.append((reprojection_rms(object_points, image_points, pose, camera), pose))
    if not found:
        # IPPE returns NaN for an exactly frontal square (a pure similarity): that view has one
        # solution, which the iterative (homography-initialised) solver finds.
        try:
            ok, rvec, tvec = cv2.solvePnP(object_points.reshape(-1, 1, 3).astype(np.float64),
                                          image_points.reshape(-1, 1, 2).astype(np.float64),
                                          camera.matrix, camera.distortion, flags=cv2.SOLVEPNP_ITERATIVE)
        except cv2.error:
            ok = False
        pose = transform_from_rvec_tvec(rvec, tvec) if ok else None
        if (pose is None or not np.all(np.isfinite(pose.rotation)) or not np.all(np.isfinite(pose.translation))
                or pose.translation[2] <= 0.0):
            return None
        return PoseCandidates((pose,), (reprojection_rms(object_points, image_points, pose, camera),))
    found.sort(key=lambda e: e[0])
    return PoseCandidates(tuple(p for _, p in found), tuple(e for e, _ in found))


def refine_pose(object_points: np.ndarray, image_points: np.ndarray, camera: CameraModel,
                initial: Transform3D) -> Transform3D:
    """Levenberg-Marquardt refinement of ``initial`` (kept when the refinement fails)."""
    rvec, tvec = rvec_tvec(initial)
    try:
        rvec, tvec = cv2.solvePnPRefineLM(object_points.reshape(-1, 1, 3).astype(np.float64),
                                          image_points.reshape(-1, 1, 2).astype(np.float64),
                                          camera.matrix, camera.distortion, rvec, tvec)
    except cv2.error:
        return initial
    refined = transform_from_rvec_tvec(rvec, tvec)
    if not (np.all(np.isfinite(refined.rotation)) and np.all(np.isfinite(refined.translation))):
        return initial
    return refined


class Resolution(NamedTuple):
    """What ``resolve_ambiguity`` chose, and how."""

    pose: Optional[Transform3D]   # the chosen solution, None when dropped
    ratio: float                  # err_best / err_second (0 when there was one solution)
    how: str                      # "unique" | "ratio" | "close" | "upright" | "reference" | "ambiguous"
                                  # (| "levelled": levelled_solution, in MarkerDetector)


def upright_tilt(camera_R_station: np.ndarray) -> float:
    """The angle (rad) between the station's up axis (its z; a marker's y) seen in the camera
    optical frame and the camera's up (-y_optical): ~0 for a level camera and an upright station."""
    return math.acos(max(-1.0, min(1.0, -float(np.asarray(camera_R_station)[1, 2]))))


def resolve_ambiguity(candidates: PoseCandidates, ratio_limit: float, close_angle: float,
                      reference: Optional[np.ndarray] = None,
                      reference_angle: float = math.pi,
                      upright_limit: Optional[float] = None) -> Resolution:
    """Choose between the two IPPE solutions (rotations compared in the same frame).

    - one solution, or err_best / err_second < ``ratio_limit``: the best ("unique", "ratio");
    - the two rotations within ``close_angle`` (rad) of each other (a frontal view, where the
      mirror solutions nearly coincide): the best ("close");
    - ``upright_limit`` (rad) given, the poses being camera_T_station (station z up): when exactly
      one solution's up axis is within ``upright_limit`` of the camera's up (``upright_tilt``),
      that one ("upright": the station stands upright, the camera is mounted nearly level);
    - else the solution whose rotation is nearest ``reference`` (3x3, e.g. the station's pose
      from the other markers or the previous frame), if within ``reference_angle`` ("reference");
    - else none ("ambiguous").
    """
    poses, errors = candidates
    if len(poses) == 1:
        return Resolution(poses[0], 0.0, "unique")
    ratio = errors[0] / errors[1] if errors[1] > 0 else 1.0
    if ratio < ratio_limit:
        return Resolution(poses[0], ratio, "ratio")
    if rotation_angle(poses[0].rotation, poses[1].rotation) <= close_angle:
        return Resolution(poses[0], ratio, "close")
    if upright_limit is not None:
        upright = [i for i, p in enumerate(poses) if upright_tilt(p.rotation) <= upright_limit]
        if len(upright) == 1:
            return Resolution(poses[upright[0]], ratio, "upright")
    if reference is not None:
        angles = [rotation_angle(p.rotation, reference) for p in poses]
        i = int(np.argmin(angles))
        if angles[i] <= reference_angle:
            return Resolution(poses[i], ratio, "reference")
    return Resolution(None, ratio, "ambiguous")


def levelled_solution(candidates: PoseCandidates, object_points: np.ndarray, image_points: np.ndarray,
                      camera: CameraModel, upright_limit: float,
                      max_heading_difference: float) -> Optional[Transform3D]:
    """camera_T_station held upright, for the two-solution ambiguity that the upright rule of
    ``resolve_ambiguity`` cannot settle: a near-frontal view, whose two solutions are the pitch
    mirror of each other about the line of sight, tilted alike (by +-t) around the truth, with
    nearly the same heading. When both are within ``upright_limit`` (rad) of upright and their
    headings within ``max_heading_difference`` (rad) of each other: the
    rotation with the station's z along the camera's up (-y) and their mean heading, and the
    translation that best fits ``object_points`` (station frame) to ``image_points`` (px) with
    that rotation (linear least squares on the undistorted points). None otherwise."""
    poses = candidates.poses
    if len(poses) != 2 or any(upright_tilt(p.rotation) > upright_limit for p in poses):
        return None
    up = np.array([0.0, -1.0, 0.0])
    level = [p.rotation[:, 0] - (p.rotation[:, 0] @ up) * up for p in poses]   # headings
    if min(np.linalg.norm(h) for h in level) < 1e-6:
        return None
    cos = float(level[0] @ level[1]) / (np.linalg.norm(level[0]) * np.linalg.norm(level[1]))
    if math.acos(max(-1.0, min(1.0, cos))) > max_heading_difference:
        return None     # a heading (yaw) mirror, e.g. of one square marker: no prior settles it
    x = level[0] / np.linalg.norm(level[0]) + level[1] / np.linalg.norm(level[1])
    x = x / np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(up, x), up])
    q = np.asarray(object_points, dtype=np.float64).reshape(-1, 3) @ rotation.T
    uv = camera.undistort(image_points)
    a = np.zeros((2 * len(q), 3))
    a[0::2, 0] = 1.0
    a[1::2, 1] = 1.0
    a[0::2, 2] = -uv[:, 0]
    a[1::2, 2] = -uv[:, 1]
    b = np.empty(2 * len(q))
    b[0::2] = uv[:, 0] * q[:, 2] - q[:, 0]
    b[1::2] = uv[:, 1] * q[:, 2] - q[:, 1]
    t, *_ = np.linalg.lstsq(a, b, rcond=None)
    if not (np.all(np.isfinite(t)) and t[2] > 0):
        return None
    return Transform3D(rotation, t)

