#!/usr/bin/env python3
"""rostest node (detector_relays.test): the detector relays with a real roscore.

- apriltag_relay (/apriltag): apriltag_ros/AprilTagDetectionArray in, ArMarkers out with the
  tags' ids and poses in our convention (the marker sheet's tags, which apriltag_ros reports
  turned by 180 deg about their normal), stamped as the input; an empty array gives an empty
  ArMarkers; bundles, NaN poses, empty, negative, unknown and duplicate ids and a wrong tag size
  are dropped, counted on /diagnostics, and the relay goes on.
- fiducial_relay (/aruco): fiducial_msgs/FiducialTransformArray likewise (OpenCV's frame: no turn),
  confidence from image_error.
- Start-up: a wrong parameter, an aruco_detect fiducial_len other than the stations' marker size
  and a missing message package each stop a relay with exit code 1 and a message naming it.
"""
import os
import subprocess
import sys
import threading
import unittest

import rosgraph
import roslib.packages
import rospy
import rostest
from apriltag_ros.msg import AprilTagDetection, AprilTagDetectionArray
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fiducial_msgs.msg import FiducialTransform, FiducialTransformArray
from geometry_msgs.msg import Point, Pose, Quaternion

from leela_docking.msg import ArMarkers
from leela_docking.ros.conversions import transform3d_from_pose

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from wall_wait import wait_until

FRAME = "camera_optical_frame"
SIZE = 0.05      # m, config/stations.yaml's marker_size
NAN = float("nan")
# A marker ahead of the camera, facing it, in our convention (x right, y up, z toward the
# camera): turned by pi about the camera's x axis.
OURS = (1.0, 0.0, 0.0, 0.0)
# The same marker as apriltag_ros reports it when printed from OpenCV's pictures (the marker
# sheet): its x and y reversed, i.e. turned by pi about the camera's y axis.
APRILTAG_ROS_REPORTS = (0.0, 1.0, 0.0, 0.0)


def pose(x, y, z, q):
    return Pose(Point(x, y, z), Quaternion(*q))


def tag(ids, p, sizes=None, frame=FRAME):
    d = AprilTagDetection()
    d.id = list(ids)
    d.size = list(sizes if sizes is not None else [SIZE] * len(ids))
    d.pose.header.frame_id = frame
    d.pose.pose.pose = p
    return d


def fiducial(marker_id, p, image_error=0.25):
    f = FiducialTransform(fiducial_id=marker_id, image_error=image_error, object_error=0.001,
                          fiducial_area=400.0)
    f.transform.translation.x, f.transform.translation.y, f.transform.translation.z = (
        p.position.x, p.position.y, p.position.z)
    f.transform.rotation = p.orientation
    return f


class Relay:
    """One relay under test: its input publisher, its ArMarkers by stamp, its diagnostics."""

    def __init__(self, ns, input_topic, msg_type, node):
        self.node = node
        self.status_name = f"{ns}/{node}: {node}"
        self.lock = threading.Lock()
        self.by_stamp = {}
        self.status = None
        self.pub = rospy.Publisher(f"/{ns}/{input_topic}", msg_type, queue_size=10)
        self.sub = rospy.Subscriber(f"/{ns}/ar_pose_marker", ArMarkers, self._on_markers, queue_size=50)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self._on_diagnostics, queue_size=20)
        wait_until(lambda: self.pub.get_num_connections() > 0, f"{node} to subscribe", 30.0)
        wait_until(lambda: self.sub.get_num_connections() > 0, f"{node}'s ar_pose_marker connected", 30.0)

    def _on_markers(self, msg):
        with self.lock:
            self.by_stamp[msg.header.stamp.to_nsec()] = msg

    def _on_diagnostics(self, msg):
        for s in msg.status:
            if s.name == self.status_name:
                with self.lock:
                    self.status = (s.level, s.message, {v.key: v.value for v in s.values})

    def relay(self, msg, stamp) -> ArMarkers:
        """Publish ``msg`` stamped ``stamp``; the relay's ArMarkers of the same stamp."""
        msg.header.stamp = stamp
        msg.header.frame_id = msg.header.frame_id or FRAME
        self.pub.publish(msg)
        wait_until(lambda: stamp.to_nsec() in self.by_stamp, f"{self.node}'s ArMarkers of {stamp.to_sec()}", 10.0)
        with self.lock:
            return self.by_stamp[stamp.to_nsec()]

    def value(self, key):
        with self.lock:
            return None if self.status is None else self.status[2].get(key)


class DetectorRelays(unittest.TestCase):
    apriltag: Relay = None
    aruco: Relay = None
    seconds = 100

    @classmethod
    def setUpClass(cls):
        cls.apriltag = Relay("apriltag", "tag_detections", AprilTagDetectionArray, "apriltag_relay")
        cls.aruco = Relay("aruco", "fiducial_transforms", FiducialTransformArray, "fiducial_relay")

    def stamp(self):
        DetectorRelays.seconds += 1
        return rospy.Time(DetectorRelays.seconds, 250)

    def assert_marker(self, marker, marker_id, xyz, q=OURS, frame=FRAME):
        self.assertEqual(marker.id, marker_id)
        self.assertEqual(marker.pose.header.frame_id, frame)
        expected = transform3d_from_pose(pose(*xyz, q))
        got = transform3d_from_pose(marker.pose.pose)
        for a, b in zip(got.translation, expected.translation):
            self.assertAlmostEqual(a, b, places=9)
        for row_a, row_b in zip(got.rotation, expected.rotation):
            for a, b in zip(row_a, row_b):
                self.assertAlmostEqual(a, b, places=9)
        # z toward the camera: the face is seen.
        self.assertLess(float(got.rotation[:, 2] @ got.translation), 0.0)

    # -- apriltag_relay ------------------------------------------------------------------
    def test_apriltag_tags_in_our_convention(self):
        msg = AprilTagDetectionArray()
        msg.detections = [tag([0], pose(0.10, -0.05, 0.8, APRILTAG_ROS_REPORTS)),
                          tag([1], pose(0.00, -0.05, 0.8, APRILTAG_ROS_REPORTS)),
                          tag([2], pose(-0.10, -0.05, 0.8, APRILTAG_ROS_REPORTS))]
        stamp = self.stamp()
        out = self.apriltag.relay(msg, stamp)
        self.assertEqual(out.header.stamp, stamp)
        self.assertEqual(out.header.frame_id, FRAME)
        self.assertEqual([m.id for m in out.markers], [0, 1, 2])
        for m, x in zip(out.markers, (0.10, 0.0, -0.10)):
            self.assert_marker(m, m.id, (x, -0.05, 0.8))
            self.assertEqual(m.header.stamp, stamp)

    def test_apriltag_empty_frame_is_forwarded_empty(self):
        stamp = self.stamp()
        out = self.apriltag.relay(AprilTagDetectionArray(), stamp)
        self.assertEqual((out.markers, out.header.stamp, out.header.frame_id), ([], stamp, FRAME))

    def test_apriltag_bad_input_is_dropped_and_counted(self):
        good = tag([1], pose(0.0, 0.0, 0.7, APRILTAG_ROS_REPORTS))
        msg = AprilTagDetectionArray()
        msg.detections = [
            tag([0, 1, 2], pose(0.0, 0.0, 0.7, APRILTAG_ROS_REPORTS)),           # a bundle
            tag([], pose(0.0, 0.0, 0.7, APRILTAG_ROS_REPORTS), sizes=[]),        # no id
            tag([-4], pose(0.0, 0.0, 0.7, APRILTAG_ROS_REPORTS)),                # negative id
            tag([77], pose(0.0, 0.0, 0.7, APRILTAG_ROS_REPORTS)),                # no station's
            tag([0], pose(NAN, 0.0, 0.7, APRILTAG_ROS_REPORTS)),                 # NaN pose
            tag([2], pose(0.1, 0.0, 0.7, APRILTAG_ROS_REPORTS), sizes=[0.08]),   # wrong size
            tag([3], pose(0.1, 0.0, 0.7, (0.0, 0.0, 0.0, 0.0))),                 # no rotation
            tag([4], pose(0.1, 0.0, 0.7, (0.0, 0.0, 0.0, 1.0))),                 # z away: faces away
            tag([5], pose(0.1, 0.0, 0.7, APRILTAG_ROS_REPORTS)),                 # seen twice ...
            tag([5], pose(-0.1, 0.0, 0.7, APRILTAG_ROS_REPORTS)),                # ... in a frame
            good,
        ]
        out = self.apriltag.relay(msg, self.stamp())
        self.assertEqual([m.id for m in out.markers], [1])
        self.assert_marker(out.markers[0], 1, (0.0, 0.0, 0.7))
        # Only bad input: an empty frame, and the relay is still there for the next one.
        bad = AprilTagDetectionArray()
        bad.detections = [tag([1], pose(0.0, 0.0, -0.7, APRILTAG_ROS_REPORTS))]
        self.assertEqual(self.apriltag.relay(bad, self.stamp()).markers, [])
        again = AprilTagDetectionArray()
        again.detections = [good]
        self.assertEqual([m.id for m in self.apriltag.relay(again, self.stamp()).markers], [1])
        expected = {"bundle": 1, "empty_id": 1, "negative_id": 1, "unknown_id": 1, "bad_pose": 2,
                    "size_mismatch": 1, "facing_away": 1, "duplicate_id": 2, "behind_camera": 1}

        def counted():
            return all(int(self.apriltag.value(f"dropped: {k}") or 0) >= n for k, n in expected.items())
        wait_until(counted, f"the drops {expected} on /diagnostics", 10.0)
        self.assertGreaterEqual(int(self.apriltag.value("markers relayed")), 2)

    # -- fiducial_relay ------------------------------------------------------------------
    def test_fiducial_transforms_in_our_convention(self):
        msg = FiducialTransformArray(image_seq=12)
        msg.transforms = [fiducial(4, pose(0.02, -0.04, 1.2, OURS), image_error=0.0),
                          fiducial(3, pose(0.12, -0.04, 1.2, OURS), image_error=1.0)]
        stamp = self.stamp()
        out = self.aruco.relay(msg, stamp)
        self.assertEqual((out.header.stamp, out.header.frame_id), (stamp, FRAME))
        self.assertEqual([(m.id, m.confidence) for m in out.markers], [(4, 100), (3, 50)])
        self.assert_marker(out.markers[0], 4, (0.02, -0.04, 1.2))
        self.assert_marker(out.markers[1], 3, (0.12, -0.04, 1.2))

    def test_fiducial_empty_frame_is_forwarded_empty(self):
        stamp = self.stamp()
        out = self.aruco.relay(FiducialTransformArray(), stamp)
        self.assertEqual((out.markers, out.header.stamp), ([], stamp))

    def test_fiducial_bad_input_is_dropped_and_counted(self):
        msg = FiducialTransformArray()
        msg.transforms = [fiducial(-1, pose(0.0, 0.0, 1.0, OURS)),
                          fiducial(250, pose(0.0, 0.0, 1.0, OURS)),
                          fiducial(0, pose(0.0, NAN, 1.0, OURS)),
                          fiducial(2, pose(0.0, 0.0, 1.0, APRILTAG_ROS_REPORTS)),   # our y down: fine
                          fiducial(1, pose(0.0, 0.0, 1.0, (0.0, 0.0, 0.0, 1.0)))]   # faces away
        out = self.aruco.relay(msg, self.stamp())
        self.assertEqual([m.id for m in out.markers], [2])
        expected = {"negative_id": 1, "unknown_id": 1, "bad_pose": 1, "facing_away": 1}
        wait_until(lambda: all(int(self.aruco.value(f"dropped: {k}") or 0) >= n for k, n in expected.items()),
                   f"the drops {expected} on /diagnostics", 10.0)
        with self.aruco.lock:
            level, message, _ = self.aruco.status
        self.assertIn(level, (DiagnosticStatus.OK, DiagnosticStatus.WARN))   # WARN right after a drop

    # -- start-up ------------------------------------------------------------------------
    def run_node(self, node, ns, *args, hide=None):
        path = roslib.packages.find_node("leela_docking", node)[0]
        if hide:   # the node started with the message package ``hide`` not importable
            command = [sys.executable, "-c", "import runpy, sys; sys.modules[sys.argv[1]] = None; "
                       "sys.argv = sys.argv[2:]; runpy.run_path(sys.argv[0], run_name='__main__')",
                       hide, path]
        else:
            command = [sys.executable, path]
        result = subprocess.run(command + [f"__ns:={ns}", *args], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, timeout=60, universal_newlines=True)
        return result.returncode, result.stdout

    def test_start_up_errors_stop_the_relay_naming_the_problem(self):
        code, out = self.run_node("apriltag_relay", "/startup_a", "_max_view_angle_deg:=120.0")
        self.assertEqual(code, 1, out)
        self.assertIn("/startup_a/apriltag_relay/max_view_angle_deg", out)
        code, out = self.run_node("apriltag_relay", "/startup_b", "_official_apriltag_imges:=true")
        self.assertEqual(code, 1, out)
        self.assertIn("official_apriltag_imges", out)
        rospy.set_param("/startup_c/aruco_detect/fiducial_len", 0.14)   # aruco_detect's default
        code, out = self.run_node("fiducial_relay", "/startup_c")
        self.assertEqual(code, 1, out)
        self.assertIn("/startup_c/aruco_detect/fiducial_len", out)
        self.assertIn("room301", out)
        code, out = self.run_node("apriltag_relay", "/startup_d", hide="apriltag_ros")
        self.assertEqual(code, 1, out)
        self.assertIn("'apriltag_ros' is not installed", out)
        code, out = self.run_node("fiducial_relay", "/startup_e", hide="fiducial_msgs")
        self.assertEqual(code, 1, out)
        self.assertIn("'fiducial_msgs' is not installed", out)
        # The relays of the launch file are still running.
        master = rosgraph.Master(rospy.get_name())
        nodes = {n for _, subs in master.getSystemState()[1] for n in subs}
        self.assertTrue({"/apriltag/apriltag_relay", "/aruco/fiducial_relay"} <= nodes, nodes)


if __name__ == "__main__":
    rospy.init_node("test_detector_relays")
    rostest.rosrun("leela_docking", "detector_relays", DetectorRelays, sys.argv)
