"""leela_docking.tools.teach: a station's pose and layout from detections, and every refusal."""
import math

import numpy as np
import pytest
import yaml

from leela_docking.core.config import package_file
from leela_docking.core.geometry import Pose2D, Transform3D, wrap_angle
from leela_docking.core.session import MarkerSighting
from leela_docking.core.station import Station, StationDatabase, StationMarker
from leela_docking.tools.teach import (TeachError, TeachFrame, TeachParams, appended_text,
                                       check_names_and_ids, check_new_station, format_report, marker_ids_of,
                                       stations_in, teach)

# The URDF's camera: 0.15 m ahead, 0.17 m up, optical frame (z forward, x right, y down).
OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
BASE_T_CAMERA = Transform3D(OPTICAL, np.array([0.15, 0.0, 0.17]))
TRUTH = Pose2D(2.1, 0.8, math.radians(100.0))        # where the new station stands
LAYOUT = (StationMarker(6, 0.10, 0.17), StationMarker(7, 0.0, 0.17), StationMarker(8, -0.10, 0.172))
PARAMS = TeachParams(name="kitchen", marker_ids="6,7,8", window=3.0, min_frames=10)


def planar(pose: Pose2D) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return Transform3D(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([pose.x, pose.y, 0.0]))


def rotation(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def robot_in_front(distance=0.8, lateral=0.0, turned=0.0) -> Pose2D:
    return TRUTH.compose(Pose2D(distance, lateral, math.pi + turned))


def frame(map_T_base: Pose2D, stamp=0.0, rng=None, position_sigma=0.0, angle_sigma=0.0, layout=LAYOUT,
          truth=TRUTH, skip=()) -> TeachFrame:
    detections = []
    for m in layout:
        if m.id in skip:
            continue
        camera_T_marker = (BASE_T_CAMERA.inverse().compose(planar(map_T_base).inverse())
                           .compose(planar(truth)).compose(m.station_T_marker()))
        if rng is not None:
            r = rotation(rng.normal(size=3), rng.normal(0.0, angle_sigma)) @ camera_T_marker.rotation
            camera_T_marker = Transform3D(r, camera_T_marker.translation + rng.normal(0.0, position_sigma, 3))
        detections.append(MarkerSighting(m.id, BASE_T_CAMERA, camera_T_marker))
    detections.append(MarkerSighting(99, BASE_T_CAMERA, Transform3D(np.eye(3), np.array([0.0, 0.0, 1.0]))))
    return TeachFrame(stamp, map_T_base, tuple(detections))


def test_exact_detections_give_the_exact_pose_and_layout():
    poses = [robot_in_front(0.8), robot_in_front(0.7, 0.05, 0.1), robot_in_front(0.9, -0.05, -0.1)]
    result = teach([frame(p, i * 0.07) for i in range(15) for p in poses], PARAMS)
    s = result.station
    assert (s.pose.x, s.pose.y) == pytest.approx((TRUTH.x, TRUTH.y), abs=1e-4)
    assert wrap_angle(s.pose.yaw - TRUTH.yaw) == pytest.approx(0.0, abs=1e-4)
    assert [(m.id, m.y, m.z) for m in s.markers] == [(6, 0.1, 0.17), (7, 0.0, 0.17), (8, -0.1, 0.172)]
    assert s.centre_marker_id == 7 and s.name == "kitchen"
    assert result.scatter.frames == 45 and result.scatter.x < 1e-9 and result.scatter.yaw < 1e-9
    assert Station.from_dict(result.entry) == s
    report = format_report(result)
    assert "scatter over 45 frames" in report and "marker 8: y -0.100 m, z 0.172 m" in report


def test_noisy_detections_average_within_tolerance():
    rng = np.random.default_rng(3)
    frames = [frame(robot_in_front(0.8), i / 14.0, rng, 0.003, math.radians(3.0)) for i in range(42)]
    result = teach(frames, PARAMS)
    s = result.station
    assert math.hypot(s.pose.x - TRUTH.x, s.pose.y - TRUTH.y) < 0.005
    assert abs(wrap_angle(s.pose.yaw - TRUTH.yaw)) < math.radians(0.5)
    assert all(abs(a.y - b.y) <= 0.003 and abs(a.z - b.z) <= 0.003 for a, b in zip(s.markers, LAYOUT))
    assert 0.0 < result.scatter.x < 0.01 and 0.0 < result.scatter.yaw < math.radians(2.0)


def test_yaw_is_averaged_on_the_circle():
    truth = Pose2D(1.0, 1.0, math.pi - 0.002)
    rng = np.random.default_rng(1)
    frames = [frame(truth.compose(Pose2D(0.8, 0.0, math.pi)), i, rng, 0.001, math.radians(2.0), truth=truth)
              for i in range(30)]
    yaw = teach(frames, PARAMS).station.pose.yaw
    assert abs(wrap_angle(yaw - truth.yaw)) < math.radians(0.5)


def test_frames_missing_a_marker_are_left_out_and_too_few_refused():
    frames = [frame(robot_in_front(), i, skip=(8,) if i % 2 else ()) for i in range(30)]
    result = teach(frames, PARAMS)
    assert result.frames_incomplete == 15 and result.scatter.frames == 15
    with pytest.raises(TeachError, match="only 9 of 9 camera frames|only 0 of 9"):
        teach([frame(robot_in_front(), i, skip=(6,)) for i in range(9)], PARAMS)
    with pytest.raises(TeachError, match="only 5 of 5"):
        teach([frame(robot_in_front(), i) for i in range(5)], PARAMS)


def test_markers_beyond_range_are_not_used():
    with pytest.raises(TeachError, match="only 0 of 20"):
        teach([frame(robot_in_front(2.0), i) for i in range(20)], PARAMS)


def test_a_scatter_above_the_limit_is_refused():
    moving = [frame(robot_in_front(0.8), i, truth=TRUTH.compose(Pose2D(0.0, 0.03 * (i % 2), 0.0)))
              for i in range(20)]
    with pytest.raises(TeachError, match="std x .* y 15.0 mm|frames disagree"):
        teach(moving, PARAMS)
    turning = [frame(robot_in_front(0.8), i, truth=TRUTH.compose(Pose2D(0.0, 0.0, 0.1 * (i % 2))))
               for i in range(20)]
    with pytest.raises(TeachError, match="frames disagree"):
        teach(turning, TeachParams(name="kitchen", marker_ids="6,7,8", min_frames=10, max_scatter_xy=1.0))


def shipped():
    return [("config/stations.yaml", s) for s in StationDatabase.from_yaml_file(package_file("config", "stations.yaml"))]


def test_a_name_or_marker_id_in_use_is_refused():
    with pytest.raises(TeachError, match="'room301' is already in config/stations.yaml"):
        check_names_and_ids(TeachParams(name="room301", marker_ids="6,7,8"), shipped())
    with pytest.raises(TeachError, match=r"marker id\(s\) \[4\] are already used by station 'room301_middle'"):
        check_names_and_ids(TeachParams(name="kitchen", marker_ids="4,7,8"), shipped())
    with pytest.raises(TeachError, match="name must be given"):
        check_names_and_ids(TeachParams(marker_ids="6,7,8"), shipped())
    check_names_and_ids(PARAMS, shipped())


def test_bad_marker_ids_are_refused():
    for text in ("", "a,b", "6,6", "-1"):
        with pytest.raises(TeachError):
            marker_ids_of(TeachParams(marker_ids=text))
    assert marker_ids_of(TeachParams(marker_ids="[6, 7, 8]")) == (6, 7, 8)
    with pytest.raises(TeachError, match="centre_marker_id 9"):
        check_names_and_ids(TeachParams(name="k", marker_ids="6,7,8", centre_marker_id=9), [])


def test_a_body_overlapping_another_station_is_refused():
    result = teach([frame(robot_in_front(), i) for i in range(12)], PARAMS)
    database = check_new_station(result.station, shipped())
    assert len(database) == 3
    middle = StationDatabase.from_yaml_file(package_file("config", "stations.yaml")).get("room301_middle")
    on_it = Station.from_dict(dict(result.entry, pose={"x": middle.pose.x - 0.1, "y": middle.pose.y, "yaw": 0.0}))
    with pytest.raises(TeachError, match="cannot join the others.*body"):
        check_new_station(on_it, shipped())


def test_the_entry_is_appended_to_the_output_keeping_its_comments(tmp_path):
    result = teach([frame(robot_in_front(), i) for i in range(12)], PARAMS)
    first = appended_text(None, result.entry)
    assert stations_in(yaml.safe_load(first), "out") == [result.station]
    with open(package_file("config", "stations.yaml")) as f:
        current = f.read()
    text = appended_text(current, result.entry)
    assert text.startswith(current) and "# Taught by nodes/teach_station" in text
    database = StationDatabase.from_dict(yaml.safe_load(text))
    assert database.get("kitchen") == result.station and len(database) == 3
    # A stations list that is not the file's last block: re-dumped, the data kept.
    other = appended_text("stations: []\nnote: 1\n", result.entry)
    assert yaml.safe_load(other) == {"stations": [result.entry], "note": 1}
    with pytest.raises(TeachError, match="not a stations file"):
        appended_text("- 1\n", result.entry)
