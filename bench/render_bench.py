"""bench/render's measurement (run it through ``bash bench/render``; see that file).

The camera path, 14 Hz, a level camera at the markers' height in front of the station of
config/stations.yaml (at its map pose; config/camera_info.yaml, config/camera_renderer.yaml's
render defaults: 1280x720, lens distortion, noise, vignetting, 20 ms motion blur):

1. search: 1.5 m from the centre marker, 20 deg off the face normal, looking 40 deg away from
   it and turning toward it at 0.15 rad/s (docking.yaml's search_angular_speed) until facing it;
2. approach: from 1.5 m to 0.2 m at ``--speed`` (docking.yaml's cruise_speed, 0.1 m/s), the
   bearing shrinking to 0 as the guidance converges, the heading swaying +-4 deg (3 s period).

Cameras (RenderedCamera), each on every frame, interleaved so that the machine's load falls on
all alike, one OpenCV thread:

- fast: grey frames, only the region the detector searches (a whole frame when it searches the
  whole frame: every 15th frame, or when nothing is tracked; none when no marker can be seen);
- whole grey: the same grey frames rendered whole (the fast path's exactness reference);
- nodes: BGR frames as camera_renderer renders them (bgr8) made grey as marker_detector does
  (``image_to_gray``): the ROS simulation's images, the "before" way of the rendered camera;
- nodes, other noise: the same with another noise seed (how far two noise draws of the same
  frame move the detections: the tolerance of the fast path against the nodes' images).

Time per frame: wall time of rendering and of detection (RenderedCamera.last_timing). The path
runs ``--repeats`` times (fresh runs, the same seeds, so the same frames: checked); a frame's
time is its least over the repeats (the run least disturbed by other processes on the machine;
the plain medians over all repeats are printed too). Real-time factor at 14 Hz: the frame
period (71.4 ms) over the mean of render + detect per frame.

Checks (exit 1 when one fails):

- fast = whole grey: the same markers and bit-identical poses in every frame (the region's
  pixels are the whole frame's);
- fast vs nodes: the grey frames differ from the nodes' only by the noise draw (and rounding),
  so their detections may differ as much as two noise draws of the nodes' own frames do: the
  marker ids agree in at least as many frames (less 2 points), and the 95th percentiles of the
  pose differences (position mm, rotation deg) are within 1.5x those of nodes vs nodes-other
  (+0.2 mm, +0.05 deg for sampling).
Accuracy against the truth (median errors of the published camera_T_marker) is printed for each.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Dict, List, Tuple

import numpy as np

import cv2
from leela_docking.analysis import scene
from leela_docking.core.geometry import Transform3D
from leela_docking.camera.detector import set_threads
from leela_docking.camera.model import CameraModel
from leela_docking.camera.pnp import rotation_angle
from leela_docking.sim.fake_marker import map_T_marker, map_T_station3d
from leela_docking.sim.render.params import RenderParams
from leela_docking.sim.rendered_camera import RenderedCamera
from leela_docking.core.station import StationDatabase

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
RATE = 14.0                 # Hz, camera_renderer's rate
PERIOD_MS = 1000.0 / RATE
SEARCH_SPEED = 0.15         # rad/s
CAMERAS = ("fast", "whole grey", "nodes", "nodes, other noise")
MODES = {"fast": "fast", "whole grey": "gray", "nodes": "bgr", "nodes, other noise": "bgr"}
PHASES = (("search, 1.5 m", None, None), ("approach 1.5-1.0 m", 1.0, 1.5), ("approach 1.0-0.6 m", 0.6, 1.0),
          ("approach 0.6-0.2 m", 0.2, 0.6))


def camera_path(station, speed: float):
    """[(time s, distance m or None while searching, map_T_camera(t) function)] per frame and the
    pose function itself: station_T_camera as scene.camera_view, in the map."""
    map_T_station = map_T_station3d(station)
    turn = math.radians(40.0)
    t_search = turn / SEARCH_SPEED
    t_approach = (1.5 - 0.2) / speed

    def pose(t: float) -> Tuple[Transform3D, float]:
        if t < t_search:
            return map_T_station.compose(scene.camera_view(station, 1.5, 20.0, math.degrees(turn - SEARCH_SPEED * t))), 1.5
        u = min(1.0, (t - t_search) / t_approach)
        d = 1.5 - 1.3 * u
        sway = 4.0 * math.sin(2.0 * math.pi * (t - t_search) / 3.0)
        return map_T_station.compose(scene.camera_view(station, d, 20.0 * (1.0 - u), sway)), d

    n = int(math.floor((t_search + t_approach) * RATE)) + 1
    return [(k / RATE, k / RATE < t_search) for k in range(n)], pose


def truth(station, map_T_camera: Transform3D, marker_id: int) -> Transform3D:
    return map_T_camera.inverse().compose(map_T_marker(station, station.marker(marker_id)))


def pose_differences(a: List[Tuple[int, Transform3D]], b: List[Tuple[int, Transform3D]]):
    """(position mm, rotation deg) differences of the markers both report."""
    other = dict(b)
    out = []
    for i, t in a:
        if i in other:
            out.append((1e3 * float(np.linalg.norm(t.translation - other[i].translation)),
                        math.degrees(rotation_angle(t.rotation, other[i].rotation))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bash bench/render", description="in-process rendered camera: fast path vs whole frames")
    ap.add_argument("--speed", type=float, default=0.1, help="approach speed, m/s (default %(default)s)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of the path; a frame's time is its least (default %(default)s)")
    ap.add_argument("--seed", type=int, default=1, help="noise seed (default %(default)s)")
    args = ap.parse_args(argv)
    if args.speed <= 0 or args.repeats < 1:
        ap.error("--speed must be > 0 and --repeats >= 1")
    set_threads(1)

    db = StationDatabase.from_yaml_file(os.path.join(REPO, "config", "stations.yaml"))
    station = db.stations[0]
    camera = CameraModel.from_yaml_file(os.path.join(REPO, "config", "camera_info.yaml"))
    frames, pose = camera_path(station, args.speed)
    exposure = RenderParams().exposure_time
    seeds = {"fast": args.seed, "whole grey": args.seed, "nodes": args.seed, "nodes, other noise": args.seed + 1000}
    cameras = {name: RenderedCamera(db, camera, RenderParams(), rng=np.random.default_rng(seeds[name]), mode=MODES[name])
               for name in CAMERAS}
    print(f"bench/render: {len(frames)} frames at 14 Hz ({len(frames) / RATE:.1f} s): search turn at 1.5 m, then "
          f"1.5 -> 0.2 m at {args.speed} m/s; 1280x720, one thread (OpenCV {cv2.__version__}), {args.repeats} runs",
          flush=True)

    render = {n: np.full((args.repeats, len(frames)), np.inf) for n in CAMERAS}
    detect = {n: np.full((args.repeats, len(frames)), np.inf) for n in CAMERAS}
    area = np.zeros(len(frames))
    full_renders = np.zeros(len(frames), int)
    skipped = np.zeros(len(frames), bool)
    outputs: Dict[str, List] = {}
    same_runs = True
    for run in range(args.repeats):
        out: Dict[str, List] = {n: [] for n in CAMERAS}
        for name, cam in cameras.items():
            cam.reset(np.random.default_rng(seeds[name]))
        for k, (t, _searching) in enumerate(frames):
            now, _ = pose(t)
            before = pose(t - exposure)[0] if t > exposure else None   # camera_renderer: no blur at first
            for name, cam in cameras.items():
                out[name].append(cam.observe(now, before, 0.0, t))
                render[name][run, k] = cam.last_timing.render_ms
                detect[name][run, k] = cam.last_timing.detect_ms
            x0, y0, x1, y1 = cameras["fast"].last_timing.rendered
            area[k] = (x1 - x0) * (y1 - y0) / float(camera.width * camera.height)
            full_renders[k] = cameras["fast"].last_timing.full_renders
            skipped[k] = cameras["fast"].last_timing.rendered == (0, 0, 0, 0)
        if run == 0:
            outputs = out
        else:
            same_runs &= all(same_detections(out[n], outputs[n]) for n in CAMERAS)
        fast_ms = render["fast"][run] + detect["fast"][run]
        print(f"  run {run + 1}/{args.repeats}: fast {np.median(fast_ms):.1f} ms median per frame, nodes "
              f"{np.median(render['nodes'][run] + detect['nodes'][run]):.1f} ms", flush=True)

    best_r = {n: render[n].min(axis=0) for n in CAMERAS}
    best_d = {n: detect[n].min(axis=0) for n in CAMERAS}
    distance = np.array([pose(t)[1] for t, _ in frames])
    searching = np.array([s for _, s in frames])

    print(f"\nper phase: median ms per frame (least of {args.repeats} runs), share of the frame the fast path rendered")
    print(f"{'phase':22s} {'frames':>6s} {'fast render':>11s} {'detect':>7s} {'px %':>5s} {'whole grey':>10s} "
          f"{'nodes render':>12s} {'detect':>7s}")
    for label, lo, hi in PHASES:
        sel = searching if lo is None else (~searching & (distance >= lo) & (distance <= hi))
        if not sel.any():
            continue
        print(f"{label:22s} {int(sel.sum()):6d} {np.median(best_r['fast'][sel]):11.1f} {np.median(best_d['fast'][sel]):7.1f} "
              f"{100 * area[sel].mean():5.0f} {np.median(best_r['whole grey'][sel]):10.1f} "
              f"{np.median(best_r['nodes'][sel]):12.1f} {np.median(best_d['nodes'][sel]):7.1f}")

    print(f"\nall {len(frames)} frames, ms per frame: median / mean / p90 (least of {args.repeats} runs; "
          f"plain median of all runs in brackets)")
    print(f"{'camera':20s} {'render':>22s} {'detect':>22s} {'render+detect':>22s} {'rtf@14Hz':>8s}")
    rtf = {}
    for n in CAMERAS:
        tot = best_r[n] + best_d[n]
        rtf[n] = PERIOD_MS / tot.mean()

        def cell(v, raw):
            return f"{np.median(v):5.1f}/{v.mean():5.1f}/{np.percentile(v, 90):5.1f} ({np.median(raw):4.1f})"
        print(f"{n:20s} {cell(best_r[n], render[n])} {cell(best_d[n], detect[n])} "
              f"{cell(tot, render[n] + detect[n])} {rtf[n]:8.2f}")
    print(f"fast path: {int(full_renders.sum())} of {len(frames)} frames rendered whole "
          f"({int((full_renders > 1).sum())} twice: region, then the whole frame the detector asked for), "
          f"{int(skipped.sum())} not at all (no marker could be seen), {100 * area.mean():.0f} % of the pixels "
          f"on average")

    ok = same_runs
    print(f"\nchecks (run 1): the runs gave the same detections: {'yes' if same_runs else 'NO'}")
    exact = all(same_detections([a], [b]) for a, b in zip(outputs["fast"], outputs["whole grey"]))
    print(f"  fast vs whole grey frames: {'the same markers at bit-identical poses' if exact else 'DIFFERENT detections'} "
          f"in every frame")
    ok &= exact

    def compare(a_name, b_name):
        ids = [sorted(i for i, _ in a) == sorted(i for i, _ in b) for a, b in zip(outputs[a_name], outputs[b_name])]
        diffs = np.array([d for a, b in zip(outputs[a_name], outputs[b_name]) for d in pose_differences(a, b)])
        p95 = np.percentile(diffs, 95, axis=0) if len(diffs) else np.zeros(2)
        return float(np.mean(ids)), p95
    noise_ids, noise_p95 = compare("nodes", "nodes, other noise")
    fast_ids, fast_p95 = compare("fast", "nodes")
    print(f"  nodes vs nodes, other noise (the tolerance): ids agree in {100 * noise_ids:.1f} % of frames, "
          f"pose differences p95 {noise_p95[0]:.2f} mm, {noise_p95[1]:.3f} deg")
    pos_limit, rot_limit = 1.5 * noise_p95[0] + 0.2, 1.5 * noise_p95[1] + 0.05
    agree = fast_ids >= noise_ids - 0.02 and fast_p95[0] <= pos_limit and fast_p95[1] <= rot_limit
    print(f"  fast vs nodes: ids agree in {100 * fast_ids:.1f} % of frames (>= {100 * (noise_ids - 0.02):.1f}), "
          f"pose differences p95 {fast_p95[0]:.2f} mm (<= {pos_limit:.2f}), {fast_p95[1]:.3f} deg (<= {rot_limit:.3f}): "
          f"{'OK' if agree else 'FAILED'}")
    ok &= agree

    print("\naccuracy of the published camera_T_marker against the truth (frames with markers; median)")
    for n in ("fast", "nodes", "nodes, other noise"):
        errors = np.array([(1e3 * float(np.linalg.norm(t.translation - truth(station, pose(frames[k][0])[0], i).translation)),
                            math.degrees(rotation_angle(t.rotation, truth(station, pose(frames[k][0])[0], i).rotation)))
                           for k, o in enumerate(outputs[n]) for i, t in o])
        seen = sum(1 for o in outputs[n] if o)
        print(f"  {n:20s} markers in {seen:3d} of {len(frames)} frames, position {np.median(errors[:, 0]):.2f} mm, "
              f"rotation {np.median(errors[:, 1]):.3f} deg")

    fast_total = best_r["fast"] + best_d["fast"]
    print(f"\nfast path: {fast_total.mean():.1f} ms per frame on average = {rtf['fast']:.2f}x real time at 14 Hz "
          f"(target >= 2x: {'MET' if rtf['fast'] >= 2.0 else 'NOT MET'}); the nodes' whole BGR frames "
          f"{rtf['nodes']:.2f}x")
    print("(RESULT: medians per frame of the fast path's render and detect and of the nodes' whole BGR render; "
          "the real-time factor from the fast path's mean render + detect)")
    print(f"RESULT render_ms={np.median(best_r['fast']):.1f} detect_ms={np.median(best_d['fast']):.1f} "
          f"full_render_ms={np.median(best_r['nodes']):.1f} rtf_at_14hz={rtf['fast']:.2f}")
    return 0 if ok else 1


def same_detections(a: List[List[Tuple[int, Transform3D]]], b: List[List[Tuple[int, Transform3D]]]) -> bool:
    """The same marker ids, in order, at bit-identical poses, frame by frame."""
    if len(a) != len(b):
        return False
    for fa, fb in zip(a, b):
        if [i for i, _ in fa] != [i for i, _ in fb]:
            return False
        for (_, ta), (_, tb) in zip(fa, fb):
            if not (np.array_equal(ta.translation, tb.translation) and np.array_equal(ta.rotation, tb.rotation)):
                return False
    return True


if __name__ == "__main__":
    sys.exit(main())
