"""bench/calibrate_mount: the camera mount calibration against a camera whose mount error is known.

Each trial puts the camera off its URDF mount by a known yaw and sideways shift (the first
trial 2 deg / 5 mm, the others drawn within +-2.5 deg / +-6 mm from ``--seed``), runs
``--cycles`` docking cycles of config/verification/calibration.yaml in the lockstep world (dock
from a start off the normal, charge, undock; the session logged as leela_docking_core's
``~session_log`` writes it, odometry counting 1.5 % too much turn), and calibrates from those
logs (``mount_calibration``) exactly as ``nodes/calibrate_camera_mount`` does on the robot. It
prints the estimate against the truth per trial.

Then the first trial's calibration file is loaded (its URDF is what the core is told, the camera
still sits where it really is) and ``--check-runs`` docking goals of the wide suite are run
twice, with the URDF as shipped and with the calibrated one: the contact's yaw and lateral
offsets (ground truth) before and after, and a picture of both (contact.png).

Last lines:
  RESULT mount_calibration trials=T cycles=K refused=R yaw_err_deg_max=.. shift_y_err_mm_max=.. ...
  RESULT mount_contact runs=N uncalibrated_yaw_deg_mean=.. calibrated_yaw_deg_mean=.. ...
Exit 0 after a correct run (a refusal is a result, printed), 2 on bad arguments.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from typing import Any, Dict, List, Mapping, Sequence

import numpy as np

from ..tools import mount_calibration as mc
from ..core.robot_model import default_urdf_file, load_robot_geometry
from . import runner, suites

FIRST_TRIAL = (2.0, 0.005)          # deg, m: the camera turned left and shifted left


def logged_run(config: Mapping[str, Any], log_path: str) -> Dict[str, Any]:
    """``runner.run_one`` with the session written to ``log_path`` (a worker's job)."""
    with open(log_path, "w") as log:
        return runner.run_one(config, session_log=log)


def _map(executor, fn, *iterables) -> List[Any]:
    if executor is None:
        return [fn(*args) for args in zip(*iterables)]
    return list(executor.map(fn, *iterables))


def trial_errors(seed: int, trials: int) -> List[Sequence[float]]:
    """The mount errors (yaw deg, lateral m) of the trials."""
    rng = np.random.default_rng(seed)
    errors = [FIRST_TRIAL]
    while len(errors) < trials:
        errors.append((round(float(rng.uniform(-2.5, 2.5)), 3), round(float(rng.uniform(-0.006, 0.006)), 4)))
    return errors[:trials]


def run_trial(index: int, error: Sequence[float], cycles: int, out: str, executor) -> Dict[str, Any]:
    """K cycles with the camera off by ``error``, their logs, the calibration from them."""
    stations = runner.package_files()["stations"]
    suite = suites.load_suite("calibration", stations)
    configs = suites.draw_runs(suite, cycles, stations, first=index * cycles)
    folder = os.path.join(out, f"trial-{index:02d}")
    os.makedirs(folder, exist_ok=True)
    logs = []
    for config in configs:
        config["camera_mount_error"] = [float(error[0]), float(error[1])]
        logs.append(os.path.join(folder, f"{config['run_id']}.session.jsonl"))
    records = _map(executor, logged_run, configs, logs)
    docked = sum(1 for r in records if r["success"])
    result: Dict[str, Any] = {"trial": index, "true_yaw_deg": float(error[0]), "true_lateral_m": float(error[1]),
                              "cycles_run": len(records), "cycles_docked": docked, "logs": logs}
    started = time.perf_counter()
    try:
        estimate = mc.estimate_mount(mc.cycles_from_log_files(logs))
    except mc.CalibrationRefused as refusal:
        result.update(refused=str(refusal))
        return result
    result.update(estimate=estimate, seconds=time.perf_counter() - started,
                  yaw_err_deg=math.degrees(estimate.yaw) - float(error[0]),
                  shift_y_err_mm=1000.0 * (estimate.shift[1] - float(error[1])),
                  shift_x_err_mm=1000.0 * estimate.shift[0])
    return result


def write_calibration(trial: Mapping[str, Any], out: str) -> str:
    """The trial's calibration file and the calibrated URDF (returned) in ``out``."""
    urdf_path = default_urdf_file()
    with open(urdf_path) as f:
        urdf = f.read()
    content = mc.calibrated_joint(urdf, trial["estimate"], load_robot_geometry().base_T_camera)
    calibration_path = os.path.join(out, "camera_mount_calibration.yaml")
    mc.write_calibration(calibration_path, content, f"bench/calibrate_mount trial {trial['trial']}")
    calibrated = os.path.join(out, "leela_calibrated.urdf")
    with open(calibrated, "w") as f:
        f.write(mc.apply_to_urdf(urdf, mc.read_calibration(calibration_path)))
    return calibrated


def contact_check(error: Sequence[float], calibrated_urdf: str, runs: int, executor) -> Dict[str, Any]:
    """The wide suite's first ``runs`` goals with the shipped and with the calibrated URDF."""
    stations = runner.package_files()["stations"]
    suite = suites.load_suite("wide", stations)
    base = suites.draw_runs(suite, runs, stations)
    out: Dict[str, Any] = {}
    for name, urdf in (("uncalibrated", None), ("calibrated", calibrated_urdf)):
        configs = []
        for config in base:
            config = dict(config, camera_mount_error=[float(error[0]), float(error[1])])
            if urdf:
                config["urdf"] = urdf
            configs.append(config)
        records = _map(executor, runner.run_one, configs)
        ok = [r for r in records if r["success"]]
        yaw = np.array([r["yaw_deg"] for r in ok])
        lateral = np.array([r["lateral_mm"] for r in ok])
        out[name] = {"docked": len(ok), "runs": len(records), "yaw": yaw, "lateral": lateral}
    return out


def _stats(values: np.ndarray) -> str:
    return f"{values.mean():+.2f} +- {values.std():.2f}" if len(values) else "n/a"


def plot_contact(check: Mapping[str, Any], error: Sequence[float], path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for name, colour in (("uncalibrated", "tab:red"), ("calibrated", "tab:green")):
        c = check[name]
        ax.scatter(c["lateral"], c["yaw"], s=14, color=colour, alpha=0.7,
                   label=f"{name}: yaw {_stats(c['yaw'])} deg, lateral {_stats(c['lateral'])} mm")
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.axvline(0.0, color="grey", lw=0.5)
    ax.set_xlabel("lateral offset at contact (mm)")
    ax.set_ylabel("yaw at contact (deg)")
    ax.set_title(f"Contact with the camera {error[0]:+g} deg / {1000 * error[1]:+g} mm off its URDF mount")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench/calibrate_mount", description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=10, help="docking cycles per calibration (10)")
    ap.add_argument("--trials", type=int, default=6, help="calibrations, each with its own mount error (6)")
    ap.add_argument("--check-runs", type=int, default=40, help="wide-suite goals before and after (40)")
    ap.add_argument("--seed", type=int, default=20261224, help="seed of the trials' mount errors")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--out", default=None, help="folder for the logs, the file and the picture (a temporary one)")
    ap.add_argument("--picture", default=None, help="where the contact picture goes (default OUT/contact.png; "
                                                     "docs/images/mount_calibration_contact.png for the docs)")
    args = ap.parse_args(argv)
    for name in ("cycles", "trials", "workers"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    if args.check_runs < 0:
        ap.error("--check-runs must be >= 0")
    out = args.out or tempfile.mkdtemp(prefix="calibrate_mount-")
    os.makedirs(out, exist_ok=True)
    executor = runner.local_executor(args.workers) if args.workers > 1 else None
    trials = []
    try:
        for index, error in enumerate(trial_errors(args.seed, args.trials)):
            t = run_trial(index, error, args.cycles, out, executor)
            trials.append(t)
            truth = f"true {error[0]:+.3f} deg / {1000 * error[1]:+.2f} mm"
            if "refused" in t:
                print(f"trial {index}: {truth}, {t['cycles_docked']}/{t['cycles_run']} docked: REFUSED: {t['refused']}",
                      flush=True)
                continue
            e = t["estimate"]
            print(f"trial {index}: {truth}, {t['cycles_docked']}/{t['cycles_run']} docked: estimate "
                  f"{math.degrees(e.yaw):+.3f} deg / {1000 * e.shift[1]:+.2f} mm (error {t['yaw_err_deg']:+.3f} deg, "
                  f"{t['shift_y_err_mm']:+.2f} mm sideways, {t['shift_x_err_mm']:+.2f} mm forward (not applied); sigma "
                  f"{math.degrees(e.yaw_sigma):.3f} deg, {1000 * e.shift_sigma[1]:.2f} mm; odometry turns x "
                  f"{1 + e.turn_scale:.4f}; {t['seconds']:.1f} s)", flush=True)
        done = [t for t in trials if "estimate" in t]
        refused = len(trials) - len(done)
        line = f"RESULT mount_calibration trials={len(trials)} cycles={args.cycles} refused={refused}"
        if done:
            line += (f" yaw_err_deg_max={max(abs(t['yaw_err_deg']) for t in done):.3f}"
                     f" shift_y_err_mm_max={max(abs(t['shift_y_err_mm']) for t in done):.2f}"
                     f" shift_x_err_mm_max={max(abs(t['shift_x_err_mm']) for t in done):.2f}")
        first = trials[0]
        if "estimate" in first and args.check_runs:
            calibrated = write_calibration(first, out)
            print(f"calibration file: {os.path.join(out, 'camera_mount_calibration.yaml')}", flush=True)
            check = contact_check(FIRST_TRIAL, calibrated, args.check_runs, executor)
            picture = args.picture or os.path.join(out, "contact.png")
            plot_contact(check, FIRST_TRIAL, picture)
            for name in ("uncalibrated", "calibrated"):
                c = check[name]
                print(f"{name:>12}: docked {c['docked']}/{c['runs']}, contact yaw {_stats(c['yaw'])} deg, "
                      f"lateral {_stats(c['lateral'])} mm", flush=True)
            print(f"picture: {picture}")
            print(line)
            u, c = check["uncalibrated"], check["calibrated"]
            print(f"RESULT mount_contact runs={args.check_runs} mount_deg={FIRST_TRIAL[0]} mount_mm={1000 * FIRST_TRIAL[1]:g}"
                  f" uncalibrated_docked={u['docked']} calibrated_docked={c['docked']}"
                  f" uncalibrated_yaw_deg_mean={u['yaw'].mean():.3f} calibrated_yaw_deg_mean={c['yaw'].mean():.3f}"
                  f" uncalibrated_lateral_mm_mean={u['lateral'].mean():.2f}"
                  f" calibrated_lateral_mm_mean={c['lateral'].mean():.2f}")
        else:
            print(line)
    finally:
        if executor is not None:
            executor.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
