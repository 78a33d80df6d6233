"""The camera mount calibration (leela_docking.tools.mount_calibration): the estimate from synthetic
cycles whose truth is known, its refusals, the calibration file, the URDF it goes into, the
session logs it reads (one lockstep cycle), and the two command-line tools."""
import io
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from leela_docking.tools import mount_calibration as mc
from leela_docking.core.errors import ConfigError, DockingCommand, DockingResult
from leela_docking.core.geometry import Pose2D, Transform3D
from leela_docking.core.robot_model import default_urdf_file, load_robot_geometry, robot_geometry_from_urdf

NODES = os.path.join(os.path.dirname(__file__), "..", "..", "nodes")
MARKERS = {1: (0.0, 0.12), 2: (0.0, 0.0), 3: (0.0, -0.12)}   # on the face, station frame


def _urdf() -> str:
    with open(default_urdf_file()) as f:
        return f.read()


def synthetic_cycle(name, rng, yaw, shift, turn_error=0.0, side=1.0, station=Pose2D(2.0, 1.0, math.pi),
                    noise=0.0015, frames=120):
    """A cycle in front of ``station``: the robot drives from 1.2 m, 40 deg off the normal on
    ``side``, to the face while turning to it; the camera (optical centre 0.15 m ahead) sits
    turned by ``yaw`` and shifted by ``shift`` (base_link) off the nominal; odometry counts
    (1 + turn_error) times the true turns."""
    nominal = load_robot_geometry().base_T_camera
    centre = np.asarray(nominal.translation[:2])
    cycle = mc.Cycle(name, mc.OdometryTrack(), base_T_camera=nominal)
    odometry_yaw = None
    previous = None
    for i in range(frames + 1):
        f = i / frames
        bearing = side * math.radians(40.0) * (1.0 - f)
        distance = 1.2 - 0.85 * f
        in_station = Pose2D(distance * math.cos(bearing), distance * math.sin(bearing),
                            math.pi + bearing * (1.0 - f) + side * math.radians(8.0) * math.sin(6.0 * f))
        truth = station.compose(in_station)
        if previous is None:
            odometry = truth
            odometry_yaw = truth.yaw
        else:
            step = truth.relative_to(previous)
            odometry_yaw += step.yaw * (1.0 + turn_error)
            c, s = math.cos(odometry_yaw - step.yaw * (1.0 + turn_error)), math.sin(odometry_yaw - step.yaw * (1.0 + turn_error))
            odometry = Pose2D(odometry.x + c * step.x - s * step.y, odometry.y + s * step.x + c * step.y, odometry_yaw)
        previous = truth
        stamp = 0.1 * i + 1000.0 * len(name)
        cycle.odometry.add(stamp, odometry)
        true_centre = centre + np.asarray(shift)
        for marker_id, (mx, my) in MARKERS.items():
            p_map = station.transform_point(mx, my)
            p_base = np.array(truth.inverse().transform_point(*p_map))
            # the true camera sees the marker; the core maps it through the nominal mount
            rel = p_base - true_centre
            c, s = math.cos(-yaw), math.sin(-yaw)
            in_camera = np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
            d = float(np.linalg.norm(in_camera))
            in_camera = in_camera + rng.normal(0.0, noise * max(d, 0.3) ** 2, 2)
            q = centre + in_camera
            cycle.stamps.append(stamp)
            cycle.marker_ids.append(marker_id)
            cycle.points.append((float(q[0]), float(q[1]), d))
    return cycle


def cycles(n, yaw=math.radians(2.0), shift=(0.0, 0.005), turn_error=0.0, seed=1):
    rng = np.random.default_rng(seed)
    return [synthetic_cycle(f"c{i}", rng, yaw, shift, turn_error, side=1.0 if i % 2 else -1.0) for i in range(n)]


def test_the_estimate_finds_a_known_mount_error():
    e = mc.estimate_mount(cycles(10))
    assert math.degrees(e.yaw) == pytest.approx(2.0, abs=0.05)
    assert e.shift[1] == pytest.approx(0.005, abs=0.0005)
    assert e.shift[0] == pytest.approx(0.0, abs=0.001)
    assert e.scale == pytest.approx(1.0, abs=0.005)
    assert e.cycles == 10 and e.sightings > 3000
    assert 0 < e.yaw_sigma < math.radians(0.1) and 0 < e.shift_sigma[1] < 0.001


def test_a_wrong_wheel_separation_is_not_taken_for_a_mount_error():
    e = mc.estimate_mount(cycles(10, turn_error=0.02))
    assert 1.0 + e.turn_scale == pytest.approx(1.0 / 1.02, abs=0.003)
    assert math.degrees(e.yaw) == pytest.approx(2.0, abs=0.05)
    assert e.shift[1] == pytest.approx(0.005, abs=0.0007)


def test_outliers_are_left_out():
    data = cycles(8)
    data[3].points[40] = (data[3].points[40][0] + 0.25, data[3].points[40][1] - 0.2, data[3].points[40][2])
    e = mc.estimate_mount(data)
    assert e.rejected >= 1
    assert math.degrees(e.yaw) == pytest.approx(2.0, abs=0.05)


def test_too_few_cycles_are_refused():
    with pytest.raises(mc.CalibrationRefused, match="4 docked cycles .* at least 5"):
        mc.estimate_mount(cycles(4))


def test_cycles_without_a_turn_are_refused():
    data = cycles(6)
    for c in data:     # the robot never turned: every odometry heading the same
        c.odometry = mc.OdometryTrack()
        for i in range(len(c.stamps) // 3 + 1):
            c.odometry.add(0.1 * i + 1000.0 * len(c.name), Pose2D(0.01 * i, 0.0, 0.0))
    with pytest.raises(mc.CalibrationRefused, match="turned at most"):
        mc.estimate_mount(data)


def test_a_cycle_that_disagrees_is_refused():
    data = cycles(6)
    data[2] = synthetic_cycle("bumped", np.random.default_rng(5), math.radians(6.0), (0.0, 0.02))
    with pytest.raises(mc.CalibrationRefused, match="bumped disagrees with the other cycles"):
        mc.estimate_mount(data)


def test_a_spread_above_the_limit_is_refused():
    data = [synthetic_cycle(f"c{i}", np.random.default_rng(i), math.radians(2.0), (0.0, 0.005),
                            side=1.0 if i % 2 else -1.0, noise=0.02) for i in range(6)]
    with pytest.raises(mc.CalibrationRefused, match="spreads"):
        mc.estimate_mount(data)
    # the same cycles pass with a limit their noise allows
    loose = mc.read_params({"max_yaw_spread_deg": 5.0, "max_shift_spread": 0.05})
    assert math.degrees(mc.estimate_mount(data, loose).yaw) == pytest.approx(2.0, abs=1.5)


def test_cycles_of_two_mounts_are_refused():
    data = cycles(6)
    data[0].base_T_camera = Transform3D(np.eye(3), np.array([0.2, 0.0, 0.17]))
    with pytest.raises(mc.CalibrationRefused, match="different camera mounts"):
        mc.estimate_mount(data)


@pytest.mark.parametrize("field, value", [("min_cycles", 1), ("max_range", 0.0), ("noise_along", -1.0),
                                          ("outlier_sigmas", 0.5), ("max_turn_rate", float("nan"))])
def test_a_wrong_parameter_is_named(field, value):
    with pytest.raises(ConfigError, match=field):
        mc.read_params({field: value})


def test_the_calibrated_urdf_puts_the_camera_where_it_was_measured():
    urdf = _urdf()
    nominal = robot_geometry_from_urdf(urdf).base_T_camera
    estimate = mc.estimate_mount(cycles(8))
    content = mc.calibrated_joint(urdf, estimate, nominal)
    assert content["nominal"] == {"xyz": [0.15, 0.0, 0.17], "rpy": [0.0, 0.0, 0.0]}
    calibrated = robot_geometry_from_urdf(mc.apply_to_urdf(urdf, content)).base_T_camera
    # the optical centre moved by the shift, the optical axis turned by the yaw about base z
    assert calibrated.translation[1] - nominal.translation[1] == pytest.approx(estimate.shift[1], abs=1e-6)
    assert calibrated.translation[0] == pytest.approx(nominal.translation[0], abs=1e-6)   # forward: reported only
    assert calibrated.translation[2] == pytest.approx(nominal.translation[2])
    axis = calibrated.rotation[:, 2]
    assert math.atan2(axis[1], axis[0]) == pytest.approx(estimate.yaw, abs=1e-6)
    # the rest of the robot is untouched
    assert robot_geometry_from_urdf(mc.apply_to_urdf(urdf, content)).connector_x == pytest.approx(0.18)


def test_a_calibration_of_another_urdf_is_refused(tmp_path):
    urdf = _urdf()
    content = mc.calibrated_joint(urdf, mc.estimate_mount(cycles(6)), robot_geometry_from_urdf(urdf).base_T_camera)
    moved = urdf.replace('<origin xyz="0.15 0 0.17" rpy="0 0 0"/>', '<origin xyz="0.16 0 0.17" rpy="0 0 0"/>')
    assert moved != urdf
    with pytest.raises(ValueError, match="calibrate again"):
        mc.apply_to_urdf(moved, content)
    with pytest.raises(ValueError, match="no joint 'camera_mount'"):
        mc.apply_to_urdf(urdf, dict(content, joint="camera_mount"))


def test_the_file_round_trips_and_a_broken_one_is_named(tmp_path):
    urdf = _urdf()
    content = mc.calibrated_joint(urdf, mc.estimate_mount(cycles(6)), robot_geometry_from_urdf(urdf).base_T_camera)
    path = str(tmp_path / "cal.yaml")
    mc.write_calibration(path, content)
    assert mc.read_calibration(path)["xyz"] == content["xyz"]
    (tmp_path / "bad.yaml").write_text("camera_mount_calibration: {joint: camera_joint, xyz: [0, .nan, 0], "
                                       "rpy: [0, 0, 0], nominal: {}}\n")
    with pytest.raises(ValueError, match="'xyz' must be three finite numbers"):
        mc.read_calibration(str(tmp_path / "bad.yaml"))
    (tmp_path / "other.yaml").write_text("something: 1\n")
    with pytest.raises(ValueError, match="no 'camera_mount_calibration'"):
        mc.read_calibration(str(tmp_path / "other.yaml"))


def _call(name, *args, out=None):
    return {"call": name, "args": list(args), "out": out}


def _detections(mount, points):
    rot = np.asarray(mount.rotation).ravel().tolist()
    return [[mid, [rot, list(mount.translation)], [np.eye(3).ravel().tolist(), list(p)]] for mid, p in points]


def test_cycles_from_a_log_join_the_undocking_and_skip_failed_goals():
    mount = load_robot_geometry().base_T_camera
    calls = [_call("on_odometry", t * 0.05, [t * 0.001, 0.0, 0.001 * t]) for t in range(400)]
    seen = _detections(mount, [(2, [0.0, 0.0, 0.8])])
    log = [_call("start", int(DockingCommand.DOCK), 0.5), _call("on_markers", 1.0, 1.0, seen),
           _call("step", 1.1, out={"result": int(DockingResult.MARKERS_LOST)}),           # failed: dropped
           _call("start", int(DockingCommand.DOCK), 2.0), _call("on_markers", 3.0, 3.0, seen),
           _call("on_markers", 3.5, 3.5, _detections(mount, [(2, [0.0, 0.0, 3.0])])),     # beyond max_range
           _call("step", 4.0, out={"result": int(DockingResult.SUCCESS)}),
           _call("on_markers", 5.0, 5.0, seen),                                            # between goals
           _call("start", int(DockingCommand.UNDOCK), 6.0), _call("on_markers", 7.0, 7.0, seen),
           _call("step", 8.0, out={"result": int(DockingResult.SUCCESS)})]
    found = mc.cycles_from_calls(calls + log, "log")
    assert len(found) == 1
    assert found[0].stamps == [3.0, 7.0] and found[0].undocked
    assert found[0].points[0][2] == pytest.approx(0.8)
    assert found[0].base_T_camera.translation == pytest.approx(mount.translation)


def test_a_lockstep_cycle_logs_what_the_calibration_reads():
    from leela_docking.core.session_log import read_log
    from leela_docking.verification import runner, suites
    stations = runner.package_files()["stations"]
    config = suites.draw_runs(suites.load_suite("calibration", stations), 1, stations)[0]
    config["camera_mount_error"] = [2.0, 0.005]
    log = io.StringIO()
    record = runner.run_one(config, session_log=log)
    assert record["success"], record["message"]
    assert record["undock_result"] == int(DockingResult.SUCCESS)
    log.seek(0)
    found = mc.cycles_from_calls(read_log(log), "lockstep")
    assert len(found) == 1 and found[0].undocked
    assert len(found[0]) > 100 and found[0].heading_range_deg > 20.0
    # only the docked station's markers are in view on its normal, and all of them are seen
    assert set(found[0].marker_ids) == set(stations.get(config["station"]).marker_ids)


def test_a_fixed_mount_error_is_checked():
    from leela_docking.verification import runner
    with pytest.raises(ConfigError, match="camera_mount_error"):
        runner.camera_mount_error([1.0], None, None)
    with pytest.raises(ConfigError, match="camera_mount_error"):
        runner.camera_mount_error([float("nan"), 0.0], None, None)
    error = runner.camera_mount_error([2.0, 0.005], None, None)   # left turn, left shift (optical -x)
    assert error.translation == pytest.approx([-0.005, 0.0, 0.0])
    forward_in_optical = error.rotation @ np.array([0.0, 0.0, 1.0])
    assert forward_in_optical[0] == pytest.approx(-math.sin(math.radians(2.0)))


def _tool(name, *args):
    return subprocess.run([sys.executable, os.path.join(NODES, name)] + list(args), capture_output=True, text=True)


def _write_log(path, cycle_calls):
    with open(path, "w") as f:
        for call in cycle_calls:
            f.write(json.dumps(call) + "\n")


def test_the_tools_refuse_too_few_logs_and_print_a_calibrated_urdf(tmp_path):
    log = tmp_path / "one.jsonl"
    mount = load_robot_geometry().base_T_camera
    calls = [_call("on_odometry", t * 0.05, [0.0, 0.0, 0.0]) for t in range(100)]
    calls += [_call("start", int(DockingCommand.DOCK), 0.5),
              _call("on_markers", 1.0, 1.0, _detections(mount, [(2, [0.0, 0.0, 0.8])])),
              _call("step", 2.0, out={"result": int(DockingResult.SUCCESS)})]
    _write_log(str(log), calls)
    out = tmp_path / "cal.yaml"
    refused = _tool("calibrate_camera_mount", str(log), "--out", str(out))
    assert refused.returncode == 1 and "refused: 1 docked cycles" in refused.stderr
    assert not out.exists()
    bad = _tool("calibrate_camera_mount", str(log), "--out", str(out), "--set", "min_cycles=0")
    assert bad.returncode == 2 and "min_cycles" in bad.stderr
    # robot_description with a calibration file
    urdf = _urdf()
    content = mc.calibrated_joint(urdf, mc.estimate_mount(cycles(6)), robot_geometry_from_urdf(urdf).base_T_camera)
    mc.write_calibration(str(out), content)
    printed = _tool("robot_description", "--calibration", str(out))
    assert printed.returncode == 0, printed.stderr
    assert robot_geometry_from_urdf(printed.stdout).base_T_camera.translation[1] == pytest.approx(content["xyz"][1])
    plain = _tool("robot_description", "--calibration", "")
    assert plain.returncode == 0 and robot_geometry_from_urdf(plain.stdout).base_T_camera.translation[1] == 0.0
    missing = _tool("robot_description", "--calibration", str(tmp_path / "none.yaml"))
    assert missing.returncode == 1 and "none.yaml" in missing.stderr
