"""The camera's mount on the robot, measured from docking cycles, and the URDF that carries it.

Why not from the contact alone: a camera turned 2 deg on its mount makes the robot dock 2 deg
turned, and the plates still touch; a camera 5 mm aside docks 5 mm aside. What the camera sees
at contact agrees with the wrong mount, so contact alone cannot tell the error. A docking cycle
gives more: the station stands still (the successful contact at its end says the cycle docked
to where it started) while the robot turns and drives in front of it, the markers in view, and
odometry measures that motion independently of the camera. Each marker, seen through the true
mount, must stay where it is in the odom frame:

    odom_T_marker = odom_T_base(t) * M * q(t)        (the same point at every t of a cycle)

where q(t) is the marker's position in base_link computed through the URDF's (nominal) mount
and M the planar correction from the nominal to the true camera: a rotation by ``yaw`` and a
shift ``c``. Driving straight measures the rotation (the station moves in the image along a
direction turned by ``yaw``); turning measures the shift. With M = (a1 -a2; a2 a1 | c) and
each marker's odom position unknown per cycle, the equations are linear: one weighted least
squares over every frame of every cycle, weighted by the detector's noise along and across the
view ray (sigma ~ distance squared), with a second pass without the frames more than
``outlier_sigmas`` off (a reflection, a false detection). |(a1, a2)| is left free: it is the
detector's distance scale (a marker printed at another size than configured shows here).

Input are leela_docking_core's session logs (``~session_log``, ``session_log.py``) or the
verifier's: every odometry message, every camera frame's detections with the base_T_camera the
core was told, and every step's state and result. A cycle is a docking goal that ended in
SUCCESS, with the undocking goal after it (the robot stood charging between). The result is
refused (``CalibrationRefused``) with fewer than ``min_cycles`` cycles, when too little turn
was seen, when one cycle disagrees with the others (more than ``max_outlier_fraction`` of its
sightings are outliers: its station was bumped, its wheels slipped), or when the estimate
spreads more than ``max_yaw_spread_deg`` / ``max_shift_spread`` over the cycles (the
leave-one-cycle-out jackknife's standard error).

The result is written as a small YAML file (``write_calibration``) holding the corrected
``camera_joint`` origin and the nominal one it was measured against; ``apply_to_urdf`` puts it
into the URDF text that the bring-up loads as /robot_description (nodes/robot_description), and
refuses a URDF whose joint is not the nominal the file was measured against. No rospy here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple
import xml.etree.ElementTree as ET

import numpy as np

from ..core.config import at_least, dataclass_from_params, in_range, positive
from ..core.errors import DockingCommand, DockingResult
from ..core.geometry import Pose2D, Transform3D, wrap_angle
from ..core.robot_model import rotation_from_rpy
from ..core.session_log import read_log, transform_from_log

CALIBRATION_KEY = "camera_mount_calibration"
FILE_VERSION = 1


class CalibrationRefused(ValueError):
    """The cycles do not support a calibration (too few, too little motion, too much spread)."""


@dataclass
class MountCalibrationParams:
    """What the estimate uses and when it refuses (units in the comments)."""

    min_cycles: int = 5                 # 1, docked cycles at least (fewer: refused)
    min_frames: int = 200               # 1, marker sightings at least over all cycles
    max_range: float = 1.6              # m, camera-marker distance beyond which sightings are not used
    max_turn_rate: float = 0.4          # rad/s, sightings while odometry turns faster are not used
    odometry_tolerance: float = 0.1     # s, a frame without odometry this near its stamp is not used
    noise_along: float = 0.004          # 1/m, detector sigma along the view ray = k d^2 (+ floor)
    noise_lateral: float = 0.0015       # 1/m, detector sigma across the view ray = k d^2 (+ floor)
    noise_floor: float = 0.001          # m, sigma at any distance (pixel noise)
    outlier_sigmas: float = 4.0         # 1, second pass without residuals this many sigmas off
    max_yaw_spread_deg: float = 0.15    # deg, jackknife standard error of the yaw at most
    max_shift_spread: float = 0.001     # m, jackknife standard error of the sideways shift at most
                                        #   (the forward one is reported, not used: see calibrated_joint)
    max_outlier_fraction: float = 0.1   # 1, a cycle with more of its sightings off is refused (its
                                        #   station moved, its wheels slipped: it is not the others')
    min_turn_deg: float = 20.0          # deg, the cycles must turn the robot this much in view (range of headings)


MOUNT_CALIBRATION_CHECKS = {
    "min_cycles": at_least(2),
    "min_frames": at_least(10),
    "max_range": positive,
    "max_turn_rate": positive,
    "odometry_tolerance": positive,
    "noise_along": positive,
    "noise_lateral": positive,
    "noise_floor": positive,
    "outlier_sigmas": at_least(1.0),
    "max_yaw_spread_deg": positive,
    "max_shift_spread": positive,
    "max_outlier_fraction": in_range(0.0, 1.0, low_open=True),
    "min_turn_deg": in_range(0.0, 180.0),
}


def read_params(values: Mapping[str, Any], prefix: str = "") -> MountCalibrationParams:
    """MountCalibrationParams from a mapping; ConfigError naming a wrong value."""
    return dataclass_from_params(MountCalibrationParams, dict(values), prefix, MOUNT_CALIBRATION_CHECKS)


# -- cycles from session logs --------------------------------------------------------------

class OdometryTrack:
    """A log's odometry (odom_T_base by time), and the same integrated with its turns scaled."""

    def __init__(self):
        self._stamps: List[float] = []
        self._poses: List[Tuple[float, float, float]] = []
        self._arrays = None
        self._scaled: Dict[float, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp: float, pose: Pose2D) -> None:
        if self._stamps and stamp <= self._stamps[-1]:
            return                      # out of order or repeated: the first one counts
        self._stamps.append(stamp)
        self._poses.append((float(pose.x), float(pose.y), float(pose.yaw)))
        self._arrays = None

    def _raw(self):
        if self._arrays is None:
            t = np.array(self._stamps)
            p = np.array(self._poses).reshape(-1, 3)
            p[:, 2] = np.unwrap(p[:, 2])
            self._arrays = (t, p)
            self._scaled = {}
        return self._arrays

    def covers(self, stamp: float, tolerance: float) -> bool:
        """True when odometry brackets ``stamp`` within ``tolerance`` s on both sides."""
        t, _ = self._raw()
        i = int(np.searchsorted(t, stamp))
        return 0 < i < len(t) and stamp - t[i - 1] <= tolerance and t[i] - stamp <= tolerance

    def turn_rate(self, stamp: float, half_window: float = 0.05) -> float:
        """rad/s around ``stamp``."""
        t, p = self._raw()
        yaw = np.interp([stamp - half_window, stamp + half_window], t, p[:, 2])
        return float(yaw[1] - yaw[0]) / (2.0 * half_window)

    def poses(self, stamps: np.ndarray, turn_scale: float = 0.0) -> np.ndarray:
        """(x, y, yaw) at ``stamps``, from the odometry integrated again with every turn times
        (1 + ``turn_scale``): a wheel separation off by that fraction."""
        t, p = self._raw()
        track = self._scaled.get(turn_scale)
        if track is None:
            if turn_scale == 0.0:
                track = p
            else:
                # Each step in the frame of the pose before it, then chained with the turns scaled.
                d = np.diff(p, axis=0)
                c, s = np.cos(p[:-1, 2]), np.sin(p[:-1, 2])
                local_x, local_y = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
                yaw = p[0, 2] + np.concatenate([[0.0], np.cumsum(d[:, 2] * (1.0 + turn_scale))])
                c2, s2 = np.cos(yaw[:-1]), np.sin(yaw[:-1])
                x = p[0, 0] + np.concatenate([[0.0], np.cumsum(c2 * local_x - s2 * local_y)])
                y = p[0, 1] + np.concatenate([[0.0], np.cumsum(s2 * local_x + c2 * local_y)])
                track = np.stack([x, y, yaw], axis=1)
            if len(self._scaled) > 64:
                self._scaled.clear()
            self._scaled[turn_scale] = track
        return np.stack([np.interp(stamps, t, track[:, i]) for i in range(3)], axis=1)


@dataclass
class Cycle:
    """The sightings of one docked cycle (a successful docking goal and the undocking after it):
    per sighting its stamp, marker id, the marker's x, y in base_link through the nominal mount
    and its distance from the camera."""

    name: str
    odometry: OdometryTrack
    stamps: List[float] = field(default_factory=list)
    marker_ids: List[int] = field(default_factory=list)
    points: List[Tuple[float, float, float]] = field(default_factory=list)   # (x, y, distance)
    base_T_camera: Optional[Transform3D] = None     # the nominal mount the core was told
    undocked: bool = False

    def __len__(self) -> int:
        return len(self.stamps)

    @property
    def heading_range_deg(self) -> float:
        """How far the robot turned while it saw markers (deg, range of odometry headings)."""
        if not self.stamps:
            return 0.0
        yaws = self.odometry.poses(np.array(self.stamps))[:, 2]
        return math.degrees(float(yaws.max() - yaws.min()))


def cycles_from_calls(calls: Iterable[Mapping[str, Any]], name: str = "log",
                      params: MountCalibrationParams = MountCalibrationParams()) -> List[Cycle]:
    """The docked cycles of one session log (``session_log.read_log``'s calls). Frames outside a
    goal, of a failed docking goal, without odometry on both sides within
    ``odometry_tolerance`` or while turning faster than ``max_turn_rate`` are left out; an
    undocking goal after a docked one adds its frames to that cycle. ValueError when the
    nominal mount changes within a log."""
    calls = list(calls)
    odometry = OdometryTrack()
    for call in calls:
        if call.get("call") == "on_odometry":
            stamp, pose = call["args"]
            if all(math.isfinite(v) for v in [stamp] + list(pose)):
                odometry.add(float(stamp), Pose2D(*pose))
    if len(odometry) < 2:
        return []
    cycles: List[Cycle] = []
    current: Optional[Cycle] = None      # the goal running now
    command = None
    last: Optional[Cycle] = None         # the last docked cycle, which an undocking goal joins
    mount: Optional[Transform3D] = None
    for call in calls:
        kind, args = call.get("call"), call.get("args", [])
        if kind == "start":
            command = int(args[0])
            if command == DockingCommand.UNDOCK and last is not None and not last.undocked:
                current = last
            else:
                current = Cycle(f"{name}#{len(cycles) + 1}", odometry)
        elif kind in ("step", "cancel") and current is not None:
            out = call.get("out") or {}
            if out.get("result") is None:
                continue
            if command == DockingCommand.DOCK and out["result"] == DockingResult.SUCCESS:
                current.base_T_camera = mount
                cycles.append(current)
                last = current
            elif command == DockingCommand.UNDOCK and current is last:
                last.undocked = out["result"] == DockingResult.SUCCESS
                last = None
            current = None
        elif kind == "on_markers" and current is not None:
            stamp, detections = float(args[1]), args[2]
            if not detections or not odometry.covers(stamp, params.odometry_tolerance):
                continue
            if abs(odometry.turn_rate(stamp)) > params.max_turn_rate:
                continue
            for marker_id, base_T_camera, camera_T_marker in detections:
                base_T_camera = transform_from_log(base_T_camera)
                if mount is None:
                    mount = base_T_camera
                elif not np.allclose(mount.translation, base_T_camera.translation, atol=1e-9) or \
                        not np.allclose(mount.rotation, base_T_camera.rotation, atol=1e-9):
                    raise ValueError(f"{name}: the camera mount the core was told changed within the log")
                camera_T_marker = transform_from_log(camera_T_marker)
                distance = float(np.linalg.norm(camera_T_marker.translation))
                if not math.isfinite(distance) or distance > params.max_range:
                    continue
                p = base_T_camera.apply(camera_T_marker.translation)
                current.stamps.append(stamp)
                current.marker_ids.append(int(marker_id))
                current.points.append((float(p[0]), float(p[1]), distance))
    return [c for c in cycles if len(c)]


def cycles_from_log_files(paths: Sequence[str], params: MountCalibrationParams = MountCalibrationParams()) -> List[Cycle]:
    """The docked cycles of several session-log files, in order."""
    cycles: List[Cycle] = []
    for path in paths:
        with open(path) as f:
            cycles += cycles_from_calls(read_log(f), name=path, params=params)
    return cycles


# -- the estimate ------------------------------------------------------------------------

@dataclass(frozen=True)
class MountEstimate:
    """The planar correction from the nominal camera to the true one, in base_link."""

    yaw: float                      # rad, the true camera is turned this much left of the nominal
    shift: Tuple[float, float]      # m, (x, y) of the true camera's optical centre minus the nominal
    scale: float                    # 1, the detector's distances times this are true (|(a1, a2)|)
    turn_scale: float               # 1, odometry's turns times (1 + this) are true
    yaw_sigma: float                # rad, standard error (jackknife over the cycles)
    shift_sigma: Tuple[float, float]  # m
    cycles: int
    sightings: int
    rejected: int                   # sightings left out as outliers
    residual_rms: float             # 1, of the normalised residuals (about 1 when the noise model fits)
    heading_range_deg: float        # deg, the widest turn in view of one cycle

    @property
    def lateral(self) -> float:
        """The sideways part of the shift (m, base_link y)."""
        return self.shift[1]


REFUSE_MOTION = ("the cycles do not determine the mount (too little motion in view: dock from starts off "
                 "the station's normal, on both sides)")


class _Problem:
    """The weighted linear least squares for a set of cycles at one odometry turn scale."""

    def __init__(self, cycles: Sequence[Cycle], origin: np.ndarray, params: MountCalibrationParams,
                 keep: Optional[Sequence[np.ndarray]] = None):
        self.cycles, self.origin, self.params = list(cycles), origin, params
        self.keep = list(keep) if keep is not None else [np.ones(len(c), dtype=bool) for c in self.cycles]

    def solve(self, turn_scale: float):
        """(a1, a2, cx, cy), the weighted residuals (per cycle: along rows, then across rows) and
        the sightings per cycle. CalibrationRefused when the motion does not determine them."""
        origin, params = self.origin, self.params
        columns = 0                       # (Sx, Sy) unknowns so far: one pair per (cycle, marker)
        blocks, parts = [], []
        for cycle, mask in zip(self.cycles, self.keep):
            n = int(mask.sum())
            blocks.append(n)
            if n == 0:
                continue
            stamps = np.asarray(cycle.stamps)[mask]
            qx, qy, dist = np.asarray(cycle.points)[mask].T
            px, py, th = cycle.odometry.poses(stamps, turn_scale).T
            qx, qy = qx - origin[0], qy - origin[1]      # about the nominal optical centre
            ct, st = np.cos(th), np.sin(th)
            ids, inverse = np.unique(np.asarray(cycle.marker_ids)[mask], return_inverse=True)
            idx = columns + inverse.reshape(-1)
            columns += len(ids)
            # In base_link: R(yaw) q' + c + o = R(-theta) (S - p), o the nominal optical centre,
            # S the marker in odom; unknowns a1, a2 (R(yaw) scaled), cx, cy, S per (cycle, marker).
            ax = np.stack([qx, -qy, np.ones(n), np.zeros(n)], axis=1)
            ay = np.stack([qy, qx, np.zeros(n), np.ones(n)], axis=1)
            bx = -(ct * px + st * py) - origin[0]
            by = -(-st * px + ct * py) - origin[1]
            sx = np.stack([-ct, -st], axis=1)
            sy = np.stack([st, -ct], axis=1)
            # Into the view ray's frame (along, across), weighted by the detector's sigmas there.
            phi = np.arctan2(qy, qx)
            cp, sp = np.cos(phi)[:, None], np.sin(phi)[:, None]
            w_along = 1.0 / np.hypot(params.noise_along * dist ** 2, params.noise_floor)
            w_across = 1.0 / np.hypot(params.noise_lateral * dist ** 2, params.noise_floor)
            parts.append(((cp * ax + sp * ay) * w_along[:, None], (cp[:, 0] * bx + sp[:, 0] * by) * w_along,
                          (cp * sx + sp * sy) * w_along[:, None], idx))
            parts.append(((-sp * ax + cp * ay) * w_across[:, None], (-sp[:, 0] * bx + cp[:, 0] * by) * w_across,
                          (-sp * sx + cp * sy) * w_across[:, None], idx))
        total = sum(len(b) for _, b, _, _ in parts)
        A = np.zeros((total, 4 + 2 * columns))
        row = 0
        for a_, b_, s_, idx in parts:
            rows = np.arange(row, row + len(b_))
            A[rows, :4] = a_
            A[rows, 4 + 2 * idx] = s_[:, 0]
            A[rows, 5 + 2 * idx] = s_[:, 1]
            row += len(b_)
        b = np.concatenate([b_ for _, b_, _, _ in parts]) if parts else np.zeros(0)
        # Normal equations on unit-norm columns (a few thousand rows, a few dozen unknowns: much
        # cheaper than an SVD of A, and the scaling keeps the conditioning of A itself).
        norms = np.linalg.norm(A, axis=0)
        if A.shape[0] < A.shape[1] or not np.all(norms > 0):
            raise CalibrationRefused(REFUSE_MOTION)
        scaled = A / norms
        normal = np.einsum("ij,ik->jk", scaled, scaled)     # no BLAS threads: small, often beside other load
        eigenvalues = np.linalg.eigvalsh(normal)
        if eigenvalues[0] < 1e-10 * eigenvalues[-1]:
            raise CalibrationRefused(REFUSE_MOTION)
        solution = np.linalg.solve(normal, np.einsum("ij,i->j", scaled, b)) / norms
        return solution[:4], np.einsum("ij,j->i", A, solution) - b, blocks

    def cost(self, turn_scale: float) -> float:
        return float(np.sum(self.solve(turn_scale)[1] ** 2))

    def best_turn_scale(self, bound: float, around: Optional[float] = None, width: float = 0.004,
                        points: int = 5) -> float:
        """The odometry turn scale of the least cost: a grid of 1 % steps over +-``bound`` (or
        ``points`` over +-``width`` ``around`` a known value), refined by a parabola through the
        best point and its two neighbours."""
        if around is None:
            grid = np.linspace(-bound, bound, int(round(2 * bound / 0.01)) + 1)
        else:
            grid = around + np.linspace(-width, width, points)
        costs = np.array([self.cost(float(g)) for g in grid])
        i = int(np.argmin(costs))
        if i == 0 or i == len(grid) - 1:
            return float(grid[i])
        h = grid[1] - grid[0]
        c0, c1, c2 = costs[i - 1:i + 2]
        curvature = c0 - 2.0 * c1 + c2
        step = 0.5 * h * (c0 - c2) / curvature if curvature > 0 else 0.0
        return float(grid[i] + max(-h, min(h, step)))


def _residual_sigmas(residual: np.ndarray, blocks: Sequence[int]) -> List[np.ndarray]:
    """Per cycle, per sighting: the larger of its two weighted (normalised) residuals."""
    out, row = [], 0
    for n in blocks:
        along, across = residual[row:row + n], residual[row + n:row + 2 * n]
        out.append(np.maximum(np.abs(along), np.abs(across)))
        row += 2 * n
    return out


def _to_estimate(a: np.ndarray) -> Tuple[float, Tuple[float, float], float]:
    """(yaw, shift of the optical centre, scale) of the solution (a1, a2, cx, cy): the sightings
    were taken about the nominal centre, so c is the centre's shift."""
    a1, a2, cx, cy = a
    return math.atan2(a2, a1), (float(cx), float(cy)), math.hypot(a1, a2)


TURN_SCALE_BOUND = 0.05     # 1: odometry's turns searched within +-5 % (a wheel separation that far off)


def estimate_mount(cycles: Sequence[Cycle], params: MountCalibrationParams = MountCalibrationParams()) -> MountEstimate:
    """The mount correction from docked ``cycles``; CalibrationRefused with the reason when they
    are too few, too still, disagree or spread too much."""
    cycles = [c for c in cycles if len(c)]
    if len(cycles) < params.min_cycles:
        raise CalibrationRefused(f"{len(cycles)} docked cycles with markers in view, at least "
                                 f"{params.min_cycles} needed (min_cycles)")
    mounts = {(tuple(np.round(c.base_T_camera.translation, 9)), tuple(np.round(c.base_T_camera.rotation, 9).ravel()))
              for c in cycles if c.base_T_camera is not None}
    if len(mounts) > 1:
        raise CalibrationRefused("the cycles were docked with different camera mounts (URDFs): "
                                 "calibrate from cycles of one mount")
    total = sum(len(c) for c in cycles)
    if total < params.min_frames:
        raise CalibrationRefused(f"{total} marker sightings, at least {params.min_frames} needed (min_frames)")
    turn = max(c.heading_range_deg for c in cycles)
    if turn < params.min_turn_deg:
        raise CalibrationRefused(f"the robot turned at most {turn:.1f} deg with markers in view, "
                                 f"{params.min_turn_deg:g} deg needed: dock from starts off the normal")
    mount = next((c.base_T_camera for c in cycles if c.base_T_camera is not None), None)
    origin = np.asarray(mount.translation[:2] if mount is not None else (0.0, 0.0), dtype=float)
    # Twice: with every sighting, then without the outliers of the first pass; each pass finds
    # odometry's turn scale (a wrong wheel separation turns the whole track and would pass for a
    # mount error) and solves at it.
    everything = _Problem(cycles, origin, params)
    turn_scale = everything.best_turn_scale(TURN_SCALE_BOUND)
    _, residual, blocks = everything.solve(turn_scale)
    # Sigmas as the residuals scatter (their median absolute value, robust), so that a detector
    # noisier or quieter than the model weights the sightings alike and rejects alike.
    sigma = 1.4826 * float(np.median(np.abs(residual))) if residual.size else 1.0
    keep = [w <= params.outlier_sigmas * sigma for w in _residual_sigmas(residual, blocks)]
    rejected = int(sum(int((~k).sum()) for k in keep))
    off = [1.0 - float(kept.mean()) for kept in keep]
    worst = int(np.argmax(off))
    if off[worst] > params.max_outlier_fraction:
        raise CalibrationRefused(f"{cycles[worst].name} disagrees with the other cycles: {100 * off[worst]:.0f} % "
                                 f"of its sightings are more than {params.outlier_sigmas:g} sigma off "
                                 f"(max_outlier_fraction {params.max_outlier_fraction:g}; a station "
                                 "bumped or wheels slipping in it?): leave its log out")
    problem = _Problem(cycles, origin, params, keep)
    turn_scale = problem.best_turn_scale(TURN_SCALE_BOUND, turn_scale)
    a, residual, _ = problem.solve(turn_scale)
    rms = float(np.sqrt(np.mean(residual ** 2) * 2.0)) if residual.size else math.nan
    yaw, shift, scale = _to_estimate(a)
    # Jackknife over the cycles: each left out once, the turn scale found again.
    leave = []
    for k in range(len(cycles)):
        rest = _Problem([c for i, c in enumerate(cycles) if i != k], origin, params,
                        [kp for i, kp in enumerate(keep) if i != k])
        try:
            scale_k = rest.best_turn_scale(TURN_SCALE_BOUND, turn_scale, width=0.002, points=3)
            leave.append(_to_estimate(rest.solve(scale_k)[0]))
        except CalibrationRefused:
            continue
    n = len(leave)
    if n < 2:
        raise CalibrationRefused("the estimate rests on a single cycle's motion: dock from other starts")
    yaws = np.array([wrap_angle(y - yaw) for y, _, _ in leave])
    shifts = np.array([s for _, s, _ in leave])
    spread = lambda v: float(math.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))  # noqa: E731
    estimate = MountEstimate(yaw, shift, scale, turn_scale, spread(yaws),
                             (spread(shifts[:, 0]), spread(shifts[:, 1])),
                             len(cycles), total - rejected, rejected, rms, turn)
    if math.degrees(estimate.yaw_sigma) > params.max_yaw_spread_deg:
        raise CalibrationRefused(f"the yaw spreads {math.degrees(estimate.yaw_sigma):.2f} deg over the cycles, "
                                 f"more than {params.max_yaw_spread_deg:g} (max_yaw_spread_deg): {describe(estimate)}")
    if estimate.shift_sigma[1] > params.max_shift_spread:
        raise CalibrationRefused(f"the sideways shift spreads {1000 * estimate.shift_sigma[1]:.2f} mm over the cycles, "
                                 f"more than {1000 * params.max_shift_spread:g} mm (max_shift_spread): {describe(estimate)}")
    return estimate


def describe(e: MountEstimate) -> str:
    """One line for the operator."""
    return (f"yaw {math.degrees(e.yaw):+.3f} +- {math.degrees(e.yaw_sigma):.3f} deg, sideways (y) "
            f"{1000 * e.shift[1]:+.2f} +- {1000 * e.shift_sigma[1]:.2f} mm, forward (x, not applied) "
            f"{1000 * e.shift[0]:+.2f} +- {1000 * e.shift_sigma[0]:.2f} mm, distance scale {e.scale:.4f}, "
            f"from {e.cycles} cycles, "
            f"{e.sightings} sightings ({e.rejected} outliers left out), widest turn {e.heading_range_deg:.0f} deg, "
            f"odometry turns x {1 + e.turn_scale:.4f}")


# -- the calibrated joint ------------------------------------------------------------------

def rpy_from_rotation(r: np.ndarray) -> Tuple[float, float, float]:
    """URDF roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    if abs(math.cos(pitch)) < 1e-9:
        return 0.0, pitch, math.atan2(-float(r[0, 1]), float(r[1, 1]))
    return (math.atan2(float(r[2, 1]), float(r[2, 2])), pitch, math.atan2(float(r[1, 0]), float(r[0, 0])))


def _joint(root, name: str):
    for joint in root.iter("joint"):
        if joint.get("name") == name:
            return joint
    raise ValueError(f"the URDF has no joint '{name}'")


def joint_origin(urdf_xml: str, joint_name: str) -> Tuple[List[float], List[float]]:
    """(xyz, rpy) of a joint's origin."""
    origin = _joint(ET.fromstring(urdf_xml), joint_name).find("origin")
    xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
    rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    return xyz, rpy


def calibrated_joint(urdf_xml: str, estimate: MountEstimate, base_T_optical: Transform3D,
                     joint_name: str = "camera_joint") -> Dict[str, Any]:
    """The calibration file's content: ``joint_name``'s origin corrected by ``estimate``.

    The joint's parent is base_link (checked): the correction turns the joint by ``yaw`` about
    base_link's z through the optical centre and moves that centre sideways by the shift's y.
    The forward part stays as the URDF says: along the view the detector is at its weakest (a
    millimetre's scatter over ten cycles), and the distance to the face is fixed by contact
    anyway (mating ends on the endstop), so it is reported only."""
    root = ET.fromstring(urdf_xml)
    joint = _joint(root, joint_name)
    parent = joint.find("parent")
    if parent is None or parent.get("link") != "base_link":
        raise ValueError(f"joint '{joint_name}' must have base_link as its parent")
    xyz, rpy = joint_origin(urdf_xml, joint_name)
    r_joint = rotation_from_rpy(*rpy)
    t_joint = np.array(xyz, dtype=float)
    c, s = math.cos(estimate.yaw), math.sin(estimate.yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = np.asarray(base_T_optical.translation, dtype=float)
    shift = np.array([0.0, estimate.shift[1], 0.0])
    new_t = centre + shift + rz @ (t_joint - centre)
    new_rpy = rpy_from_rotation(rz @ r_joint)
    return {"version": FILE_VERSION, "joint": joint_name,
            "xyz": [round(float(v), 6) + 0.0 for v in new_t], "rpy": [round(float(v), 6) + 0.0 for v in new_rpy],
            "nominal": {"xyz": [float(v) for v in xyz], "rpy": [float(v) for v in rpy]},
            "estimate": {"yaw_deg": round(math.degrees(estimate.yaw), 4),
                         "yaw_sigma_deg": round(math.degrees(estimate.yaw_sigma), 4),
                         "shift_m": [round(v, 5) for v in estimate.shift],   # x reported, y applied
                         "shift_sigma_m": [round(v, 5) for v in estimate.shift_sigma],
                         "distance_scale": round(estimate.scale, 5), "cycles": estimate.cycles,
                         "sightings": estimate.sightings, "outliers": estimate.rejected}}


def write_calibration(path: str, content: Mapping[str, Any], note: str = "") -> None:
    import yaml
    with open(path, "w") as f:
        f.write("# Camera mount calibration (leela_docking mount_calibration): camera_joint's origin\n"
                "# measured from docked cycles; nodes/robot_description puts it into the URDF.\n")
        if note:
            f.write(f"# {note}\n")
        yaml.safe_dump({CALIBRATION_KEY: dict(content)}, f, sort_keys=False, default_flow_style=None)


def read_calibration(path: str) -> Dict[str, Any]:
    """A calibration file's content; ValueError naming what is wrong."""
    import yaml
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    content = data.get(CALIBRATION_KEY) if isinstance(data, dict) else None
    if not isinstance(content, dict):
        raise ValueError(f"{path}: no '{CALIBRATION_KEY}' mapping")
    for key in ("joint", "xyz", "rpy", "nominal"):
        if key not in content:
            raise ValueError(f"{path}: '{CALIBRATION_KEY}' lacks '{key}'")
    for key in ("xyz", "rpy"):
        values = content[key]
        if not isinstance(values, list) or len(values) != 3 or \
                not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise ValueError(f"{path}: '{key}' must be three finite numbers, got {values!r}")
    return content


def apply_to_urdf(urdf_xml: str, calibration: Mapping[str, Any], tolerance: float = 1e-6) -> str:
    """``urdf_xml`` with the calibrated joint origin. ValueError when the URDF's joint is not the
    nominal the calibration was measured against (a changed URDF needs a new calibration)."""
    name = calibration["joint"]
    xyz, rpy = joint_origin(urdf_xml, name)
    nominal = calibration["nominal"]
    if not (np.allclose(xyz, nominal["xyz"], atol=tolerance) and np.allclose(rpy, nominal["rpy"], atol=tolerance)):
        raise ValueError(f"joint '{name}' is at xyz {xyz} rpy {rpy} in this URDF, the calibration was "
                         f"measured against xyz {nominal['xyz']} rpy {nominal['rpy']}: calibrate again")
    root = ET.fromstring(urdf_xml)
    joint = _joint(root, name)
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", " ".join(repr(float(v)) for v in calibration["xyz"]))
    origin.set("rpy", " ".join(repr(float(v)) for v in calibration["rpy"]))
    return ET.tostring(root, encoding="unicode")


def calibrate_from_logs(log_paths: Sequence[str], urdf_xml: str,
                        params: MountCalibrationParams = MountCalibrationParams(),
                        joint_name: str = "camera_joint") -> Tuple[Dict[str, Any], MountEstimate]:
    """(calibration file content, estimate) from session logs, for the URDF the robot runs.
    CalibrationRefused when the cycles do not support it or were logged with another mount than
    ``urdf_xml``'s; ValueError for an unreadable log or URDF."""
    from ..core.robot_model import robot_geometry_from_urdf
    base_T_optical = robot_geometry_from_urdf(urdf_xml).base_T_camera
    cycles = cycles_from_log_files(log_paths, params)
    for cycle in cycles:
        told = cycle.base_T_camera
        if told is not None and not (np.allclose(told.translation, base_T_optical.translation, atol=1e-6)
                                     and np.allclose(told.rotation, base_T_optical.rotation, atol=1e-6)):
            raise CalibrationRefused(f"{cycle.name} was docked with another camera mount than this URDF's "
                                     f"(optical frame at {np.round(told.translation, 4).tolist()}, the URDF's at "
                                     f"{np.round(base_T_optical.translation, 4).tolist()}): give the URDF it ran with")
    estimate = estimate_mount(cycles, params)
    return calibrated_joint(urdf_xml, estimate, base_T_optical, joint_name), estimate
