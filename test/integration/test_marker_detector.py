#!/usr/bin/env python3
"""rostest node: nodes/marker_detector on synthetic 1280x720 renders of the station face.

- Without camera_info, frames are dropped (nothing on ar_pose_marker) and counted: a second
  detector under /no_info, which never gets one, so no test depends on the order they run in.
- With it, a render of room301 at 0.8 m gives markers 0, 1, 2 at their true poses (camera
  optical frame, within 1 cm and 2 deg), and the station's tf.
- A frame of unsupported encoding and a camera_info with a zero focal length drop frames
  (counted in /diagnostics); good input afterwards is processed again, the node never dies.
Every wait is for a message: the ArMarkers of the last frame sent, or a /diagnostics update
computed after it.
"""
import math
import os
import sys
import threading
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, Image

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unit"))
import test_camera as synth  # the tiny renderer of the unit tests
from wall_wait import wait_until

from leela_docking.camera.pnp import rotation_angle
from leela_docking.msg import ArMarkers
from leela_docking.ros.conversions import transform3d_from_pose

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


# A second detector that never gets a camera_info (marker_detector.test): the no-camera_info
# test does not depend on running before the tests that latch one for the first detector.
NO_INFO = "/no_info"
WAIT = 20.0    # s of wall time for a message or a diagnostics update: a limit, not a measurement
STATUS = {"": "marker_detector: marker detector", NO_INFO: "no_info/marker_detector: marker detector"}


class MarkerDetectorTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.truth = synth.view(0.8, 10.0, 3.0)
        cls.gray = synth.render(cls.truth)
        cls.lock = threading.Lock()
        cls.received = {"": [], NO_INFO: []}
        cls.diagnostics = {}    # node namespace -> (arrival, summary message, {key: value})
        rospy.Subscriber("/ar_pose_marker", ArMarkers, cls.on_markers, "")
        rospy.Subscriber(NO_INFO + "/ar_pose_marker", ArMarkers, cls.on_markers, NO_INFO)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        cls.image_pubs = {ns: rospy.Publisher(ns + "/cv_camera/image_raw", Image, queue_size=1)
                          for ns in ("", NO_INFO)}
        cls.info_pub = rospy.Publisher("/cv_camera/camera_info", CameraInfo, queue_size=1, latch=True)
        cls.tf_buffer = tf2_ros.Buffer()
        cls.tf_listener = tf2_ros.TransformListener(cls.tf_buffer)
        for ns, pub in cls.image_pubs.items():
            wait_until(lambda: pub.get_num_connections() > 0, f"{ns}/marker_detector subscribing", 30.0)

    @classmethod
    def on_markers(cls, msg, ns):
        with cls.lock:
            cls.received[ns].append(msg)

    @classmethod
    def on_diagnostics(cls, msg):
        now = time.monotonic()
        for status in msg.status:
            for ns, name in STATUS.items():
                if status.name == name:
                    with cls.lock:
                        cls.diagnostics[ns] = (now, status.message, {kv.key: kv.value for kv in status.values})

    def diagnosed_since(self, t0, ns=""):
        """(summary, values) of the detector's latest /diagnostics if it arrived after ``t0``
        (monotonic), else None."""
        with self.lock:
            arrival, message, values = self.diagnostics.get(ns, (-math.inf, "", {}))
        return (message, values) if arrival > t0 else None

    def publish_for(self, msg, seconds, rate=10.0, ns=""):
        """Publish ``msg`` (stamped now) for ``seconds``, the ArMarkers received cleared first;
        the last stamp sent and the monotonic time it was sent."""
        with self.lock:
            self.received[ns].clear()
        end = rospy.Time.now() + rospy.Duration(seconds)
        r = rospy.Rate(rate)
        while rospy.Time.now() < end:
            msg.header.stamp = rospy.Time.now()
            self.image_pubs[ns].publish(msg)
            r.sleep()
        return msg.header.stamp, time.monotonic()

    def output_for(self, msg, seconds):
        """The ArMarkers received for ``msg`` published for ``seconds``, up to the one for the
        last frame sent (the detector always searches the latest frame)."""
        stamp, _ = self.publish_for(msg, seconds)

        def answered():
            with self.lock:
                return any(m.header.stamp == stamp for m in self.received[""])
        wait_until(answered, "ArMarkers for the last frame sent", WAIT)
        with self.lock:
            return list(self.received[""])

    def assert_dropped(self, msg, seconds, reason, ns=""):
        """``msg`` published for ``seconds``: the frames counted dropped for ``reason`` on
        /diagnostics (an update computed after the last frame was sent) and no ArMarkers."""
        _, sent = self.publish_for(msg, seconds, ns=ns)

        def counted():
            got = self.diagnosed_since(sent, ns)
            return got is not None and int(got[1].get(f"dropped {reason}", 0)) > 0
        wait_until(counted, f"'dropped {reason}' on /diagnostics", WAIT)
        with self.lock:
            self.assertEqual(self.received[ns], [], f"published for frames dropped ({reason})")

    def set_camera_info(self, msg, usable):
        """Latch ``msg`` and wait until /diagnostics says the detector took it (usable) or
        rejected it (a reason, not "none received")."""
        sent = time.monotonic()
        self.info_pub.publish(msg)

        def taken():
            got = self.diagnosed_since(sent)
            if got is None:
                return False
            unusable = "no usable camera_info" in got[0]
            return not unusable if usable else unusable and "none received" not in got[0]
        wait_until(taken, f"the detector {'using' if usable else 'rejecting'} the camera_info", WAIT)

    def assert_alive(self, ns=""):
        self.assertTrue(rosnode.rosnode_ping(f"{ns}/marker_detector", max_count=1), f"{ns}/marker_detector died")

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
        self.assert_dropped(image(self.gray), 1.5, "no_camera_info", ns=NO_INFO)
        self.assertIn("no usable camera_info (none received)", self.diagnosed_since(-math.inf, NO_INFO)[0])
        self.assert_alive(NO_INFO)

    def test_2_markers_and_station_tf(self):
        self.set_camera_info(camera_info(), usable=True)
        for encoding in ("mono8", "bgr8"):
            self.assert_good_output(self.output_for(image(self.gray, encoding), 1.5))
        t = self.tf_buffer.lookup_transform(FRAME, "station_room301_detected", rospy.Time(0),
                                            rospy.Duration(2.0))
        tr = t.transform.translation
        self.assertLess(np.linalg.norm(np.array([tr.x, tr.y, tr.z]) - self.truth.translation), 0.01)

    def test_3_bad_encoding_drops_frames(self):
        self.set_camera_info(camera_info(), usable=True)
        bad = image(self.gray)
        bad.encoding = "bayer_rggb8"
        self.assert_dropped(bad, 1.5, "bad_encoding")
        self.assert_dropped(Image(encoding="mono8"), 1.0, "bad_image")     # an empty image
        self.assert_alive()
        self.assert_good_output(self.output_for(image(self.gray), 1.5))

    def test_4_zero_focal_length_drops_frames(self):
        self.set_camera_info(camera_info(fx=0.0), usable=False)
        self.assert_dropped(image(self.gray), 1.5, "bad_camera_info")
        self.assert_alive()
        self.set_camera_info(camera_info(), usable=True)
        self.assert_good_output(self.output_for(image(self.gray), 1.5))


if __name__ == "__main__":
    rospy.init_node("test_marker_detector")
    rostest.rosrun("leela_docking", "marker_detector_test", MarkerDetectorTest, sys.argv)
