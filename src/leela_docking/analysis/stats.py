"""Errors, summary statistics and the threshold search of the accuracy analysis (numpy only).

Frames: ``camera_T_station`` is the station frame (station.py: x out of the face, z up) in the
camera optical frame (REP-103: z forward, x right, y down), metres.
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Iterable, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..core.geometry import Transform3D, wrap_angle


# What is counted per frame (sweeps.Observation's flags; defined there).
CRITERIA = ("single_detected", "single_posed", "two_detected", "fusion_posed", "joint")


def station_heading(camera_T_station: Transform3D) -> float:
    """The station's yaw as the camera sees it (rad): the angle, in the camera's horizontal
    plane (optical x-z), between the face normal and the ray back to the camera; 0 when the
    camera looks straight at the face, positive when the face turns to the camera's right.
    Thesis Fig 6.8's angle alpha for a level camera."""
    n = np.asarray(camera_T_station.rotation)[:, 0]      # station x (face normal), camera frame
    return math.atan2(float(n[0]), float(-n[2]))


def point_distance(camera_T_station: Transform3D, station_point: Sequence[float]) -> float:
    """Euclidean distance (m) from the camera to a point given in the station frame."""
    return float(np.linalg.norm(camera_T_station.apply(station_point)))


class PoseError(NamedTuple):
    """One estimate against the truth (thesis 6.2.2: distance to the marker, its angle)."""

    distance_error: float      # m, |estimated camera->point| - |true camera->point| (signed)
    yaw_error_deg: float       # deg, station_heading(estimate) - station_heading(truth), wrapped
    position_error: float      # m, |estimated - true| of the point in the camera frame
    rotation_error_deg: float  # deg, angle of the rotation between the two (all three axes)


def pose_error(estimate: Transform3D, truth: Transform3D,
               station_point: Sequence[float] = (0.0, 0.0, 0.0)) -> PoseError:
    """Errors of ``estimate`` (camera_T_station) against ``truth`` at ``station_point`` (the
    reference point of the distance: the centre marker's centre)."""
    e, t = estimate.apply(station_point), truth.apply(station_point)
    r = np.asarray(estimate.rotation).T @ np.asarray(truth.rotation)
    # The angle from both its cosine (trace) and its sine (skew part): acos of the cosine alone
    # loses precision near 0 (one rounding step of the trace reads as ~1e-6 deg).
    cos_angle = (float(np.trace(r)) - 1.0) / 2.0
    sin_angle = float(np.linalg.norm((r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]))) / 2.0
    return PoseError(float(np.linalg.norm(e) - np.linalg.norm(t)),
                     math.degrees(wrap_angle(station_heading(estimate) - station_heading(truth))),
                     float(np.linalg.norm(e - t)), math.degrees(math.atan2(sin_angle, cos_angle)))


def summary(values: Iterable[float]) -> Dict[str, float]:
    """n, mean, std (ddof 0), median, mean |x|, median |x|, 95th percentile of |x|, max |x| of
    the finite values; nan (n = 0) when there are none."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        nan = float("nan")
        return {"n": 0, "mean": nan, "std": nan, "median": nan, "mean_abs": nan,
                "median_abs": nan, "p95_abs": nan, "max_abs": nan}
    a = np.abs(v)
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std()),
            "median": float(np.median(v)), "mean_abs": float(a.mean()),
            "median_abs": float(np.median(a)), "p95_abs": float(np.percentile(a, 95)),
            "max_abs": float(a.max())}


def rate(flags: Iterable[bool]) -> float:
    """Fraction of true flags (nan for none)."""
    f = [bool(x) for x in flags]
    return float(sum(f)) / len(f) if f else float("nan")


class Threshold(NamedTuple):
    """Where a detection rate crosses ``level`` (see ``find_threshold``)."""

    value: float                              # m, the distance found (nan: none in the bracket)
    bound: str                                # "=": found; "<=": already met at lo; ">=": still at hi; "none"
    bracket: Tuple[float, float]              # m, the last bracket (pass and fail ends, sorted)
    probes: Tuple[Tuple[float, float], ...]   # (distance, rate) of every evaluation, in order


def find_threshold(rate_at: Callable[[float], float], lo: float, hi: float, level: float,
                   increasing: bool, iterations: int = 6) -> Threshold:
    """The distance where ``rate_at(d)`` crosses ``level`` between ``lo`` < ``hi`` (m), by
    bisection in log(distance) (the rate is assumed monotonic there).

    ``increasing`` (the near end, d_min): the rate rises with distance; the result is the
    smallest probed distance with rate >= level. Else (the far end, d_max): the largest probed
    distance with rate >= level. ``iterations`` halvings of the bracket's log ratio follow the two
    end probes. When the criterion already holds at the near bracket end (increasing) or still
    holds at the far end (decreasing), that end is returned with bound "<=" or ">="; when it holds
    at neither end, nan with bound "none".
    """
    if not (0 < lo < hi):
        raise ValueError(f"need 0 < lo < hi, got {lo}, {hi}")
    probes: List[Tuple[float, float]] = []

    def ok(d):
        r = float(rate_at(d))
        probes.append((d, r))
        return r >= level

    ok_lo, ok_hi = ok(lo), ok(hi)
    if increasing:
        if ok_lo:
            return Threshold(lo, "<=", (lo, lo), tuple(probes))
        if not ok_hi:
            return Threshold(float("nan"), "none", (lo, hi), tuple(probes))
        fail, good = lo, hi
    else:
        if ok_hi:
            return Threshold(hi, ">=", (hi, hi), tuple(probes))
        if not ok_lo:
            return Threshold(float("nan"), "none", (lo, hi), tuple(probes))
        good, fail = lo, hi
    for _ in range(int(iterations)):
        mid = math.sqrt(fail * good)
        if ok(mid):
            good = mid
        else:
            fail = mid
    return Threshold(good, "=", (min(good, fail), max(good, fail)), tuple(probes))


def crossing(xs: Sequence[float], ys: Sequence[float], level: float) -> Optional[float]:
    """The first x where the piecewise linear curve (xs ascending) crosses ``level`` (from
    either side); None when it does not."""
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if not (math.isfinite(y0) and math.isfinite(y1)):
            continue
        if (y0 - level) * (y1 - level) <= 0 and y0 != y1:
            return float(x0 + (level - y0) * (x1 - x0) / (y1 - y0))
    return None
