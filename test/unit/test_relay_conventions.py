"""The detector relays' conventions and checks (leela_docking.camera.relay_conventions), no ROS:
what apriltag_ros and aruco_detect report for a known marker pose, converted back, and every kind
of bad input dropped by name."""
import math
import os

import numpy as np
import pytest

from leela_docking.camera.relay_conventions import (APRILTAG_RELAY_CHECKS, APRILTAG_ROS_OFFICIAL_IMAGES,
                                                    ARUCO_DETECT_OFFICIAL_IMAGES, FIDUCIAL_RELAY_CHECKS,
                                                    IDENTITY, TURN_ABOUT_NORMAL, AprilTagRelayParams,
                                                    FiducialRelayParams, RawDetection, RelayRules,
                                                    check_detector_size, confidence_from_image_error,
                                                    detected_pose, detector_T_marker, marker_pose,
                                                    relay_frame)
from leela_docking.core.config import dataclass_from_params
from leela_docking.core.errors import ConfigError
from leela_docking.core.geometry import Pose2D, Transform3D, quaternion_from_rotation
from leela_docking.sim.fake_marker import map_T_marker
from leela_docking.core.station import StationDatabase

STATIONS_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
STATIONS = StationDatabase.from_yaml_file(STATIONS_FILE)
STATION = STATIONS.get("room301")
SIDE = STATION.marker_size
HALF = SIDE / 2.0

# base_link -> camera optical frame: z ahead (base x), x right (-base y), y down (-base z).
BASE_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_in_map(pose: Pose2D, height: float = 0.2) -> Transform3D:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    map_R_base = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Transform3D(map_R_base @ BASE_R_OPTICAL, np.array([pose.x, pose.y, height]))


def known_marker_pose(marker_id: int = 1, lateral: float = 0.07, turned: float = 0.2) -> Transform3D:
    """camera_T_marker of a station marker seen from near the approach point, turned a little."""
    robot = STATION.pose.compose(Pose2D(STATION.approach_distance, lateral, math.pi + turned))
    return camera_in_map(robot).inverse().compose(map_T_marker(STATION, STATION.marker(marker_id)))


def rigid_fit(model: np.ndarray, observed: np.ndarray) -> Transform3D:
    """``T`` with observed = T(model) (3D Kabsch), for points in the marker plane."""
    cm, co = model.mean(axis=0), observed.mean(axis=0)
    u, _, vt = np.linalg.svd((observed - co).T @ (model - cm))
    d = np.sign(np.linalg.det(u @ vt))
    r = u @ np.diag([1.0, 1.0, d]) @ vt
    return Transform3D(r, co - r @ cm)


# Our marker frame (OpenCV ArUco): the printed square's corners of OpenCV's picture, OpenCV's
# order (top-left, top-right, bottom-right, bottom-left as a viewer sees them).
OPENCV_CORNERS = np.array([[-HALF, HALF, 0.0], [HALF, HALF, 0.0], [HALF, -HALF, 0.0], [-HALF, -HALF, 0.0]])
# aruco_detect's object points (getSingleMarkerObjectPoints), matched to OpenCV's corners.
ARUCO_DETECT_OBJECT_POINTS = np.array([[-HALF, HALF, 0], [HALF, HALF, 0], [HALF, -HALF, 0], [-HALF, -HALF, 0]])
# apriltag_ros's object points (addObjectPoints: "counterclockwise starting from the bottom left
# corner", y up), matched to the corners of the official AprilTag picture in that order.
APRILTAG_ROS_OBJECT_POINTS = np.array([[-HALF, -HALF, 0], [HALF, -HALF, 0], [HALF, HALF, 0], [-HALF, HALF, 0]])


def official_corners_on_the_print(printed_official: bool) -> np.ndarray:
    """Where the official picture's bottom-left, bottom-right, top-right, top-left corners are in
    our frame: OpenCV 4's AprilTag pictures are the official ones turned by 180 deg."""
    official = APRILTAG_ROS_OBJECT_POINTS.astype(float)
    return official if printed_official else official * np.array([-1.0, -1.0, 1.0])


def reported_by_apriltag_ros(camera_T_marker: Transform3D, printed_official: bool) -> Transform3D:
    """The pose apriltag_ros's PnP finds: its object points onto the corners it detected."""
    seen = np.array([camera_T_marker.apply(p) for p in official_corners_on_the_print(printed_official)])
    return rigid_fit(APRILTAG_ROS_OBJECT_POINTS.astype(float), seen)


def reported_by_aruco_detect(camera_T_marker: Transform3D, printed_official: bool) -> Transform3D:
    """The pose aruco_detect's PnP finds. It detects with OpenCV's pictures: for an official
    AprilTag print, OpenCV's corner 0 is the print's bottom-right (turned by 180 deg)."""
    corners = OPENCV_CORNERS * (np.array([-1.0, -1.0, 1.0]) if printed_official else 1.0)
    seen = np.array([camera_T_marker.apply(p) for p in corners])
    return rigid_fit(ARUCO_DETECT_OBJECT_POINTS.astype(float), seen)


def assert_same(a: Transform3D, b: Transform3D, tol: float = 1e-9):
    np.testing.assert_allclose(a.rotation, b.rotation, atol=tol)
    np.testing.assert_allclose(a.translation, b.translation, atol=tol)


def raw(pose: Transform3D, marker_id=1, sizes=(SIDE,), frame="camera_optical_frame", confidence=0, ids=None):
    t = tuple(float(v) for v in pose.translation)
    return RawDetection(tuple(ids) if ids is not None else (marker_id,), sizes, t,
                        quaternion_from_rotation(pose.rotation), frame, confidence)


APRILTAG_RULES = RelayRules(APRILTAG_ROS_OFFICIAL_IMAGES, False)    # the marker sheet's prints
FIDUCIAL_RULES = RelayRules(ARUCO_DETECT_OFFICIAL_IMAGES, False)


# -- conventions ---------------------------------------------------------------------------
def test_the_known_pose_is_a_marker_facing_the_camera():
    pose = known_marker_pose()
    assert 0.6 < pose.translation[2] < 1.0                  # in front, about the approach distance
    assert pose.rotation[:, 2] @ -pose.translation > 0     # its z points toward the camera
    assert pose.rotation[1, 1] < -0.9                       # its y (up) is the camera's -y (down)


def test_which_detector_turns_the_marker_by_180_deg_about_its_normal():
    assert detector_T_marker(APRILTAG_ROS_OFFICIAL_IMAGES, printed_official_images=False) is TURN_ABOUT_NORMAL
    assert detector_T_marker(APRILTAG_ROS_OFFICIAL_IMAGES, printed_official_images=True) is IDENTITY
    assert detector_T_marker(ARUCO_DETECT_OFFICIAL_IMAGES, printed_official_images=False) is IDENTITY
    assert detector_T_marker(ARUCO_DETECT_OFFICIAL_IMAGES, printed_official_images=True) is TURN_ABOUT_NORMAL
    # ArUco families have one picture, OpenCV's, whatever was said about AprilTag images.
    assert detector_T_marker(False, True, apriltag_family=False) is IDENTITY
    np.testing.assert_allclose(TURN_ABOUT_NORMAL.compose(TURN_ABOUT_NORMAL).rotation, np.eye(3))


@pytest.mark.parametrize("printed_official", [False, True])
@pytest.mark.parametrize("marker_id", [0, 1, 2])
def test_apriltag_ros_reports_converted_back_to_the_known_pose(printed_official, marker_id):
    truth = known_marker_pose(marker_id)
    reported = reported_by_apriltag_ros(truth, printed_official)
    rules = RelayRules(APRILTAG_ROS_OFFICIAL_IMAGES, printed_official)
    assert_same(marker_pose(reported, rules.turn(STATION)), truth)
    assert_same(detected_pose(truth, rules.turn(STATION)), reported)      # what the stand-in sends
    # apriltag_ros's z also points out of the tag toward the camera, either way it was printed.
    assert reported.rotation[:, 2] @ -reported.translation > 0
    result = relay_frame([raw(reported, marker_id)], STATIONS, rules)
    assert not result.problems
    assert_same(result.markers[0].camera_T_marker, truth, 1e-9)


@pytest.mark.parametrize("printed_official", [False, True])
def test_aruco_detect_reports_converted_back_to_the_known_pose(printed_official):
    truth = known_marker_pose(0, lateral=-0.12, turned=-0.3)
    reported = reported_by_aruco_detect(truth, printed_official)
    if not printed_official:
        assert_same(reported, truth)            # OpenCV's frame is ours
    rules = RelayRules(ARUCO_DETECT_OFFICIAL_IMAGES, printed_official)
    result = relay_frame([raw(reported, 0, sizes=None)], STATIONS, rules)
    assert not result.problems
    assert_same(result.markers[0].camera_T_marker, truth, 1e-9)


def test_a_tag_left_turned_by_180_deg_would_put_the_station_upside_down():
    """Why the turn matters: taken as it is, apriltag_ros's pose of a tag from the marker sheet
    has the marker's up axis pointing down, 180 deg from the truth about the face normal."""
    truth = known_marker_pose()
    reported = reported_by_apriltag_ros(truth, printed_official=False)
    assert reported.rotation[1, 1] > 0.9                    # its y is the camera's +y: down
    untouched = relay_frame([raw(reported)], STATIONS, RelayRules(True, True)).markers[0].camera_T_marker
    relative = truth.rotation.T @ untouched.rotation
    assert math.degrees(math.acos((np.trace(relative) - 1.0) / 2.0)) == pytest.approx(180.0, abs=1e-6)
    np.testing.assert_allclose(relative[:, 2], [0.0, 0.0, 1.0], atol=1e-9)   # about the normal


def test_a_detector_whose_z_points_into_the_marker_is_caught():
    """A frame with z into the tag (the raw AprilTag library's, y down) is dropped as facing away."""
    truth = known_marker_pose()
    into = Transform3D(truth.rotation @ np.diag([1.0, -1.0, -1.0]), truth.translation)
    result = relay_frame([raw(into, sizes=None)], STATIONS, FIDUCIAL_RULES)
    assert result.markers == [] and [p.reason for p in result.problems] == ["facing_away"]


# The AprilTag library's tag36h11 (tag36h11.c): where each code bit sits in the 8 x 8 modules
# inside the white border (bit 0 = the code's most significant), and the codes of ids 0 and 1; a
# 1 bit is a white module, row y from the top, column x from the left of the official image.
TAG36H11_BIT_X = [1, 2, 3, 4, 5, 2, 3, 4, 3, 6, 6, 6, 6, 6, 5, 5, 5, 4, 6, 5, 4, 3, 2, 5, 4, 3, 4,
                  1, 1, 1, 1, 1, 2, 2, 2, 3]
TAG36H11_BIT_Y = [1, 1, 1, 1, 1, 2, 2, 2, 3, 1, 2, 3, 4, 5, 2, 3, 4, 3, 6, 6, 6, 6, 6, 5, 5, 5, 4,
                  6, 5, 4, 3, 2, 5, 4, 3, 4]
TAG36H11_CODES = {0: 0x0000000D7E00984B, 1: 0x0000000DDA664CA7}


@pytest.mark.parametrize("marker_id", sorted(TAG36H11_CODES))
def test_the_marker_sheets_apriltags_are_the_official_images_turned_by_180_deg(marker_id):
    """The premise of ``official_apriltag_images: false``: OpenCV's DICT_APRILTAG_36h11 picture
    (what leela_docking.tools.marker_sheet prints) is the AprilTag library's turned by 180 deg."""
    marker_sheet = pytest.importorskip("leela_docking.tools.marker_sheet")
    pytest.importorskip("cv2")
    official = np.ones((8, 8), dtype=bool)            # black border
    for i, (x, y) in enumerate(zip(TAG36H11_BIT_X, TAG36H11_BIT_Y)):
        official[y, x] = not (TAG36H11_CODES[marker_id] >> (35 - i)) & 1
    printed = np.array(marker_sheet.marker_pattern("DICT_APRILTAG_36h11", marker_id))
    assert not (printed == official).all()
    assert (printed == np.rot90(official, 2)).all()


# -- a frame of detections -----------------------------------------------------------------
def test_good_detections_pass_in_order_with_their_frame_and_confidence():
    dets = [raw(known_marker_pose(i), i, confidence=10 * i) for i in (2, 0, 1)]
    result = relay_frame(dets, STATIONS, APRILTAG_RULES)
    assert result.problems == []
    assert [(m.marker_id, m.frame_id, m.confidence) for m in result.markers] == [
        (2, "camera_optical_frame", 20), (0, "camera_optical_frame", 0), (1, "camera_optical_frame", 10)]


def test_an_empty_frame_is_no_problem():
    assert relay_frame([], STATIONS, APRILTAG_RULES) == ([], [])


def test_the_camera_frame_parameter_replaces_the_messages():
    rules = APRILTAG_RULES._replace(camera_frame="leela2/camera_optical_frame")
    result = relay_frame([raw(known_marker_pose(), frame="")], STATIONS, rules)
    assert result.markers[0].frame_id == "leela2/camera_optical_frame"


NAN, INF = float("nan"), float("inf")
GOOD = known_marker_pose()


def _detected(**changes):
    d = raw(detected_pose(GOOD, TURN_ABOUT_NORMAL))
    return d._replace(**changes)


@pytest.mark.parametrize("detection, reason", [
    (_detected(ids=()), "empty_id"),
    (_detected(ids=(0, 1, 2), sizes=(SIDE, SIDE, SIDE)), "bundle"),
    (_detected(ids=(-3,)), "negative_id"),
    (_detected(ids=(42,)), "unknown_id"),
    (_detected(sizes=()), "bad_size"),
    (_detected(sizes=(SIDE, SIDE)), "bad_size"),
    (_detected(sizes=(NAN,)), "bad_size"),
    (_detected(sizes=(0.0,)), "bad_size"),
    (_detected(sizes=(-SIDE,)), "bad_size"),
    (_detected(sizes=(SIDE + 0.0015,)), "size_mismatch"),
    (_detected(sizes=(0.1,)), "size_mismatch"),
    (_detected(translation=(NAN, 0.0, 1.0)), "bad_pose"),
    (_detected(translation=(0.0, INF, 1.0)), "bad_pose"),
    (_detected(quaternion=(0.0, 0.0, NAN, 1.0)), "bad_pose"),
    (_detected(quaternion=(0.0, 0.0, 0.0, 0.0)), "bad_pose"),
    (_detected(quaternion=(0.0, 0.0, 0.0, 0.5)), "bad_pose"),
    (_detected(translation=(0.0, 0.0)), "bad_pose"),
    (_detected(frame_id=""), "no_frame"),
    (_detected(translation=(0.0, 0.0, -0.8)), "behind_camera"),
    (_detected(translation=(0.0, 0.0, 0.0)), "behind_camera"),
], ids=lambda v: v if isinstance(v, str) else "")
def test_bad_input_is_dropped_by_name(detection, reason):
    result = relay_frame([detection, _detected(ids=(0,), translation=(0.1, 0.0, 0.8))], STATIONS, APRILTAG_RULES)
    assert [p.reason for p in result.problems] == [reason]
    assert [m.marker_id for m in result.markers] == [0]      # the rest of the frame is relayed
    assert result.problems[0].text


def test_sizes_within_the_tolerance_pass():
    for size in (SIDE - 0.0009, SIDE + 0.0009):
        assert relay_frame([_detected(sizes=(size,))], STATIONS, APRILTAG_RULES).problems == []
    strict = APRILTAG_RULES._replace(size_tolerance=0.0)
    assert [p.reason for p in relay_frame([_detected(sizes=(SIDE + 1e-6,))], STATIONS, strict).problems] == ["size_mismatch"]


def test_a_nearly_unit_quaternion_is_normalised():
    q = tuple(1.005 * c for c in _detected().quaternion)
    result = relay_frame([_detected(quaternion=q)], STATIONS, APRILTAG_RULES)
    assert result.problems == []
    assert_same(result.markers[0].camera_T_marker, GOOD, 1e-9)


def test_an_id_seen_twice_is_dropped_both_times():
    dets = [_detected(), _detected(translation=(0.2, 0.0, 0.9)), _detected(ids=(2,))]
    result = relay_frame(dets, STATIONS, APRILTAG_RULES)
    assert [m.marker_id for m in result.markers] == [2]
    assert [p.reason for p in result.problems] == ["duplicate_id", "duplicate_id"]


def test_the_view_angle_limit():
    # The marker seen 80 deg off its normal: within 85, not within 70.
    tilt = math.radians(80.0)
    r = np.array([[math.cos(tilt), 0.0, -math.sin(tilt)], [0.0, -1.0, 0.0], [-math.sin(tilt), 0.0, -math.cos(tilt)]])
    pose = Transform3D(r, np.array([0.0, 0.0, 1.0]))
    assert relay_frame([raw(pose, sizes=None)], STATIONS, FIDUCIAL_RULES).problems == []
    narrow = FIDUCIAL_RULES._replace(max_view_angle=math.radians(70.0))
    assert [p.reason for p in relay_frame([raw(pose, sizes=None)], STATIONS, narrow).problems] == ["facing_away"]


# -- confidence, sizes, parameters -----------------------------------------------------------
def test_confidence_from_aruco_detects_image_error():
    assert confidence_from_image_error(0.0, 2.0) == 100
    assert confidence_from_image_error(1.0, 2.0) == 50        # 1 px RMS of 2
    assert confidence_from_image_error(4.0, 2.0) == 0
    assert confidence_from_image_error(100.0, 2.0) == 0
    assert confidence_from_image_error(NAN, 2.0) == 0
    assert confidence_from_image_error(-1.0, 2.0) == 0


def test_the_detectors_marker_size_is_checked_against_every_station():
    assert check_detector_size(0.05, STATIONS, 0.001) is None
    assert check_detector_size(0.0505, STATIONS, 0.001) is None
    problem = check_detector_size(0.14, STATIONS, 0.001)    # aruco_detect's default fiducial_len
    assert "room301" in problem and "room301_middle" in problem
    for bad in (0, -0.05, NAN, "0.05", True, None):
        assert "must be a marker side" in check_detector_size(bad, STATIONS, 0.001)


@pytest.mark.parametrize("cls, checks", [(AprilTagRelayParams, APRILTAG_RELAY_CHECKS),
                                         (FiducialRelayParams, FIDUCIAL_RELAY_CHECKS)])
def test_relay_parameters_are_checked_by_name(cls, checks):
    assert dataclass_from_params(cls, {}, checks=checks) == cls()
    for source, name in [({"size_tolerance": -0.001}, "size_tolerance"),
                         ({"max_view_angle_deg": 120.0}, "max_view_angle_deg"),
                         ({"max_view_angle_deg": 0.0}, "max_view_angle_deg"),
                         ({"warn_period": 0.0}, "warn_period"),
                         ({"official_apriltag_images": "yes"}, "official_apriltag_images"),
                         ({"input_topic": ""}, "input_topic"),
                         ({"output_topc": "x"}, "output_topc")]:
        with pytest.raises(ConfigError, match=f"'~{name}'"):
            dataclass_from_params(cls, source, prefix="~", checks=checks)


def test_fiducial_relay_reprojection_limit_is_positive():
    with pytest.raises(ConfigError, match="max_reprojection_error"):
        dataclass_from_params(FiducialRelayParams, {"max_reprojection_error": 0.0}, checks=FIDUCIAL_RELAY_CHECKS)
