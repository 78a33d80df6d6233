"""The preflight check's judgements (leela_docking.tools.preflight): each check's pass and each way it
fails, with its fix; the table and the exit code."""
import math

import numpy as np
import pytest

from leela_docking.core.config import dataclass_from_params
from leela_docking.params.config_files import PARAM_FILES
from leela_docking.hardware.connector import ConnectorParams
from leela_docking.core.docking import DockingParams
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D
from leela_docking.tools.preflight import (EXIT_FAILED, EXIT_OK, FAIL, NO_CAMERA, FIX_CAMERA_INFO,
                                           FIX_CAMERA_SIZE, FIX_CHARGING, FIX_CONNECTOR_ERRORS,
                                           FIX_CONNECTOR_PORT, FIX_CONNECTOR_SILENT, FIX_CONNECTOR_START,
                                           FIX_MARKERS, FIX_MASK_BLOCKED, FIX_MASK_LOCALISE, FIX_MASK_POSE,
                                           FIX_NO_STATION, FIX_STAMP, FIX_TF_MAP, FIX_WATCHDOG, PASS,
                                           PREFLIGHT_CHECKS, SKIP, WARN, BatteryFacts, CameraInfoFacts,
                                           CheckResult, NodeFacts, PreflightParams, ScanFacts, Status,
                                           TfFacts, TopicFacts, camera_skipped, docked_station, exit_code,
                                           format_table, idle_note, judge_camera_info, judge_charging,
                                           judge_clock, judge_cmd_vel, judge_connector, judge_core_station,
                                           judge_lidar_mask, judge_markers, judge_mux, judge_tf, judge_topic,
                                           judge_watchdog, load_stations, measured_rate, parse_table,
                                           station_in_view, topic_specs, with_fields)
from leela_docking.safety.zones import LidarMount, LidarSafetyParams, station_pose_3d
from leela_docking.core.session import SessionParams
from leela_docking.sim.node_params import FakeMarkerNodeParams, SimulatorNodeParams
from leela_docking.core.station import StationDatabase

P = PreflightParams()
SPECS = topic_specs(P)
CONFIG_STATIONS = """
stations:
  - name: a
    pose: {x: 0.0, y: 0.0, yaw: 0.0}
    markers: [{id: 0, y: 0.1, z: 0.17}, {id: 1, y: 0.0, z: 0.17}, {id: 2, y: -0.1, z: 0.17}]
    centre_marker_id: 1
    marker_size: 0.05
    approach_distance: 0.8
    target_distance: 0.45
  - name: b
    pose: {x: 3.0, y: 0.0, yaw: 0.0}
    markers: [{id: 3, y: 0.1, z: 0.17}, {id: 4, y: 0.0, z: 0.17}, {id: 5, y: -0.1, z: 0.17}]
    centre_marker_id: 4
    marker_size: 0.05
    approach_distance: 0.8
    target_distance: 0.45
"""


@pytest.fixture
def database(tmp_path):
    path = tmp_path / "stations.yaml"
    path.write_text(CONFIG_STATIONS)
    return StationDatabase.from_yaml_file(str(path))


# -- parameters -------------------------------------------------------------------------------
def test_defaults_come_from_the_packages_configs():
    assert P.endstop_rate == P.battery_rate == ConnectorParams().slow_rate
    assert P.odom_rate == SessionParams().control_rate
    assert P.charging_current_threshold == DockingParams().charging_current_threshold
    assert P.image_rate == P.camera_info_rate == P.detections_rate == 14.0
    # The expected rates are the simulation's too (preflight runs against it in the rostests).
    assert P.image_rate == FakeMarkerNodeParams().rate and P.scan_rate == SimulatorNodeParams().scan_rate
    assert P.window >= 3.0 / P.endstop_rate       # three periods of the slowest input
    assert "preflight.yaml" in {spec.name for spec in PARAM_FILES}


@pytest.mark.parametrize("name, value", [("window", 0.1), ("rate_fraction", 0.0), ("rate_fraction", 1.5),
                                         ("odom_rate", 0.0), ("max_age_periods", 0.5), ("windw", 2.0)])
def test_bad_parameters_are_refused_by_name(name, value):
    with pytest.raises(ConfigError, match=name):
        dataclass_from_params(PreflightParams, {name: value}, "/preflight/", PREFLIGHT_CHECKS)


# -- topics ---------------------------------------------------------------------------------
def facts(count=20, first=0.0, last=1.9, end=2.0, publishers=("/sim",), offset=0.01, topic="/odom"):
    return TopicFacts(topic, publishers, count, first, last, end, offset)


def test_a_topic_at_its_rate_and_fresh_passes():
    r = judge_topic(SPECS["odom"], facts(), P)
    assert r.status == PASS and "10.0 Hz" in r.value and "20 messages" in r.value and not r.fix
    assert measured_rate(facts(count=1)) == 0.0


def test_no_publisher_fails_with_what_to_start():
    r = judge_topic(SPECS["scan"], facts(publishers=(), count=0, topic="/scan"), P)
    assert r.status == FAIL and "no publisher" in r.value and "rplidarNode" in r.fix


def test_a_silent_publisher_fails_with_the_cable():
    r = judge_topic(SPECS["odom"], facts(count=0), P)
    assert r.status == FAIL and "/sim registered, no message" in r.value and "/dev/usbLeela" in r.fix


def test_a_silent_idle_detector_is_a_warning():
    r = judge_topic(SPECS["detections"], facts(count=0, topic="/ar_pose_marker"), P, idle="idle: no docking goal")
    assert r.status == WARN and "idle" in r.value and "leela_Dock.launch" in r.fix
    assert judge_topic(SPECS["detections"], facts(count=0, publishers=()), P, idle="idle").status == FAIL


def test_a_slow_topic_fails_naming_its_rate_parameter():
    r = judge_topic(SPECS["odom"], facts(count=5, first=0.0, last=1.9), P)   # 2.1 Hz < 5
    assert r.status == FAIL and "2.1 Hz" in r.value and "~odom_rate" in r.fix
    r = judge_topic(SPECS["odom"], facts(count=1, first=1.0, last=1.0), P)
    assert r.status == FAIL and "1 message" in r.value


def test_a_stale_topic_fails():
    r = judge_topic(SPECS["odom"], facts(count=20, first=0.0, last=1.0, end=2.0), P)  # 1 s > 3 periods
    assert r.status == FAIL and "stale" in r.value and "/dev/usbLeela" in r.fix


def test_stamps_on_another_clock_fail_unless_unstamped():
    r = judge_topic(SPECS["odom"], facts(offset=5.0), P)
    assert r.status == FAIL and "5.00 s or more off" in r.value and r.fix == FIX_STAMP
    endstop = facts(count=3, first=0.0, last=1.9, end=2.0, offset=5.0, topic="/dock_endstop")
    assert judge_topic(SPECS["dock_endstop"], endstop, P).status == PASS       # Bool: no stamp


def test_idle_is_read_from_the_publishers_own_diagnostics():
    idle = Status("marker_detector: marker detector", 0, "idle: no docking goal active (mode while_docking)")
    busy = Status("marker_detector: marker detector", 0, "searching (mode always); 9 frames processed, 3 skipped idle")
    flagged = Status("marker_detector: marker detector", 0, "quiet", (("detecting", "False"),))
    assert idle_note(["/marker_detector"], [idle]).startswith("idle:")
    assert idle_note(["/marker_detector"], [idle, busy]) == ""                 # the latest counts
    assert idle_note(["/marker_detector"], [busy]) == ""
    assert idle_note(["/marker_detector"], [flagged]) == "quiet"
    assert idle_note(["/fake_marker"], [idle]) == ""                           # another node's


# -- clock and tf ---------------------------------------------------------------------------
def test_the_clock_must_advance():
    assert judge_clock(2.0, 8.0, True).status == PASS
    r = judge_clock(2.0, 0.0, True)
    assert r.status == FAIL and "/use_sim_time false" in r.fix and "simulator" in r.fix
    assert judge_clock(2.0, 0.0, False).status == FAIL


def test_tf_missing_or_old_fails_with_its_fix():
    assert judge_tf("tf map", TfFacts("map", "base_link", True, 0.1), FIX_TF_MAP, 0.5).status == PASS
    r = judge_tf("tf map", TfFacts("map", "base_link", False, error='"map" passed to lookupTransform does not exist'),
                 FIX_TF_MAP, 0.5)
    assert r.status == FAIL and "not available" in r.value and "amcl" in r.fix
    r = judge_tf("tf map", TfFacts("map", "base_link", True, 2.0), FIX_TF_MAP, 0.5)
    assert r.status == FAIL and "2.00 s old" in r.value


# -- camera_info ----------------------------------------------------------------------------
K = (1105.0, 0.0, 640.0, 0.0, 1104.0, 360.0, 0.0, 0.0, 1.0)
D = (0.01, -0.02, 0.0, 0.0, 0.0)


def test_a_sane_calibration_of_the_images_size_passes():
    r = judge_camera_info(CameraInfoFacts(K, D, "plumb_bob", 1280, 720), (1280, 720))
    assert r.status == PASS and "1280x720" in r.value


@pytest.mark.parametrize("info, problem", [
    (CameraInfoFacts((0.0,) * 9, D, "plumb_bob", 1280, 720), "focal length"),
    (CameraInfoFacts(K, D, "fisheye", 1280, 720), "not supported"),
])
def test_an_unusable_calibration_fails(info, problem):
    r = judge_camera_info(info, (1280, 720))
    assert r.status == FAIL and problem in r.value and r.fix == FIX_CAMERA_INFO


def test_a_calibration_of_another_size_fails():
    r = judge_camera_info(CameraInfoFacts(K, D, "plumb_bob", 640, 480), (1280, 720))
    assert r.status == FAIL and "640x480" in r.value and r.fix == FIX_CAMERA_SIZE
    assert judge_camera_info(CameraInfoFacts(K, D, "plumb_bob", 0, 0), (1280, 720)).status == FAIL


def test_camera_info_missing_or_not_compared():
    assert judge_camera_info(None, (1280, 720)).status == FAIL
    assert judge_camera_info(CameraInfoFacts(K, D, "plumb_bob", 1280, 720), None).status == WARN
    assert judge_camera_info(None, None, camera=False).status == SKIP
    assert camera_skipped("tf camera") == CheckResult("tf camera", SKIP, NO_CAMERA)


# -- stations -------------------------------------------------------------------------------
def test_the_stations_file_loads_as_the_core_loads_it(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(CONFIG_STATIONS)
    result, db = load_stations(str(path))
    assert result.status == PASS and "2 valid (a, b)" in result.value and db is not None
    assert "the core docks to a" in judge_core_station(result, db, "a").value
    missing = judge_core_station(result, db, "room999")
    assert missing.status == FAIL and "station:=" in missing.fix


@pytest.mark.parametrize("change, problem", [
    (lambda t: t.replace("{id: 3,", "{id: 0,"), "marker id 0 is also used by station 'a'"),
    (lambda t: t.replace("{x: 3.0, y: 0.0", "{x: 0.05, y: 0.0"), "onto"),
    (lambda t: t.replace("target_distance: 0.45", "target_distance: 0.9", 1), "approach_distance"),
    (lambda t: t + "  - [", "while"),
])
def test_an_invalid_stations_file_fails_with_the_validations_message(tmp_path, change, problem):
    path = tmp_path / "s.yaml"
    path.write_text(change(CONFIG_STATIONS))
    result, db = load_stations(str(path))
    assert result.status == FAIL and db is None and "invalid" in result.value
    assert problem in result.fix and str(path) in result.fix


def test_a_missing_stations_file_fails(tmp_path):
    result, db = load_stations(str(tmp_path / "none.yaml"))
    assert result.status == FAIL and db is None and "No such file" in result.fix


# -- markers --------------------------------------------------------------------------------
def test_the_centre_marker_of_the_station_in_view_passes(database):
    a = database.get("a")
    assert station_in_view(database, a.approach_pose(), DockingParams()).station is a
    r = judge_markers(database, a.approach_pose(), 20, {1: 18, 0: 20}, DockingParams())
    assert r.status == PASS and "centre marker 1 in 18 of 20 frames" in r.value


def test_a_station_in_view_without_its_centre_marker_fails(database):
    a = database.get("a")
    r = judge_markers(database, a.approach_pose(), 20, {0: 20}, DockingParams())
    assert r.status == FAIL and "seen: [0]" in r.value and r.fix == FIX_MARKERS
    r = judge_markers(database, a.approach_pose(), 0, {}, DockingParams())
    assert r.status == FAIL and "no detection message" in r.value
    r = judge_markers(database, a.approach_pose(), 0, {}, DockingParams(), idle="idle: no goal")
    assert r.status == WARN


def test_no_station_in_view_is_a_warning(database):
    turned_away = database.get("a").approach_pose().compose(Pose2D(0.0, 0.0, math.pi))
    r = judge_markers(database, turned_away, 20, {}, DockingParams())
    assert r.status == WARN and "nearest: a" in r.value and r.fix == FIX_NO_STATION


def test_markers_without_localisation_or_docked(database):
    assert judge_markers(database, None, 20, {4: 3}, DockingParams()).status == PASS
    assert judge_markers(database, None, 20, {}, DockingParams()).status == WARN
    assert judge_markers(database, Pose2D(), 20, {}, DockingParams(), docked=True).status == SKIP
    assert judge_markers(None, Pose2D(), 20, {}, DockingParams()).status == SKIP


# -- lidar mask -----------------------------------------------------------------------------
def ray_box(ox, oy, dx, dy, box):
    """Distance along the ray (origin, unit direction) to the axis-aligned box, inf if missed."""
    x0, x1, y0, y1 = box
    t_near, t_far = -math.inf, math.inf
    for o, d, lo, hi in ((ox, dx, x0, x1), (oy, dy, y0, y1)):
        if abs(d) < 1e-12:
            if not lo <= o <= hi:
                return math.inf
            continue
        t0, t1 = sorted(((lo - o) / d, (hi - o) / d))
        t_near, t_far = max(t_near, t0), min(t_far, t1)
    return t_near if t_near <= t_far and t_near > 0 else math.inf


def docked_scan(station, obstacle=None, n=360):
    """A scan at the docked pose (lidar at base_link): the station's body, walls 2 m away, and a
    round ``obstacle`` (x, y, radius in base_link)."""
    base = station.pose.compose(station.mating_pose(0.18))
    ranges = []
    for j in range(n):
        theta = -math.pi + j * 2 * math.pi / n
        p = base.relative_to(station.pose)       # the lidar in the station frame
        d = p.yaw + theta
        r = min(2.0, ray_box(p.x, p.y, math.cos(d), math.sin(d), station.body()))
        if obstacle is not None:
            ox, oy, radius = obstacle
            b = ox * math.cos(theta) + oy * math.sin(theta)
            c = ox * ox + oy * oy - radius * radius
            if b * b - c >= 0 and b - math.sqrt(b * b - c) > 0:
                r = min(r, b - math.sqrt(b * b - c))
        ranges.append(r)
    return base, ScanFacts(tuple(ranges), -math.pi, -math.pi + (n - 1) * 2 * math.pi / n, 2 * math.pi / n,
                           0.15, 12.0, "laser")


def mask(database, station, scan, base, docked=True, params=LidarSafetyParams()):
    return judge_lidar_mask(docked, database, station, scan, LidarMount(), station_pose_3d(*base), params)


def test_docked_the_station_is_masked_and_the_dock_zone_clear(database):
    a = database.get("a")
    base, scan = docked_scan(a)
    r = mask(database, a, scan, base)
    assert r.status == PASS and "returns of its body masked, dock zone clear" in r.value
    assert docked_station(database, base) is a and docked_station(database, None, "b").name == "b"


def test_docked_with_something_beside_the_robot_fails(database):
    a = database.get("a")
    base, scan = docked_scan(a, obstacle=(0.0, 0.19, 0.02))
    r = mask(database, a, scan, base)
    assert r.status == FAIL and "dock zone blocked" in r.value and r.fix == FIX_MASK_BLOCKED


def test_docked_where_the_file_puts_no_station_fails(database, tmp_path):
    a = database.get("a")
    base, scan = docked_scan(a)
    path = tmp_path / "moved.yaml"
    path.write_text(CONFIG_STATIONS.replace("{x: 0.0, y: 0.0, yaw: 0.0}", "{x: 0.0, y: 1.0, yaw: 0.0}"))
    moved = StationDatabase.from_yaml_file(str(path))
    r = mask(moved, moved.get("a"), scan, base)
    assert r.status == FAIL and "no return of its body masked" in r.value and r.fix == FIX_MASK_POSE


def test_the_mask_needs_docked_a_scan_and_localisation(database):
    a = database.get("a")
    base, scan = docked_scan(a)
    assert mask(database, a, scan, base, docked=False).status == SKIP
    assert mask(database, a, scan, base, docked=None).status == SKIP
    assert mask(None, a, scan, base).status == SKIP
    assert mask(database, a, None, base).status == FAIL
    r = judge_lidar_mask(True, database, a, scan, LidarMount(), None, LidarSafetyParams())
    assert r.status == FAIL and r.fix == FIX_MASK_LOCALISE
    assert judge_lidar_mask(True, database, a, scan, None, station_pose_3d(*base), LidarSafetyParams()).status == FAIL
    off = LidarSafetyParams(mask_stations=False)
    assert mask(database, a, scan, base, params=off).status == FAIL


# -- command path ---------------------------------------------------------------------------
ALIVE = NodeFacts("/n", True, True, "pid 1")


def test_the_mux_alive_with_its_service():
    assert judge_mux(ALIVE._replace(name="/mux_cmdvel"), True, "/cmd_vel_nav").status == PASS
    assert judge_mux(NodeFacts("/mux_cmdvel"), False).status == FAIL
    r = judge_mux(NodeFacts("/mux_cmdvel", True, False, "timeout"), True)
    assert r.status == FAIL and "not answering" in r.value
    assert judge_mux(ALIVE, False).status == FAIL


def test_the_watchdog_alive_reading_the_mux_and_beating():
    w = ALIVE._replace(name="/cmd_vel_watchdog")
    assert judge_watchdog(w, 40, "/cmd_vel_mux", True).status == PASS
    assert judge_watchdog(NodeFacts("/cmd_vel_watchdog"), 0, "/cmd_vel_mux", False).status == FAIL
    assert judge_watchdog(w, 40, "/cmd_vel_mux", False).status == FAIL
    r = judge_watchdog(w, 0, "/cmd_vel_mux", True)
    assert r.status == FAIL and "hung" in r.value and r.fix == FIX_WATCHDOG


WD, SB = "/cmd_vel_watchdog", "/cmd_vel_standby"


def test_the_watchdog_is_the_only_publisher_the_standby_allowed_while_silent():
    r = judge_cmd_vel("/cmd_vel", [WD, SB], WD, SB, {WD: 40})
    assert r.status == PASS and "(+ /cmd_vel_standby, silent)" in r.value
    assert judge_cmd_vel("/cmd_vel", [WD], WD, SB, {WD: 40}).status == PASS


def test_a_second_publisher_of_cmd_vel_fails():
    r = judge_cmd_vel("/cmd_vel", [WD, SB, "/teleop"], WD, SB, {WD: 40})
    assert r.status == FAIL and "/teleop" in r.value and "cmd_vel_nav" in r.fix


@pytest.mark.parametrize("publishers, senders, problem", [
    ([SB], {}, "does not publish"),
    ([WD, SB], {WD: 3, SB: 10}, "stands in"),
    ([WD], {WD: 3, "/ghost": 1}, "messages from /ghost"),
    ([WD, SB], {}, "no message from"),
])
def test_cmd_vel_without_the_watchdog_commanding_fails(publishers, senders, problem):
    r = judge_cmd_vel("/cmd_vel", publishers, WD, SB, senders)
    assert r.status == FAIL and problem in r.value


# -- connector and charging -----------------------------------------------------------------
def diag(level, message, t=1.0):
    return Status("dock_connector: Docking connector", level, message, (), t)


def test_the_connector_answering():
    c = ALIVE._replace(name="/dock_connector")
    r = judge_connector(True, c, [diag(2, "cannot open /dev/usbDock", 0.5), diag(0, "no contact", 1.5)])
    assert r.status == PASS and "no contact" in r.value
    assert judge_connector(False, NodeFacts("/dock_connector"), []).status == SKIP


@pytest.mark.parametrize("node, statuses, fix", [
    (NodeFacts("/dock_connector"), [], FIX_CONNECTOR_START),
    (ALIVE._replace(name="/dock_connector"), [], "restart dock_connector"),
    (ALIVE._replace(name="/dock_connector"), [diag(2, "cannot open /dev/usbDock: [Errno 2]")], FIX_CONNECTOR_PORT),
    (ALIVE._replace(name="/dock_connector"), [diag(2, "connector reports error bits 4")], FIX_CONNECTOR_ERRORS),
    (ALIVE._replace(name="/dock_connector"), [diag(1, "no valid answer from /dev/usbDock for 2.5 s")],
     FIX_CONNECTOR_SILENT),
    (ALIVE._replace(name="/dock_connector"), [Status("other: x", 0, "ok", (), 1.0)], "restart dock_connector"),
])
def test_a_dead_or_deaf_connector_fails(node, statuses, fix):
    r = judge_connector(True, node, statuses)
    assert r.status == FAIL and r.fix == fix


def test_charging_when_docked():
    assert judge_charging(True, BatteryFacts(13.8, 1.5), 0.1).status == PASS
    assert judge_charging(None, None, 0.1).status == SKIP
    r = judge_charging(False, BatteryFacts(12.4, -0.5), 0.1)
    assert r.status == WARN and "not docked: charging not checked" in r.value
    r = judge_charging(True, BatteryFacts(12.4, 0.0), 0.1)
    assert r.status == FAIL and "no charge" in r.value and r.fix == FIX_CHARGING
    assert judge_charging(True, None, 0.1).status == FAIL
    assert judge_charging(True, BatteryFacts(12.6, 1.0, present=False), 0.1).status == FAIL
    full = judge_charging(True, BatteryFacts(13.6, 0.02), 0.1)         # the core's charger voltage
    assert full.status == WARN and "full" in full.value


# -- the table ------------------------------------------------------------------------------
def test_the_table_round_trips_and_the_exit_code():
    results = [CheckResult("topic odom", PASS, "/odom: 50 Hz"), CheckResult("lidar mask", SKIP, "not docked"),
               CheckResult("cmd_vel publishers", FAIL, "/cmd_vel: also /teleop", "remap /teleop")]
    text = format_table(results)
    lines = text.splitlines()
    assert lines[0].split() == ["CHECK", "STATUS", "VALUE", "FIX"] and len(lines) == 5
    assert lines[-1] == "preflight FAILED: 1 pass, 0 warn, 1 skip, 1 fail"
    assert parse_table(text) == {r.name: r for r in results}
    assert exit_code(results) == EXIT_FAILED and exit_code(results[:2]) == EXIT_OK
    assert format_table(results[:2]).splitlines()[-1].startswith("preflight OK")
    with pytest.raises(ValueError):
        CheckResult("x", "maybe", "")


def test_with_fields_takes_only_the_classes_fields():
    p = with_fields(DockingParams, {"map_view_distance": 1.0, "station": "room301", "control_rate": 5.0})
    assert p.map_view_distance == 1.0 and not hasattr(p, "station")
    assert np.isclose(with_fields(PreflightParams, {"window": 1.5}).window, 1.5)
