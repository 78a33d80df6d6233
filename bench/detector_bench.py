"""bench/detector's measurement (run it through ``bash bench/detector``; see that file).

Frames: ``--sequences`` drive-ins rendered by the simulator's camera (sim/render, the
defaults of config/camera_renderer.yaml, config/camera_info.yaml: 1280x720 with distortion,
noise, vignetting, motion blur over the 20 ms exposure), each a level camera driving at
``--speed`` m/s at 14 Hz from 1.0 m to 0.3 m in front of the station's centre marker, starting
at a bearing of up to +-25 deg off the face normal that shrinks to 0 on the way in (as the
guidance converges), heading wobbling +-3 deg around the centre marker. Markers: the station of
config/stations.yaml (three 50 mm DICT_APRILTAG_36h11 markers, drawn with OpenCV's bits).

Detectors, each on the same grey frames, one OpenCV thread, timed per frame (detection + pose):

- ours, tracking: MarkerDetector with config/marker_detector.yaml's defaults, frames in order
  (ROI search around the last detection, a full search every 15 frames) - how the node runs it;
- ours, full search: the same with full_search_period = 1 (a full-frame search every frame; its
  coarse half-resolution pass first, as always);
- AprilTag 3 (pupil-apriltags, the library's recommended settings: nthreads 1, quad_sigma 0,
  refine_edges 1, decode_sharpening 0.25) at quad_decimate 2.0 (its fast default) and 1.0, on the
  whole frame every frame. Its corners (less 0.5 px: the library's pixel centres are at +0.5;
  reordered to OpenCV's corner order, checked against the renderer's true corners on the first
  frame) go through the SAME station pipeline as ours: border filter, per-marker IPPE_SQUARE,
  joint IPPE over all markers, ambiguity gate, reference from the previous frame.

Accuracy: of the station pose each outputs (joint when >= 2 markers), against the truth: |yaw
error| (the station's heading seen by the camera) and the position error of the centre marker's
centre (mm); medians over the frames with a pose.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Dict, List

import numpy as np

import cv2
from leela_docking.analysis import scene, stats
from leela_docking.camera.detector import DetectorParams, MarkerDetector
from leela_docking.camera.model import CameraModel
from leela_docking.sim.render.params import RenderParams
from leela_docking.sim.render.renderer import CameraRenderer
from leela_docking.core.station import StationDatabase

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
RATE = 14.0
DICTIONARY = "DICT_APRILTAG_36h11"
SHORT = {"ours, tracking": "ours/track", "ours, full search": "ours/full",
         "AprilTag 3, decimate 2": "apriltag/d2", "AprilTag 3, decimate 1": "apriltag/d1"}


class AprilTagDetector(MarkerDetector):
    """MarkerDetector whose quad detection is the AprilTag library's, on the whole frame every
    frame (full_search_period 1, no downscaled pass): the rest of the pipeline is ours."""

    def __init__(self, stations, params: DetectorParams, quad_decimate: float):
        import dataclasses
        import pupil_apriltags
        super().__init__(stations, dataclasses.replace(params, full_search_period=1, full_search_downscale=1.0))
        self.tags = pupil_apriltags.Detector(families="tag36h11", nthreads=1, quad_decimate=quad_decimate,
                                             quad_sigma=0.0, refine_edges=1, decode_sharpening=0.25, debug=0)
        self.order = [1, 0, 3, 2]     # library corner k -> OpenCV corner order (checked in main)
        self.detect_s = 0.0

    def close(self) -> None:
        """Free the library's detector, then its tag family (idempotent).

        pupil-apriltags' Detector.__del__ (1.0.4.post11) frees them the other way round: the
        family first, then apriltag_detector_destroy, whose quick_decode_uninit reads and writes
        (fam->impl = NULL) the freed family - a use-after-free (valgrind: invalid read/write of
        size 8 inside the freed 72-byte apriltag_family) that corrupts the heap, so the process
        died at exit with SIGSEGV or "malloc(): mismatching next->prev_size" after printing its
        RESULT. Freed here in the library's own order, then marked freed for __del__."""
        tags, self.tags = self.tags, None
        if tags is None or tags.tag_detector_ptr is None:
            return
        tags.libc.apriltag_detector_destroy.restype = None
        tags.libc.apriltag_detector_destroy(tags.tag_detector_ptr)
        for family, pointer in tags.tag_families.items():
            destroy = getattr(tags.libc, family + "_destroy")
            destroy.restype = None
            destroy(pointer)
        tags.tag_families = {}
        tags.tag_detector_ptr = None

    def __del__(self):
        self.close()

    def raw(self, gray):
        """(ids, corners (4, 2), OpenCV pixel convention, library order) of every tag."""
        found = self.tags.detect(gray)
        return [int(d.tag_id) for d in found], [np.asarray(d.corners, np.float64) - 0.5 for d in found]

    def _detect(self, gray, x0=0, y0=0, detector=None):
        t0 = time.perf_counter()
        ids, corners = self.raw(np.ascontiguousarray(gray))
        self.detect_s += time.perf_counter() - t0
        return ids, [c[self.order] + (x0, y0) for c in corners]


def drive_in(station, bearing0_deg: float, speed: float, wobble_phase: float, d0=1.0, d1=0.3):
    """station_T_camera poses (and the poses one exposure earlier are made by the caller)."""
    n = int(round((d0 - d1) / speed * RATE)) + 1
    out = []
    for k in range(n):
        d = d0 - (d0 - d1) * k / (n - 1)
        f = (d - d1) / (d0 - d1)                       # 1 at the start, 0 at the end
        out.append(scene.camera_view(station, d, bearing0_deg * f,
                                     3.0 * math.sin(2 * math.pi * (k / RATE) / 2.5 + wobble_phase)))
    return out


def interpolate(a, b, u):
    """A pose between a (u=0) and b (u=1): translation linear, rotation about the vertical."""
    ya = math.atan2(a.rotation[1, 2], a.rotation[0, 2])
    yb = math.atan2(b.rotation[1, 2], b.rotation[0, 2])
    dy = (yb - ya + math.pi) % (2 * math.pi) - math.pi
    heading = ya + u * dy
    return scene.level_camera(a.translation + u * (b.translation - a.translation), heading)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bash bench/detector", description="marker detector vs AprilTag 3")
    ap.add_argument("--sequences", type=int, default=6, help="drive-ins (default %(default)s)")
    ap.add_argument("--speed", type=float, default=0.2, help="drive-in speed, m/s (default %(default)s)")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    rng = np.random.default_rng(args.seed)

    db = StationDatabase.from_yaml_file(os.path.join(REPO, "config", "stations.yaml"))
    station = scene.at_origin(db.stations[0])
    stations = StationDatabase([station])
    camera = CameraModel.from_yaml_file(os.path.join(REPO, "config", "camera_info.yaml"))
    renderer = CameraRenderer(camera, [station], RenderParams(dictionary=DICTIONARY))
    params = DetectorParams(dictionary=DICTIONARY)
    import dataclasses
    detectors = {
        "ours, tracking": MarkerDetector(stations, params),
        "ours, full search": MarkerDetector(stations, dataclasses.replace(params, full_search_period=1)),
        "AprilTag 3, decimate 2": AprilTagDetector(stations, params, 2.0),
        "AprilTag 3, decimate 1": AprilTagDetector(stations, params, 1.0),
    }
    try:
        return measure(args, rng, station, camera, renderer, detectors)
    finally:
        for det in detectors.values():
            if isinstance(det, AprilTagDetector):
                det.close()


def measure(args, rng, station, camera, renderer, detectors) -> int:
    """Renders the drive-ins, runs every detector on them and prints the table and RESULT."""
    times: Dict[str, List[float]] = {k: [] for k in detectors}
    det_times: Dict[str, List[float]] = {k: [] for k in detectors}
    yaw: Dict[str, List[float]] = {k: [] for k in detectors}
    pos: Dict[str, List[float]] = {k: [] for k in detectors}
    posed: Dict[str, List[bool]] = {k: [] for k in detectors}
    joint: Dict[str, List[bool]] = {k: [] for k in detectors}
    centre = (0.0, station.centre_marker.y, station.centre_marker.z)
    exposure = renderer.params.exposure_time
    checked = False
    frames = 0
    print(f"bench/detector: {args.sequences} drive-ins 1.0 -> 0.3 m at {args.speed} m/s, 14 Hz, "
          f"1280x720, one thread (OpenCV {cv2.__version__})", flush=True)
    for s in range(args.sequences):
        bearing = float(rng.uniform(-25, 25))
        poses = drive_in(station, bearing, args.speed, float(rng.uniform(0, 2 * math.pi)))
        grays = []
        for k, pose in enumerate(poses):
            prev = interpolate(poses[k - 1], pose, 1.0 - exposure * RATE) if k else None
            grays.append(cv2.cvtColor(renderer.render(pose, prev), cv2.COLOR_BGR2GRAY))
        if not checked:
            checked = True
            truth = renderer.marker_corners(poses[-1])
            at = detectors["AprilTag 3, decimate 2"]
            ids, corners = at.raw(grays[-1])
            for i, c in zip(ids, corners):
                if i in truth:
                    err = float(np.abs(c[at.order] - truth[i]).max())
                    if err > 2.0:
                        print(f"bench: AprilTag corner order check FAILED for id {i}: {err:.1f} px", file=sys.stderr)
                        return 1
            print(f"  corner order check: AprilTag ids {sorted(ids)} = rendered ids {sorted(truth)}, "
                  f"library corners [1, 0, 3, 2] = OpenCV order (less 0.5 px) within 2 px", flush=True)
        for name, det in detectors.items():
            det.reset()
            for k, (pose, gray) in enumerate(zip(poses, grays)):
                d0 = getattr(det, "detect_s", 0.0)
                t0 = time.perf_counter()
                res = det.process(gray, camera, k / RATE)
                times[name].append(1e3 * (time.perf_counter() - t0))
                det_times[name].append(1e3 * (getattr(det, "detect_s", 0.0) - d0))
                st = res.stations[0] if res.stations else None
                posed[name].append(st is not None)
                joint[name].append(bool(st is not None and st.joint))
                if st is not None:
                    e = stats.pose_error(st.camera_T_station, pose.inverse(), centre)
                    yaw[name].append(abs(e.yaw_error_deg))
                    pos[name].append(1e3 * e.position_error)
        frames += len(poses)
        print(f"  drive-in {s + 1}/{args.sequences}: bearing {bearing:+.0f} deg, {len(poses)} frames; "
              + ", ".join(f"{SHORT[n]} {np.median(times[n][-len(poses):]):.1f} ms" for n in detectors), flush=True)

    def med(v):
        return float(np.median(v)) if v else float("nan")

    print(f"\n{frames} frames, distances 0.3-1.0 m; times: median (p90) per frame, one core")
    print(f"{'detector':26s} {'time ms':>14s} {'detect-only ms':>15s} {'pose out %':>10s} {'joint %':>8s} "
          f"{'|yaw err| deg':>14s} {'pos err mm':>11s}")
    for name in detectors:
        dt = f"{med(det_times[name]):15.2f}" if any(det_times[name]) else f"{'-':>15s}"
        print(f"{name:26s} {med(times[name]):7.2f} ({np.percentile(times[name], 90):5.1f}) "
              f"{dt} {100 * stats.rate(posed[name]):10.1f} "
              f"{100 * stats.rate(joint[name]):8.1f} {med(yaw[name]):14.3f} {med(pos[name]):11.2f}")
    ours, at2, at1 = "ours, tracking", "AprilTag 3, decimate 2", "AprilTag 3, decimate 1"
    speedup = med(times[at2]) / med(times[ours])
    speedup_full = med(times[at2]) / med(times["ours, full search"])
    worse = [what for what, bad in (("yaw", med(yaw[ours]) > med(yaw[at2])), ("position", med(pos[ours]) > med(pos[at2])),
                                    ("pose output", stats.rate(posed[ours]) < stats.rate(posed[at2]))) if bad]
    no_worse = not worse
    print(f"\nspeed-up vs AprilTag 3 (decimate 2): tracking {speedup:.1f}x, full search {speedup_full:.1f}x; "
          f"vs decimate 1: tracking {med(times[at1]) / med(times[ours]):.1f}x")
    print(f"target (>= 3x faster than AprilTag 3 at no worse accuracy within 1 m): "
          f"{'MET' if speedup >= 3.0 and no_worse else 'NOT MET'} (speed-up {speedup:.1f}x; accuracy "
          + ("no worse than decimate 2 in yaw, position and pose output" if no_worse
             else "WORSE than decimate 2 in " + ", ".join(worse)) + ")")
    print(f"RESULT ours_ms={med(times[ours]):.2f} apriltag_ms={med(times[at2]):.2f} speedup={speedup:.1f} "
          f"ours_yaw_deg={med(yaw[ours]):.3f} apriltag_yaw_deg={med(yaw[at2]):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
