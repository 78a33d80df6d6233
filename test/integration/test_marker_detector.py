#!/usr/bin/env python3
"""rostest node: nodes/marker_detector on synthetic 1280x720 renders of the station face.

- Without camera_info, frames are dropped (nothing on /ar_pose_marker) and counted.
- With it, a render of room301 at 0.8 m gives markers 0, 1, 2 at their true poses (camera
  optical frame, within 1 cm and 2 deg), and the station's tf.
- A frame of unsupported encoding and a camera_info with a zero focal length drop frames
  (counted in /diagnostics); good input afterwards is processed again, the node never dies.
"""
import math
import os
import sys
import threading
import unittest

import numpy as np
import rosnode
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, Image

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unit"))
import test_camera as synth  # noqa: E402  (the tiny renderer of the unit tests)

from leela_docking.camera.pnp import rotation_angle  # noqa: E402
from leela_docking.msg import ArMarkers  # noqa: E402
from leela_docking.ros.conversions import transform3d_from_pose  # noqa: E402

FRAME = "camera_optical_frame"


def camera_info(fx=None):
    k = synth.CAMERA.matrix
    msg = CameraInfo()
    msg.header.frame_id = FRAME
    msg.width, msg.height = synth.WIDTH, synth.HEIGHT
    msg.distortion_model = "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = list(k.reshape(-1)) if fx is None else [fx, 0, k[0, 2], 0, fx, k[1, 2], 0, 0, 1]
    msg.P = [msg.K[0], 0, msg.K[2], 0, 0, msg.K[4], msg.K[5], 0, 0, 0, 1, 0]
    return msg


def image(gray, encoding="mono8", pad=16):
    h, w = gray.shape
    msg = Image()
    msg.header.frame_id = FRAME
    msg.height, msg.width = h, w
    msg.encoding = encoding
    if encoding == "bgr8":
        rows = np.repeat(gray[:, :, None], 3, axis=2).reshape(h, -1)
    else:
        rows = gray
    rows = np.hstack([rows, np.zeros((h, pad), np.uint8)])
    msg.step = rows.shape[1]
    msg.data = rows.tobytes()
    return msg


class MarkerDetectorTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.truth = synth.view(0.8, 10.0, 3.0)
        cls.gray = synth.render(cls.truth)
        cls.lock = threading.Lock()
        cls.received = []
        cls.diagnostics = {}
        rospy.Subscriber("/ar_pose_marker", ArMarkers, cls.on_markers)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        cls.image_pub = rospy.Publisher("/cv_camera/image_raw", Image, queue_size=1)
        cls.info_pub = rospy.Publisher("/cv_camera/camera_info", CameraInfo, queue_size=1, latch=True)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        deadline = rospy.Time.now() + rospy.Duration(30.0)
        while cls.image_pub.get_num_connections() == 0 and rospy.Time.now() < deadline:
            rospy.sleep(0.1)

    @classmethod
    def on_markers(cls, msg):
        with cls.lock:
            cls.received.append(msg)

    @classmethod
    def on_diagnostics(cls, msg):
        for status in msg.status:
            if "marker detector" in status.name:
                with cls.lock:
                    cls.diagnostics = {kv.key: kv.value for kv in status.values}

    def publish_for(self, msg, seconds, rate=10.0):
        """Publish ``msg`` (stamped now) for ``seconds``; the ArMarkers received meanwhile."""
        with self.lock:
            self.received.clear()
        end = rospy.Time.now() + rospy.Duration(seconds)
        r = rospy.Rate(rate)
        while rospy.Time.now() < end:
            msg.header.stamp = rospy.Time.now()
            self.image_pub.publish(msg)
            r.sleep()
        rospy.sleep(0.3)
        with self.lock:
            return list(self.received)

    def dropped(self, reason):
        rospy.sleep(1.5)  # diagnostics at 1 Hz
        with self.lock:
            return int(self.diagnostics.get(f"dropped {reason}", 0))

    def assert_alive(self):
        self.assertTrue(rosnode.rosnode_ping("/marker_detector", max_count=1), "marker_detector died")

    def assert_good_output(self, received):
        self.assertTrue(received, "no ArMarkers for good frames")
        msg = received[-1]
        self.assertEqual(msg.header.frame_id, FRAME)
        self.assertEqual(sorted(m.id for m in msg.markers), [0, 1, 2])
        for m in msg.markers:
            pose = transform3d_from_pose(m.pose.pose)
            true = self.truth.compose(synth.STATION.marker(m.id).station_T_marker())
            self.assertLess(np.linalg.norm(pose.translation - true.translation), 0.01, f"marker {m.id}")
            self.assertLess(math.degrees(rotation_angle(pose.rotation, true.rotation)), 2.0, f"marker {m.id}")

    def test_1_no_camera_info_drops_frames(self):
        received = self.publish_for(image(self.gray), 1.5)
        self.assertEqual(received, [], "published without camera_info")
        self.assertGreater(self.dropped("no_camera_info"), 0)
        self.assert_alive()

    def test_2_markers_and_station_tf(self):
        self.info_pub.publish(camera_info())
        rospy.sleep(0.5)
        for encoding in ("mono8", "bgr8"):
            self.assert_good_output(self.publish_for(image(self.gray, encoding), 1.5))
        t = self.tf_buffer.lookup_transform(FRAME, "station_room301_detected", rospy.Time(0),
                                            rospy.Duration(2.0))
        tr = t.transform.translation
        self.assertLess(np.linalg.norm(np.array([tr.x, tr.y, tr.z]) - self.truth.translation), 0.01)

    def test_3_bad_encoding_drops_frames(self):
        self.info_pub.publish(camera_info())
        bad = image(self.gray)
        bad.encoding = "bayer_rggb8"
        self.assertEqual(self.publish_for(bad, 1.5), [], "published for a bad encoding")
        self.assertGreater(self.dropped("bad_encoding"), 0)
        empty = Image(encoding="mono8")
        self.assertEqual(self.publish_for(empty, 1.0), [], "published for an empty image")
        self.assert_alive()
        self.assert_good_output(self.publish_for(image(self.gray), 1.5))

    def test_4_zero_focal_length_drops_frames(self):
        self.info_pub.publish(camera_info(fx=0.0))
        rospy.sleep(0.5)
        self.assertEqual(self.publish_for(image(self.gray), 1.5), [], "published with fx = 0")
        self.assertGreater(self.dropped("bad_camera_info"), 0)
        self.assert_alive()
        self.info_pub.publish(camera_info())
        rospy.sleep(0.5)
        self.assert_good_output(self.publish_for(image(self.gray), 1.5))


if __name__ == "__main__":
    rospy.init_node("test_marker_detector")
    rostest.rosrun("leela_docking", "marker_detector_test", MarkerDetectorTest, sys.argv)
