"""The measurements of the accuracy analysis on rendered images (thesis 6.1.5, 6.2.2, 6.2.3).

Every image comes from the simulator's renderer (sim/render: noise, exposure, vignetting,
motion blur), every detection from the real detector (camera.detector.MarkerDetector), run on
each frame twice:

- **single**: a detector that knows only the station's centre marker (its own IPPE_SQUARE pose,
  ambiguity gate and tracking) - the thesis' one-marker measurement;
- **fusion**: the detector with the whole station (the node's configuration): the joint IPPE pose
  over every station marker in view, its single-marker fallback when only one is.

Frames of one measurement point form a sequence at the webcam's 14 Hz (the detectors track
between them, as the node does, thesis' "100 detections per reference point"); the detectors are
reset between points. Each frame's true pose gets a small random placement jitter.

Counted per frame:
- ``single_detected``: the centre marker was found and decoded, whole in the image (posed or
  dropped by the ambiguity gate: the thesis' "detection");
- ``single_posed``: ... and a pose was output;
- ``two_detected``: the fusion detector found and decoded >= 2 station markers (posed or not);
- ``fusion_posed``: the fusion detector output a station pose; ``joint``: a joint one (>= 2 markers).
"""
from __future__ import annotations

import math
import time
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

import cv2
import numpy as np

from ..camera.detector import DetectorParams, MarkerDetector
from ..camera.model import CameraModel
from ..core.geometry import Transform3D
from ..sim.render.params import RenderParams
from ..sim.render.renderer import CameraRenderer
from ..core.station import Station, StationDatabase
from . import scene, stats
from .thesis import FRAME_RATE

DICTIONARY = "DICT_APRILTAG_36h11"
# Rejection reasons of the single detector that still mean "the centre marker was detected".
_DETECTED_BUT_UNPOSED = ("ambiguous", "pose_failed")


class Observation(NamedTuple):
    """One frame: the truth and what each detector made of it."""

    truth: Transform3D                 # camera_T_station
    distance: float                    # m, camera to the centre marker's centre (true)
    single_detected: bool
    single_pose: Optional[Transform3D]
    fusion_pose: Optional[Transform3D]
    joint: bool
    markers_seen: int                  # station markers the fusion detector posed
    markers_detected: int              # ... found and decoded (posed or dropped as ambiguous)
    single_ms: float                   # detection + pose time of each detector (ms)
    fusion_ms: float

    @property
    def single_posed(self) -> bool:
        return self.single_pose is not None

    @property
    def fusion_posed(self) -> bool:
        return self.fusion_pose is not None

    @property
    def two_detected(self) -> bool:
        return self.markers_detected >= 2


class DetectorPair:
    """The two detectors of the analysis for one station (see the module docstring)."""

    def __init__(self, station: Station, camera: CameraModel, detector_params: Optional[DetectorParams] = None):
        import dataclasses
        self.station = station
        self.camera = camera
        dp = detector_params if detector_params is not None else DetectorParams()
        dp = dataclasses.replace(dp, dictionary=dp.dictionary or getattr(station, "dictionary", DICTIONARY))
        self.params = dp
        self.fusion = MarkerDetector(StationDatabase([station]), dp)
        self.single = MarkerDetector(StationDatabase([scene.centre_only(station)]), dp)
        self.frames = 0
        c = station.centre_marker
        self.centre = (0.0, c.y, c.z)

    def reset(self) -> None:
        self.single.reset()
        self.fusion.reset()

    def observe(self, gray: np.ndarray, truth: Transform3D, stamp: float) -> Observation:
        """Both detectors on one grey frame whose true camera_T_station is ``truth``."""
        t0 = time.perf_counter()
        s = self.single.process(gray, self.camera, stamp)
        t1 = time.perf_counter()
        f = self.fusion.process(gray, self.camera, stamp)
        t2 = time.perf_counter()
        self.frames += 1
        single_pose = s.stations[0].camera_T_station if s.stations else None
        detected = single_pose is not None or any(r in s.rejected for r in _DETECTED_BUT_UNPOSED)
        fusion = f.stations[0] if f.stations else None
        return Observation(truth, stats.point_distance(truth, self.centre), bool(detected), single_pose,
                           fusion.camera_T_station if fusion is not None else None,
                           bool(fusion is not None and fusion.joint), len(f.markers),
                           len(f.markers) + sum(f.rejected.get(r, 0) for r in _DETECTED_BUT_UNPOSED),
                           1e3 * (t1 - t0), 1e3 * (t2 - t1))


class Harness:
    """The renderer and the two detectors for one station layout (see the module docstring)."""

    def __init__(self, station: Station, camera: CameraModel, render_params: Optional[RenderParams] = None,
                 detector_params: Optional[DetectorParams] = None, frame_rate: float = FRAME_RATE):
        import dataclasses
        at_origin = scene.at_origin(station)
        # A face wide enough for the scaled layouts (quiet zones stay on it).
        span = max(abs(m.y) for m in at_origin.markers) + at_origin.marker_size
        self.station = dataclasses.replace(at_origin, face_width=max(at_origin.face_width, 2.0 * span + 0.04))
        rp = render_params if render_params is not None else RenderParams()
        rp = dataclasses.replace(rp, dictionary=rp.dictionary or getattr(station, "dictionary", DICTIONARY))
        dp = detector_params if detector_params is not None else DetectorParams()
        dp = dataclasses.replace(dp, dictionary=dp.dictionary or rp.dictionary)
        self.camera = camera
        self.renderer = CameraRenderer(camera, [self.station], rp)
        self.pair = DetectorPair(self.station, self.camera, dp)
        self.centre = self.pair.centre
        self.period = 1.0 / frame_rate
        self.render_s = 0.0

    @property
    def frames(self) -> int:
        return self.pair.frames

    def reset(self) -> None:
        self.pair.reset()

    def render(self, station_T_camera: Transform3D, previous: Optional[Transform3D] = None) -> np.ndarray:
        """The grey frame seen from ``station_T_camera`` (``previous``: the pose one exposure
        earlier, for motion blur)."""
        t0 = time.perf_counter()
        img = self.renderer.render(station_T_camera, previous)
        self.render_s += time.perf_counter() - t0
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)

    def observe(self, gray: np.ndarray, truth: Transform3D, stamp: float) -> Observation:
        return self.pair.observe(gray, truth, stamp)

    def sequence(self, poses: Sequence[Transform3D], previous: Optional[Sequence[Optional[Transform3D]]] = None,
                 reset: bool = True) -> List[Observation]:
        """Render and detect the frames seen from ``poses`` (station_T_camera) one period apart."""
        if reset:
            self.reset()
        out = []
        for k, pose in enumerate(poses):
            prev = previous[k] if previous is not None else None
            out.append(self.observe(self.render(pose, prev), pose.inverse(), k * self.period))
        return out

    def static(self, distance: float, frames: int, rng: np.random.Generator, bearing_deg: float = 0.0,
               jitter: float = 0.003, jitter_yaw_deg: float = 1.0) -> List[Observation]:
        """``frames`` frames of a (jittered) static camera ``distance`` m straight in front."""
        poses = [scene.camera_view(self.station, distance, bearing_deg, jitter=jitter,
                                   jitter_yaw_deg=jitter_yaw_deg, rng=rng) for _ in range(frames)]
        return self.sequence(poses)


# --------------------------------------------------------------------------------------------
# Rates and errors of a set of observations
# --------------------------------------------------------------------------------------------

CRITERIA = stats.CRITERIA


def rates(obs: Sequence[Observation]) -> Dict[str, float]:
    return {c: stats.rate(getattr(o, c) for o in obs) for c in CRITERIA}


def errors(obs: Sequence[Observation], which: str, centre) -> List[stats.PoseError]:
    """The pose errors (at the centre marker) of the frames where ``which`` ("single" or
    "fusion") output a pose."""
    out = []
    for o in obs:
        pose = o.single_pose if which == "single" else o.fusion_pose
        if pose is not None:
            out.append(stats.pose_error(pose, o.truth, centre))
    return out


# --------------------------------------------------------------------------------------------
# Table 6.3: detection range per marker size
# --------------------------------------------------------------------------------------------

class RangeResult(NamedTuple):
    marker_size: float                                # m
    thresholds: Dict[str, stats.Threshold]            # "<criterion>@<level>:<near|far>" -> result
    probes: Dict[float, Dict[str, float]]             # distance -> rates there
    frames: int                                       # frames per probe


# (criterion, level, end) measured for Table 6.3.
RANGE_SEARCHES = (("single_detected", 0.9, "near"), ("single_detected", 0.9, "far"),
                  ("single_detected", 0.5, "far"), ("two_detected", 0.9, "near"),
                  ("two_detected", 0.9, "far"), ("fusion_posed", 0.9, "far"))


def range_key(criterion: str, level: float, end: str) -> str:
    return f"{criterion}@{int(round(level * 100))}:{end}"


def detection_range(harness: Harness, frames: int, rng: np.random.Generator, iterations: int = 6,
                    searches=RANGE_SEARCHES, near: Tuple[float, float] = (1.0, 8.0),
                    far: Tuple[float, float] = (20.0, 120.0)) -> RangeResult:
    """d_min and d_max of each (criterion, level, end) in ``searches`` by bisection
    (stats.find_threshold) on the detection rate over ``frames`` straight-on frames per probe.
    ``near`` and ``far``: the brackets in marker sides (d / h). Probes are shared between the
    searches (one probe measures every criterion)."""
    h = harness.station.marker_size
    cache: Dict[float, Dict[str, float]] = {}

    def rates_at(d):
        key = round(d, 5)
        if key not in cache:
            cache[key] = rates(harness.static(d, frames, rng))
        return cache[key]

    out = {}
    for criterion, level, end in searches:
        lo, hi = (near if end == "near" else far)
        out[range_key(criterion, level, end)] = stats.find_threshold(
            lambda d: rates_at(d)[criterion], lo * h, hi * h, level, end == "near", iterations)
    return RangeResult(h, out, dict(sorted(cache.items())), frames)


# --------------------------------------------------------------------------------------------
# Figs 6.7 and 6.8: distance and angle error against distance
# --------------------------------------------------------------------------------------------

class DistancePoint(NamedTuple):
    distance: float                                  # m, reference distance
    rates: Dict[str, float]
    single: List[stats.PoseError]
    fusion: List[stats.PoseError]
    joint_fraction: float                            # of the fusion poses, the joint ones
    single_ms: float                                 # median detection + pose time (ms)
    fusion_ms: float


def distance_point(distance: float, obs: Sequence[Observation], centre) -> DistancePoint:
    """The statistics of the observations ``obs`` made at one reference ``distance`` (m)."""
    fused = [o for o in obs if o.fusion_posed]
    return DistancePoint(distance, rates(obs), errors(obs, "single", centre), errors(obs, "fusion", centre),
                         stats.rate(o.joint for o in fused),
                         float(np.median([o.single_ms for o in obs])) if obs else float("nan"),
                         float(np.median([o.fusion_ms for o in obs])) if obs else float("nan"))


def distance_sweep(harness: Harness, distances: Sequence[float], frames: int, rng: np.random.Generator,
                   bearing_deg: float = 0.0, progress: Optional[Callable[[str], None]] = None) -> List[DistancePoint]:
    """``frames`` frames at each distance (m), straight on (thesis: alpha = beta = 0)."""
    out = []
    for d in distances:
        out.append(distance_point(d, harness.static(d, frames, rng, bearing_deg), harness.centre))
        if progress:
            p = out[-1]
            s, f = stats.summary(e.distance_error for e in p.single), stats.summary(e.distance_error for e in p.fusion)
            progress(f"  d={d:.2f} m: single posed {p.rates['single_posed']:.0%} dist err {1e3 * s['mean']:+.1f} mm, "
                     f"fusion posed {p.rates['fusion_posed']:.0%} dist err {1e3 * f['mean']:+.1f} mm")
    return out


# --------------------------------------------------------------------------------------------
# Fig 6.10: detection rate against the camera's angular speed (motion blur)
# --------------------------------------------------------------------------------------------

class SpeedPoint(NamedTuple):
    speed: float                                     # rad/s
    distance: float                                  # m
    rates: Dict[str, float]
    blur_px: float                                   # median motion blur length (px)
    fusion: List[stats.PoseError]


def speed_sweep(harness: Harness, speeds: Sequence[float], distance: float, frames: int,
                rng: np.random.Generator, amplitude_deg: float = 12.0) -> List[SpeedPoint]:
    """At each angular speed (rad/s): ``frames`` frames at 14 Hz of a camera ``distance`` m in
    front turning back and forth about its vertical axis between +-``amplitude_deg`` at that
    constant speed (markers always in view, as in the thesis' Fig 6.9 fixture); each frame blurred
    over the renderer's exposure time. Speed 0: the camera stands still at a random angle in that
    range (placement jitter only)."""
    exposure = harness.renderer.params.exposure_time
    amplitude = math.radians(amplitude_deg)
    out = []
    for w in speeds:
        base = scene.camera_view(harness.station, distance)
        phase = float(rng.uniform())
        still = float(rng.uniform(-amplitude, amplitude))      # w = 0: a camera standing still there
        poses, previous, blur = [], [], []
        for k in range(frames):
            t = k * harness.period
            jitter = scene.camera_view(harness.station, distance, jitter=0.003, rng=rng).translation
            if w > 0:
                angle, direction = scene.triangle_wave(t, w, amplitude, phase)
            else:
                angle, direction = still, 1
            pose = scene.turned(base, angle)
            pose = Transform3D(pose.rotation, jitter)
            prev = scene.turned(pose, -direction * w * exposure) if w > 0 else None
            poses.append(pose)
            previous.append(prev)
            mx, my = harness.renderer.image_motion(pose, prev)
            blur.append(math.hypot(mx, my))
        obs = harness.sequence(poses, previous)
        out.append(SpeedPoint(w, distance, rates(obs), float(np.median(blur)), errors(obs, "fusion", harness.centre)))
    return out
