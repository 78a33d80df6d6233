"""The relays' message code (leela_docking.ros.detector_relays) with the generated messages of
the stand-in packages (test/msg_packages), and the stand-ins against upstream's MD5 sums."""
import math
import pkgutil

import pytest

import leela_docking

pytest.importorskip("rospy")
# The source tree comes first on sys.path (conftest): the generated leela_docking.msg is in the
# catkin devel space's leela_docking folder, which the source package's path is extended by.
leela_docking.__path__ = pkgutil.extend_path(leela_docking.__path__, "leela_docking")
pytest.importorskip("leela_docking.msg")
apriltag_msg = pytest.importorskip("apriltag_ros.msg")
fiducial_msg = pytest.importorskip("fiducial_msgs.msg")

from std_msgs.msg import Header  # noqa: E402

from leela_docking.camera.relay_conventions import (APRILTAG_ROS_OFFICIAL_IMAGES,  # noqa: E402
                                                    ARUCO_DETECT_OFFICIAL_IMAGES, RelayRules, relay_frame)
from leela_docking.core.geometry import quaternion_from_rotation  # noqa: E402
from leela_docking.msg import ArMarker, ArMarkers  # noqa: E402
from leela_docking.ros.conversions import pose_from_transform3d, transform3d_from_pose  # noqa: E402
from leela_docking.ros.detector_relays import (MissingMessagePackage, apriltag_array_from_markers,  # noqa: E402
                                               ar_markers, import_messages, raw_from_apriltag,
                                               raw_from_fiducial)
from test_relay_conventions import STATIONS, assert_same, known_marker_pose, reported_by_apriltag_ros  # noqa: E402

import rospy  # noqa: E402

# MD5 sums of upstream's generated messages (apriltag_ros 3.2, fiducial_msgs 0.12): a stand-in
# with another sum could not talk to the real nodes.
UPSTREAM_MD5 = {
    "apriltag_ros/AprilTagDetectionArray": "2b6c03434883a5c9897c13b5594dbd91",
    "fiducial_msgs/FiducialTransformArray": "a9391b25df2859cb1ae6fa6ee45ef075",
    "fiducial_msgs/FiducialArray": "fd851a0658e8a35a4d4f80b76d9f17a0",
    "fiducial_msgs/FiducialMapEntryArray": "f3d7e1cb2717bda61be54acdb77f4f79",
    "fiducial_msgs/InitializeMap": "af3be60cc8712d87e234a795a01490e4",
}


def _class(name):
    package, msg = name.split("/")
    if msg == "InitializeMap":
        from fiducial_msgs.srv import InitializeMap
        return InitializeMap
    return getattr({"apriltag_ros": apriltag_msg, "fiducial_msgs": fiducial_msg}[package], msg)


@pytest.mark.parametrize("name", sorted(UPSTREAM_MD5))
def test_the_stand_in_messages_are_upstreams(name):
    assert _class(name)._md5sum == UPSTREAM_MD5[name]


def test_the_fields_the_relays_read():
    d = apriltag_msg.AprilTagDetection()
    assert d.__slots__ == ["id", "size", "pose"]
    assert d._slot_types == ["int32[]", "float64[]", "geometry_msgs/PoseWithCovarianceStamped"]
    assert apriltag_msg.AprilTagDetectionArray.__slots__ == ["header", "detections"]
    f = fiducial_msg.FiducialTransform()
    assert f.__slots__ == ["fiducial_id", "transform", "image_error", "object_error", "fiducial_area"]
    assert fiducial_msg.FiducialTransformArray.__slots__ == ["header", "image_seq", "transforms"]


def test_import_messages_names_a_missing_package():
    (array,) = import_messages("apriltag_ros", ("AprilTagDetectionArray",))
    assert array is apriltag_msg.AprilTagDetectionArray
    with pytest.raises(MissingMessagePackage, match="'no_such_detector_msgs' is not installed"):
        import_messages("no_such_detector_msgs", ("Detections",))
    with pytest.raises(MissingMessagePackage, match="apriltag-ros"):
        import_messages("apriltag_ros", ("NoSuchMessage",))


def _header(frame="camera_optical_frame", t=12.5):
    return Header(stamp=rospy.Time.from_sec(t), frame_id=frame)


def _apriltag_detection(marker_id, pose, size=0.05, frame="camera_optical_frame"):
    d = apriltag_msg.AprilTagDetection()
    d.id, d.size = list(marker_id) if isinstance(marker_id, list) else [marker_id], [size]
    d.pose.header = _header(frame)
    d.pose.pose.pose = pose_from_transform3d(pose)
    return d


def test_apriltag_detections_become_raw_detections():
    reported = reported_by_apriltag_ros(known_marker_pose(1), printed_official=False)
    msg = apriltag_msg.AprilTagDetectionArray(header=_header())
    msg.detections = [_apriltag_detection(1, reported), _apriltag_detection([0, 1, 2], reported, frame="")]
    msg.detections[1].size = [0.05, 0.05, 0.05]
    raw = raw_from_apriltag(msg)
    assert [r.ids for r in raw] == [(1,), (0, 1, 2)]
    assert raw[0].sizes == (0.05,) and raw[1].frame_id == "camera_optical_frame"   # the array's
    assert raw[0].translation == pytest.approx(tuple(reported.translation))
    result = relay_frame(raw, STATIONS, RelayRules(APRILTAG_ROS_OFFICIAL_IMAGES, False))
    assert [p.reason for p in result.problems] == ["bundle"]
    out = ar_markers(msg.header, result.markers)
    assert out.header.stamp == msg.header.stamp and out.header.frame_id == "camera_optical_frame"
    (m,) = out.markers
    assert (m.id, m.confidence, m.pose.header.frame_id) == (1, 0, "camera_optical_frame")
    assert_same(transform3d_from_pose(m.pose.pose), known_marker_pose(1), 1e-9)


def test_fiducial_transforms_become_raw_detections():
    truth = known_marker_pose(2)
    msg = fiducial_msg.FiducialTransformArray(header=_header(), image_seq=7)
    f = fiducial_msg.FiducialTransform(fiducial_id=2, image_error=1.0, object_error=0.001, fiducial_area=900.0)
    f.transform.translation.x, f.transform.translation.y, f.transform.translation.z = truth.translation
    (f.transform.rotation.x, f.transform.rotation.y, f.transform.rotation.z,
     f.transform.rotation.w) = quaternion_from_rotation(truth.rotation)
    msg.transforms = [f]
    (raw,) = raw_from_fiducial(msg, 2.0)
    assert raw.ids == (2,) and raw.sizes is None and raw.confidence == 50
    result = relay_frame([raw], STATIONS, RelayRules(ARUCO_DETECT_OFFICIAL_IMAGES, False))
    out = ar_markers(msg.header, result.markers)
    assert [(m.id, m.confidence) for m in out.markers] == [(2, 50)]
    assert_same(transform3d_from_pose(out.markers[0].pose.pose), truth, 1e-9)


def test_an_empty_frame_is_forwarded_empty():
    out = ar_markers(_header(t=3.0), [])
    assert out.markers == [] and out.header.stamp.to_sec() == 3.0
    assert out.header.frame_id == "camera_optical_frame"
    assert ar_markers(_header(frame=""), [], camera_frame="leela2/camera_optical_frame").header.frame_id \
        == "leela2/camera_optical_frame"


@pytest.mark.parametrize("printed_official", [False, True])
def test_what_apriltag_ros_would_publish_relays_back_to_the_markers(printed_official):
    rules = RelayRules(APRILTAG_ROS_OFFICIAL_IMAGES, printed_official)
    markers = ArMarkers(header=_header())
    for i in (0, 1, 2, 99):                       # 99: no station's, left out as apriltag_ros does
        m = ArMarker(header=markers.header, id=i)
        m.pose.header = markers.header
        m.pose.pose = pose_from_transform3d(known_marker_pose(i if i < 3 else 1))
        markers.markers.append(m)
    array = apriltag_array_from_markers(markers, STATIONS, rules, apriltag_msg.AprilTagDetectionArray,
                                        apriltag_msg.AprilTagDetection)
    assert [list(d.id) for d in array.detections] == [[0], [1], [2]]
    assert [list(d.size) for d in array.detections] == [[0.05]] * 3
    if not printed_official:      # what apriltag_ros's PnP would find on the marker sheet's print
        assert_same(transform3d_from_pose(array.detections[1].pose.pose.pose),
                    reported_by_apriltag_ros(known_marker_pose(1), False), 1e-9)
    result = relay_frame(raw_from_apriltag(array), STATIONS, rules)
    assert result.problems == []
    for m, i in zip(result.markers, (0, 1, 2)):
        assert m.marker_id == i
        assert_same(m.camera_T_marker, known_marker_pose(i), 1e-9)
    assert math.isclose(array.header.stamp.to_sec(), 12.5)
