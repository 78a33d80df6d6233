"""The accuracy analysis command (SPEC 6; thesis Table 6.3, Figs 6.7, 6.8, 6.10).

    python3 -m leela_docking.analysis.accuracy [--out-dir DIR] [--quick] [--docs]
                                               [--only range,distance,speed] [--seed N]
    python3 -m leela_docking.analysis.accuracy --images FOLDER [--station NAME] [--out-dir DIR]

(or ``bash scripts/accuracy_analysis.sh [same options]``, which does the set-up first).

Rendered mode: renders 1280x720 frames with the simulator's camera (config/camera_info.yaml,
config/camera_renderer.yaml's render parameters) and runs the detector (config/marker_detector.yaml's
defaults) on them; writes into DIR (default .ws/accuracy): accuracy.md, images/accuracy_*.png and
accuracy_*.csv. ``--docs`` then copies accuracy.md and the plots into the repository's docs/.
``--images``: evaluates a folder of recorded images with known poses (format:
leela_docking.analysis.recorded) and writes recorded.md, images/recorded_*.png, recorded_*.csv.
Progress: one line per series on stdout. OpenCV runs on one thread.
"""
from __future__ import annotations

import argparse
import datetime
import os
import shutil
import sys
import time
from typing import List, Optional, Sequence

import numpy as np

from . import report, stats, thesis

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
CONFIG = os.path.join(REPO, "config")

FULL = {"range_frames": 16, "range_iterations": 6, "sizes": thesis.TABLE_SIZES,
        "distances": [0.1, 0.15] + [round(0.2 + 0.1 * k, 2) for k in range(24)], "distance_frames": 30,
        "speeds": [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0],
        "speed_distances": [0.5, 1.0], "speed_frames": 40}
QUICK = {"range_frames": 6, "range_iterations": 4, "sizes": thesis.TABLE_SIZES,
         "distances": [0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5], "distance_frames": 8,
         "speeds": [0.0, 0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.0], "speed_distances": [1.0], "speed_frames": 10}
PARTS = ("range", "distance", "speed")


def log(msg: str) -> None:
    print(msg, flush=True)


def parse_args(argv: Optional[Sequence[str]] = None):
    ap = argparse.ArgumentParser(prog="python3 -m leela_docking.analysis.accuracy", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out-dir", default=os.path.join(REPO, ".ws", "accuracy"), help="output folder (default %(default)s)")
    ap.add_argument("--quick", action="store_true", help="few frames per point (about a minute; for a smoke test)")
    ap.add_argument("--docs", action="store_true", help="copy accuracy.md and the plots into docs/ and docs/images/")
    ap.add_argument("--only", default=",".join(PARTS), help="comma-separated parts: range, distance, speed")
    ap.add_argument("--seed", type=int, default=1, help="random seed of the pose jitter (default %(default)s)")
    ap.add_argument("--camera-info", default=os.path.join(CONFIG, "camera_info.yaml"))
    ap.add_argument("--stations", default=os.path.join(CONFIG, "stations.yaml"))
    ap.add_argument("--station", default=None, help="station name (default: the first)")
    ap.add_argument("--images", default=None, metavar="FOLDER", help="evaluate recorded images instead (see recorded.py)")
    ap.add_argument("--bin", type=float, default=0.1, help="recorded images: distance bin width, m (default %(default)s)")
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    args.parts = [p.strip() for p in args.only.split(",") if p.strip()]
    bad = [p for p in args.parts if p not in PARTS]
    if bad:
        ap.error(f"--only: unknown part(s) {bad}, choose from {PARTS}")
    return args


def _station(args):
    from ..core.station import StationDatabase
    db = StationDatabase.from_yaml_file(args.stations)
    return db.get(args.station) if args.station else db.stations[0]


def run_rendered(args) -> int:
    import cv2
    from ..camera.model import CameraModel
    from . import scene, sweeps
    cv2.setNumThreads(1)
    cfg = QUICK if args.quick else FULL
    out, img_dir = args.out_dir, os.path.join(args.out_dir, "images")
    os.makedirs(img_dir, exist_ok=True)
    camera = CameraModel.from_yaml_file(args.camera_info)
    station = _station(args)
    rng = np.random.default_rng(args.seed)
    t_start = time.time()
    sections: List[str] = []
    note = (f"rendered 1280x720 (sim/render), {os.path.basename(args.camera_info)}, "
            f"{station.name}: {len(station.markers)} markers, {'quick' if args.quick else 'full'} run, seed {args.seed}")
    frames = 0

    if "range" in args.parts:
        results = []
        for h in cfg["sizes"]:
            t0 = time.time()
            harness = sweeps.Harness(scene.scaled(station, h), camera)
            r = sweeps.detection_range(harness, cfg["range_frames"], rng, cfg["range_iterations"])
            results.append(r)
            frames += harness.frames
            th = r.thresholds
            log(f"range h={1e3 * h:.0f} mm: centre marker {report.fmt_threshold(th['single_detected@90:near'])}"
                f"..{report.fmt_threshold(th['single_detected@90:far'])} cm (>=90 %), d_max(50 %) "
                f"{report.fmt_threshold(th['single_detected@50:far'])} cm; >=2 markers "
                f"{report.fmt_threshold(th['two_detected@90:near'])}"
                f"..{report.fmt_threshold(th['two_detected@90:far'])} cm; fusion pose d_max "
                f"{report.fmt_threshold(th['fusion_posed@90:far'])} cm; {len(r.probes)} probes x {r.frames} frames, "
                f"{time.time() - t0:.0f} s")
        header, rows = report.range_rows(results)
        report.write_csv(os.path.join(out, "accuracy_range.csv"), *report.range_csv_rows(results))
        report.write_csv(os.path.join(out, "accuracy_range_probes.csv"), *report.probe_csv_rows(results))
        report.plot_range(results, os.path.join(img_dir, "accuracy_range.png"), note)
        sections.append(range_section(header, rows, cfg))

    if "distance" in args.parts:
        t0 = time.time()
        harness = sweeps.Harness(station, camera)
        log(f"distance sweep: {len(cfg['distances'])} distances x {cfg['distance_frames']} frames, straight on")
        points = sweeps.distance_sweep(harness, cfg["distances"], cfg["distance_frames"], rng, progress=log)
        frames += harness.frames
        log(f"distance sweep: done in {time.time() - t0:.0f} s")
        report.write_csv(os.path.join(out, "accuracy_distance.csv"), *report.distance_csv_rows(points))
        report.plot_distance_error(points, os.path.join(img_dir, "accuracy_distance_error.png"), note=note)
        report.plot_angle_error(points, os.path.join(img_dir, "accuracy_angle_error.png"), note=note)
        sections.append(distance_section(points, cfg, "accuracy"))

    if "speed" in args.parts:
        harness = sweeps.Harness(station, camera)
        points = []
        for d in cfg["speed_distances"]:
            t0 = time.time()
            ps = sweeps.speed_sweep(harness, cfg["speeds"], d, cfg["speed_frames"], rng)
            points.extend(ps)
            lim = report.speed_limit(ps, "single_detected")[d]
            limf = report.speed_limit(ps, "fusion_posed")[d]
            log(f"speed sweep d={d:.1f} m: {len(ps)} speeds x {cfg['speed_frames']} frames; below 90 % from "
                f"{report.fmt(lim, 2)} rad/s (centre marker), {report.fmt(limf, 2)} rad/s (fusion); {time.time() - t0:.0f} s")
        frames += harness.frames
        report.write_csv(os.path.join(out, "accuracy_speed.csv"), *report.speed_csv_rows(points))
        exposure = harness.renderer.params.exposure_time
        report.plot_speed(points, os.path.join(img_dir, "accuracy_angular_speed.png"), exposure, camera.K[0], note)
        sections.append(speed_section(points, cfg, exposure, camera.K[0]))

    command = " ".join(["python3 -m leela_docking.analysis.accuracy"] + args.argv)
    md = header_section(command, note, frames, time.time() - t_start, args) + "\n".join(sections)
    with open(os.path.join(out, "accuracy.md"), "w") as f:
        f.write(md)
    log(f"wrote {out}/accuracy.md, images/accuracy_*.png, accuracy_*.csv ({frames} frames, {time.time() - t_start:.0f} s)")
    if args.docs:
        docs = os.path.join(REPO, "docs")
        os.makedirs(os.path.join(docs, "images"), exist_ok=True)
        shutil.copyfile(os.path.join(out, "accuracy.md"), os.path.join(docs, "accuracy.md"))
        for name in sorted(os.listdir(img_dir)):
            if name.startswith("accuracy_") and name.endswith(".png"):
                shutil.copyfile(os.path.join(img_dir, name), os.path.join(docs, "images", name))
        log(f"copied accuracy.md and the plots into {docs}")
    return 0


def header_section(command, note, frames, seconds, args) -> str:
    date = datetime.date.today().isoformat()
    return f"""# Detector accuracy and range (thesis Table 6.3, Figs 6.7, 6.8, 6.10)

Generated by `{command}` on {date} ({frames} rendered frames, {seconds:.0f} s; {note}).
Do not edit by hand: re-run the command (`bash scripts/accuracy_analysis.sh --docs` writes this file).

**Set-up.** Every image is rendered by the simulator's camera (`src/leela_docking/sim/render`
with `config/camera_renderer.yaml`'s defaults: sensor noise, vignetting, exposure {20} ms motion blur,
textured room) through the webcam calibration `config/camera_info.yaml` (1280x720, 60° HFOV,
with lens distortion), and detected by the real detector (`camera.detector.MarkerDetector`,
`config/marker_detector.yaml`'s defaults, DICT_APRILTAG_36h11). The camera is level with the
markers (the thesis' fixture, alpha = beta = 0) and gets a random placement jitter of ±3 mm per axis
and ±1° of heading per frame. The frames of one measurement point are a 14 Hz sequence (the
detector tracks between them, as the node does); the detectors are reset between points.

Two detectors run on every frame:

- **centre marker alone**: a detector that knows only the centre marker (its IPPE_SQUARE pose
  with the ambiguity gate: the thesis' one-marker measurement);
- **three-marker fusion**: the node's detector with the whole station: the joint IPPE pose over all
  markers in view ("joint"), its single-marker fallback when only one is seen.

Errors are of the pose of the centre marker's centre: distance error = |estimated| - |true|
camera-to-marker distance (signed, thesis 6.2.2), yaw error = the station's heading seen from the
camera (thesis' angle alpha), estimated minus true. Only frames with a pose output count for the
errors; the lower panels give how often a pose was output.

"""


def range_section(header, rows, cfg) -> str:
    return f"""## Table 6.3: detection range per marker size

Straight on, {cfg['range_frames']} frames per probed distance, bisection in log(distance) with
{cfg['range_iterations']} halvings per bound (the bound reported is the probed distance where the
criterion held). **Criterion**: "centre marker" = the centre marker is found and decoded, whole in
the image (posed or not), in ≥ 90 % of the frames (d_max also at ≥ 50 %, the thesis' own criterion
for d_max); "≥2 markers" = the node's detector finds and decodes at least two station markers (what
the joint pose needs) in ≥ 90 % of the frames; "fusion pose" = it outputs a station pose (joint, or
the single-marker fallback) in ≥ 90 % of the frames - limited by the planar pose ambiguity of
straight-on views rather than by detection (see the pose output panels of Figs 6.7/6.8; this rate
is not monotonic in distance, so its bisection result is indicative only). The markers
and their spacing are scaled with h (50 mm markers 0.10 m apart). Thesis values (real webcam,
Alvar and AprilTag, "orientational" measurement: d_min where the marker is detected
"periodically", d_max where in ~50 % of the frames) in the last columns. All distances in cm.

{report.markdown_table(header, rows)}
![Table 6.3](images/accuracy_range.png)

"""


def distance_section(points, cfg, prefix: str, title_note: str = "") -> str:
    header, rows = report.distance_rows(points)
    below = [p for p in points if p.distance <= 1.0]
    lines = []
    for which in ("single", "fusion"):
        worst = max((abs(stats.summary(e.distance_error for e in getattr(p, which))["mean"]) for p in below
                     if getattr(p, which)), default=float("nan"))
        lines.append(f"- {'centre marker alone' if which == 'single' else 'fusion'}: largest |mean distance error| "
                     f"up to 1 m {report.fmt(worst, 1, 1e3)} mm (thesis, Alvar: < 10 mm)")
    frames = f"{cfg['distance_frames']} frames per distance" if cfg else "recorded frames binned by true distance"
    return f"""## Figs 6.7 and 6.8: distance and angle error against distance{title_note}

Straight on (camera on the station normal), {frames}.

{chr(10).join(lines)}

{report.markdown_table(header, rows)}
![Fig 6.7](images/{prefix}_distance_error.png)

![Fig 6.8](images/{prefix}_angle_error.png)

"""


def speed_section(points, cfg, exposure, focal) -> str:
    header, rows = report.speed_rows(points)
    lim = report.speed_limit(points, "single_detected")
    limf = report.speed_limit(points, "fusion_posed")
    lines = [f"- d = {d:.1f} m: below 90 % from {report.fmt(lim[d], 2)} rad/s (centre marker detected), "
             f"{report.fmt(limf[d], 2)} rad/s (fusion pose output); thesis (Alvar): degrades above "
             f"{thesis.FIG_6_10_LIMIT} rad/s" for d in sorted(lim)]
    return f"""## Fig 6.10: detection rate against the camera's angular speed

The camera turns back and forth about its vertical axis (±12°, markers always in view) at a
constant angular speed, {cfg['speed_frames']} frames at 14 Hz per speed; each frame integrates the
exposure of {1e3 * exposure:.0f} ms (renderer motion blur: {exposure * focal:.1f} px per rad/s at
the image centre). "-" in the limit: the rate never fell below 90 %.

{chr(10).join(lines)}

{report.markdown_table(header, rows)}
![Fig 6.10](images/accuracy_angular_speed.png)
"""


def run_recorded(args) -> int:
    import cv2
    from . import recorded
    cv2.setNumThreads(1)
    rs = recorded.load_folder(args.images, args.station, args.stations)
    os.makedirs(os.path.join(args.out_dir, "images"), exist_ok=True)
    t0 = time.time()
    log(f"recorded: {len(rs.frames)} images in {args.images}, station {rs.station.name}")
    obs, points = recorded.evaluate(rs, bin_width=args.bin)
    for p in points:
        s, f = stats.summary(e.distance_error for e in p.single), stats.summary(e.distance_error for e in p.fusion)
        log(f"  d={p.distance:.2f} m ({len(p.single)}/{len(p.fusion)} posed): dist err single "
            f"{report.fmt(s['mean'], 1, 1e3)} mm, fusion {report.fmt(f['mean'], 1, 1e3)} mm")
    report.write_csv(os.path.join(args.out_dir, "recorded_distance.csv"), *report.distance_csv_rows(points))
    note = f"recorded images {os.path.abspath(args.images)}, {len(obs)} frames"
    report.plot_distance_error(points, os.path.join(args.out_dir, "images", "recorded_distance_error.png"),
                               "Distance error, recorded images", note)
    report.plot_angle_error(points, os.path.join(args.out_dir, "images", "recorded_angle_error.png"),
                            "Angle (yaw) error, recorded images", note)
    md = (f"# Detector accuracy on recorded images\n\nGenerated by `python3 -m leela_docking.analysis.accuracy "
          f"{' '.join(args.argv)}` on {datetime.date.today().isoformat()} ({note}, {time.time() - t0:.0f} s).\n\n"
          + distance_section(points, None, "recorded", " (recorded)"))
    with open(os.path.join(args.out_dir, "recorded.md"), "w") as f:
        f.write(md)
    log(f"wrote {args.out_dir}/recorded.md, images/recorded_*.png, recorded_distance.csv")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    if args.images:
        return run_recorded(args)
    return run_rendered(args)


if __name__ == "__main__":
    sys.exit(main())
