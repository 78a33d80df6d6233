"""A verifier run through the real ROS graph (``--ros``, ``--replay RUN_ID --ros``).

The run's start and noise go to leela_docking_simulation.launch: the start pose (``x``, ``y``,
``yaw``), config/simulation.yaml with the run's noise overrides and its seed (``params_file``),
config/docking.yaml with its docking overrides (``docking_params``), its station, guidance and
camera, its time limits and ``attempts``; leela_docking_testing runs the same protocol (``mode``
dock: one docking goal where the robot stands; dock_retry: that goal, then while it fails
leela_dock's attempts, move_base to the approach point and a docking goal; cycle: far point,
approach point, dock, charge, undock) and appends its verifier record to ``results_jsonl``. Each run
gets a roslaunch of its own (its own master on a free port),
so every node starts from the run's seed. The ROS graph adds transport and timing to the same
world classes and docking session; ``agreement`` says whether the two kinds of run tell the same
story.

What exists in the lockstep world only is refused here (``check_runnable``): injected faults
(``faults``, ``harness_fault``), a station standing off its stations file pose (``station_offsets``:
the graph's simulator and its robot read one stations file), sensor timing overrides (``timing``:
the graph has its own rates and latencies) and lidarSafety overrides (``lidar``: the graph's
lidarSafety reads config/lidar_safety.yaml), a run's own URDF or fixed camera mount error (``urdf``,
``camera_mount_error``: the nodes read config/leela.urdf), a mode leela_docking_testing does not run
(``ROS_MODES``), and amcl's error set away from config/simulation.yaml's
(``noise.navigation.localisation_sigma``, ``localisation_yaw_sigma_deg``): the graph's localisation is
the simulator's exact map -> odom, so its default error is the one difference left, not refused.
"""
from __future__ import annotations

import copy
import json
import os
import socket
import subprocess
import tempfile
import time
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from . import report, runner
from ..cycles.cycle import station_frame
from ..cycles.records import RecordError

SEED_MODULUS = 2 ** 31 - 16        # the nodes' seeds (ROS int parameters) are seed .. seed + 4


class RosRunError(RuntimeError):
    """A run that cannot be sent through the ROS graph (the message says why)."""


ROS_MODES = ("dock", "dock_retry", "cycle")   # leela_docking_testing's modes
LOCALISATION_FIELDS = ("localisation_sigma", "localisation_yaw_sigma_deg")   # amcl's error (lockstep only)


def check_runnable(config: Mapping[str, Any]) -> None:
    """RosRunError naming what of the run the ROS graph cannot do (see the module's docstring)."""
    run = f"run {config.get('run_id')}"
    active = {k: v for k, v in (config.get("faults") or {}).items() if v and not k.endswith(("duration", "speed", "distance"))}
    if active:
        raise RosRunError(f"{run}: injected faults ({', '.join(sorted(active))}) exist "
                          "only in the lockstep world; --ros runs suites without faults")
    if config.get("harness_fault"):
        raise RosRunError(f"{run}: harness_fault {config['harness_fault']!r} is a test of the lockstep harness")
    if config.get("station_offsets"):
        raise RosRunError(f"{run}: a station moved off its stations file pose (station_offsets "
                          f"{dict(config['station_offsets'])}) exists only in the lockstep world: the ROS "
                          "graph's simulator and docking core read one stations file")
    for section, where in (("timing", "the ROS graph has its own sensor rates and latencies"),
                           ("lidar", "the ROS graph's lidarSafety reads config/lidar_safety.yaml")):
        if config.get(section):
            raise RosRunError(f"{run}: {section} overrides ({', '.join(sorted(config[section]))}) exist only "
                              f"in the lockstep world: {where}")
    defaults = runner.package_files()["simulation"].get("fake_move_base", {}).get("navigation", {}) or {}
    navigation = (config.get("noise") or {}).get("navigation") or {}
    changed = sorted(k for k in LOCALISATION_FIELDS if k in navigation and navigation[k] != defaults.get(k))
    if changed:
        raise RosRunError(f"{run}: amcl's error (noise.navigation {', '.join(changed)}) exists only in the "
                          "lockstep world: the ROS graph's localisation is the simulator's exact map -> odom")
    for key, what in (("urdf", "a calibrated URDF told to the core"),
                      ("camera_mount_error", "a fixed camera mount error")):
        if config.get(key) is not None:
            raise RosRunError(f"{run}: {key} ({what}) exists only in the lockstep world: the ROS graph's "
                              "nodes read config/leela.urdf and fake_marker draws its own mount error")
    if config.get("mode") not in ROS_MODES:
        raise RosRunError(f"{run}: mode {config.get('mode')!r} has no protocol in leela_docking_testing "
                          f"(--ros runs modes {', '.join(ROS_MODES)})")


def simulation_params(config: Mapping[str, Any]) -> Dict[str, Any]:
    """config/simulation.yaml with the run's noise overrides (the seeds are the launch's ``seed``
    arg: the simulator seed, fake_marker seed + 1, fake_move_base seed + 2, ...)."""
    params = copy.deepcopy(runner.package_files()["simulation"])
    noise = config.get("noise", {})
    params["leela_simulator"].setdefault("motor", {}).update(noise.get("motor", {}))
    params["fake_marker"].setdefault("camera", {}).update(noise.get("camera", {}))
    params["fake_move_base"].setdefault("navigation", {}).update(noise.get("navigation", {}))
    return params


def docking_params(config: Mapping[str, Any]) -> Dict[str, Any]:
    params = dict(runner.package_files()["docking"])
    params.update(config.get("docking", {}))
    return params


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def launch_command(config: Mapping[str, Any], files: Mapping[str, str], port: int) -> List[str]:
    x, y, yaw = config["start"]
    args = {"headless": "true", "cycles": "1", "mode": config["mode"], "x": repr(x), "y": repr(y),
            "yaw": repr(yaw), "seed": str(int(config["seed"]) % SEED_MODULUS),
            "station": config["station"], "camera": config.get("camera", "fake"),
            "params_file": files["simulation"], "docking_params": files["docking"],
            "results_jsonl": files["results"], "record_source": "ros",
            "charge_time": repr(float(config.get("charge_time", 5.0))),
            "attempts": str(int(config.get("attempts", 5)))}
    limits = config.get("time_limits", {})
    for limit, arg in (("dock", "docking_timeout"), ("navigation", "move_base_timeout")):
        if limit in limits:
            args[arg] = repr(float(limits[limit]))
    if config["mode"] == "cycle":       # the run starts at its far point: the loop's leg 1
        args["far_points"] = json.dumps([list(config["start"])])
    guidance = config.get("docking", {}).get("guidance")
    if guidance is not None:
        args["guidance"] = str(guidance)
    return (["roslaunch", "-p", str(port), "leela_docking", "leela_docking_simulation.launch"]
            + [f"{k}:={v}" for k, v in args.items()])


def ros_run(config: Mapping[str, Any], timeout: float = 600.0, keep: Optional[str] = None) -> Dict[str, Any]:
    """One run through the ROS graph; its record (source "ros"). Needs the ROS environment
    (scripts/env.sh). A run that cannot be done is a failed record naming why."""
    import yaml
    check_runnable(config)
    folder = keep or tempfile.mkdtemp(prefix=f"verify-ros-{config.get('run_id', 'run')}-")
    os.makedirs(folder, exist_ok=True)
    files = {"simulation": os.path.join(folder, "simulation.yaml"), "docking": os.path.join(folder, "docking.yaml"),
             "results": os.path.join(folder, "results.jsonl"), "log": os.path.join(folder, "roslaunch.log")}
    with open(files["simulation"], "w") as f:
        yaml.safe_dump(simulation_params(config), f)
    with open(files["docking"], "w") as f:
        yaml.safe_dump(docking_params(config), f)
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1")
    # The nodes import the package from the catkin devel space (with its generated messages),
    # not from a source folder a test put first on the path.
    source = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    env["PYTHONPATH"] = os.pathsep.join(p for p in env.get("PYTHONPATH", "").split(os.pathsep)
                                        if p and os.path.normpath(p) != source)
    started = time.monotonic()
    command = launch_command(config, files, port)
    with open(os.path.join(folder, "command.sh"), "w") as f:   # to watch it: add headless:=false
        f.write("# source scripts/env.sh first; add headless:=false to watch the run in rviz\n"
                + " ".join(command[:1] + command[3:]) + "\n")
    with open(files["log"], "w") as log:
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                   env=env, start_new_session=True)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, 15)
            process.wait(30)
    record = runner.blank_run_record(config, source="ros")
    record["wall_time_s"] = round(time.monotonic() - started, 3)
    try:
        records = report.read_jsonl(files["results"]) if os.path.exists(files["results"]) else []
    except RecordError:                  # empty (the loop died before its record) or unreadable
        records = []
    if not records:
        record.update(failure="harness_error", message=f"the ROS run wrote no record (roslaunch log: {files['log']})")
        return record
    got = records[-1]
    for key in ("run_id", "suite", "group", "seed", "config"):
        got[key] = record[key]
    # Where the run started, as the lockstep record has it (the loop reads it from the ground
    # truth, which may not have reached it yet in dock mode).
    station = runner.package_files()["stations"].get(config["station"])
    got["start_station_frame"] = station_frame(station, config["start"])
    got["source"] = "ros"
    got["ros_log"] = files["log"]
    return got


# -- agreement ------------------------------------------------------------------------------------

def _median_difference_ci(a: Sequence[float], b: Sequence[float], rounds: int = 2000, seed: int = 0):
    """95 % bootstrap interval of median(a) - median(b)."""
    rng = np.random.default_rng(seed)
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    diffs = [np.median(rng.choice(a, a.size)) - np.median(rng.choice(b, b.size)) for _ in range(rounds)]
    return float(np.percentile(diffs, 2.5)), float(np.percentile(diffs, 97.5))


def agreement(lockstep: Sequence[Mapping[str, Any]], ros: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """Do the same runs agree? Success rates: their Wilson 95 % intervals overlap. Errors at
    contact (|lateral| mm, |yaw| deg, over runs docked in both): the 95 % bootstrap interval of
    the difference of medians contains 0."""
    a, b = report.summarize(lockstep), report.summarize(ros)
    rates = a["ci95_low"] <= b["ci95_high"] and b["ci95_low"] <= a["ci95_high"]
    checks = {"success": rates}
    intervals = {}
    for key in ("lateral_mm", "yaw_deg"):
        x = [abs(r[key]) for r in lockstep if r.get("success") and r.get(key) is not None]
        y = [abs(r[key]) for r in ros if r.get("success") and r.get(key) is not None]
        if len(x) >= 3 and len(y) >= 3:
            low, high = _median_difference_ci(x, y)
            intervals[key] = (low, high)
            checks[key] = low <= 0.0 <= high
    return {"lockstep": a, "ros": b, "checks": checks, "median_difference_ci": intervals,
            "agree": all(checks.values())}


def agreement_table(result: Mapping[str, Any]) -> str:
    a, b = result["lockstep"], result["ros"]
    rows = ["| | lockstep | ROS graph | agree |", "|---|---|---|---|"]
    rows.append(f"| success | {a['success']}/{a['runs']} ({100 * a['ci95_low']:.0f}-{100 * a['ci95_high']:.0f} %) | "
                f"{b['success']}/{b['runs']} ({100 * b['ci95_low']:.0f}-{100 * b['ci95_high']:.0f} %) | "
                f"{'yes' if result['checks']['success'] else 'NO'} |")
    for key, label in (("lateral_mm", "lateral mm p50"), ("yaw_deg", "yaw deg p50")):
        ci = result["median_difference_ci"].get(key)
        verdict = "n/a" if key not in result["checks"] else ("yes" if result["checks"][key] else "NO")
        note = f" (difference {ci[0]:+.2f}..{ci[1]:+.2f})" if ci else ""
        rows.append(f"| {label} | {a[key + '_p50']:.2f} | {b[key + '_p50']:.2f}{note} | {verdict} |")
    return "\n".join(rows)
