#!/usr/bin/env python3
"""rostest node: nodes/preflight against the robot's graph without a simulator
(preflight_robot.test). This node plays the drivers: odometry (20 Hz), amcl's map -> odom (the
robot at room301's approach point), the lidar (10 Hz) and cv_camera (14 Hz: one render of
room301's face from 0.8 m, and its camera_info); the real marker_detector, the connector's
emulator and the package's nodes do the rest.

- Healthy: every line passes but the lidar mask (not docked: skipped) and the charging (not
  docked: a warning); the idle detector, asked to search, sees the centre marker. Exit code 0.
- Each fault fails its line with its fix, exit code 1, and no line that does not follow from it:
  a camera_info of another size than the images (the detector drops those frames too), no
  camera_info publisher, silent odometry, no map -> odom (not localised), the connector's
  microcontroller not answering, and (last: it cannot be undone) dock_connector dead.
Each test restores what it broke (unittest runs them in alphabetical order).
"""
import math
import os
import sys
import threading
import unittest

import rosnode
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, CameraInfo, Image, LaserScan

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unit"))
import test_camera as synth  # the tiny renderer of the unit tests

from preflight_run import PreflightAssertions, publishers_of, run_preflight
from wall_wait import wait_until
from leela_docking.sim.emulator_control import emulator_request, wait_for_emulator
from leela_docking.core.geometry import quaternion_from_yaw
from leela_docking.tools.preflight import (FAIL, FIX_CAMERA_SIZE, FIX_CONNECTOR_SILENT, FIX_CONNECTOR_START,
                                           FIX_TF_MAP, PASS, SKIP, WARN)

WAIT = 30.0
FRAME = "camera_optical_frame"
INFO_TOPIC, IMAGE_TOPIC = "/cv_camera/camera_info", "/cv_camera/image_raw"
NOT_DOCKED = {"lidar mask": SKIP, "charging": WARN}


def camera_info(width=synth.WIDTH, height=synth.HEIGHT):
    k = synth.CAMERA.matrix
    msg = CameraInfo()
    msg.header.frame_id = FRAME
    msg.width, msg.height = width, height
    msg.distortion_model = "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = list(k.reshape(-1))
    msg.P = [msg.K[0], 0, msg.K[2], 0, 0, msg.K[4], msg.K[5], 0, 0, 0, 1, 0]
    return msg


class PreflightRobot(PreflightAssertions, unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.control_path = rospy.get_param("~control")
        wait_for_emulator(cls.control_path, WAIT)
        cls.lock = threading.Lock()
        cls.odom_on = cls.map_on = True
        cls.info = camera_info()
        cls.ticks = 0                 # driver loops done (a change takes effect after the next)
        cls.latest = {}
        image = Image()
        image.header.frame_id = FRAME
        image.height, image.width, image.encoding = synth.HEIGHT, synth.WIDTH, "mono8"
        image.step = synth.WIDTH
        image.data = synth.render(synth.view(0.8)).tobytes()
        cls.image = image
        cls.odom_pub = rospy.Publisher("odom", Odometry, queue_size=5)
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        cls.image_pub = rospy.Publisher(IMAGE_TOPIC, Image, queue_size=2)
        cls.info_pub = rospy.Publisher(INFO_TOPIC, CameraInfo, queue_size=5)
        cls.tf = tf2_ros.TransformBroadcaster()
        rospy.Subscriber("battery_state", BatteryState, lambda m: cls.latest.__setitem__("battery", m))
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        threading.Thread(target=cls.play_drivers, daemon=True).start()
        wait_until(lambda: getattr(cls.latest.get("battery"), "present", False), "dock_connector's frames", WAIT)

    @classmethod
    def on_diagnostics(cls, msg):
        for s in msg.status:
            if s.name.startswith("dock_connector:"):
                cls.latest["connector_level"] = s.level

    @classmethod
    def play_drivers(cls):
        """odom and tf at 20 Hz, the camera at 14 Hz, the lidar at 10 Hz (wall time)."""
        approach = (0.66, -0.69, math.pi)          # room301's approach point (config/stations.yaml)
        t0, done = rospy.get_time(), {"odom": 0, "camera": 0, "scan": 0}
        rate = rospy.Rate(140.0)
        while not rospy.is_shutdown():
            now = rospy.Time.now()
            elapsed = now.to_sec() - t0
            with cls.lock:
                odom_on, map_on, info = cls.odom_on, cls.map_on, cls.info
            if elapsed * 20.0 >= done["odom"]:
                done["odom"] += 1
                transforms = [cls.transform(now, "odom", "base_link", 0.0, 0.0, 0.0)]
                if map_on:
                    transforms.append(cls.transform(now, "map", "odom", *approach))
                cls.tf.sendTransform(transforms)
                if odom_on:
                    odom = Odometry()
                    odom.header.stamp, odom.header.frame_id, odom.child_frame_id = now, "odom", "base_link"
                    odom.pose.pose.orientation.w = 1.0
                    cls.odom_pub.publish(odom)
            if elapsed * 14.0 >= done["camera"]:
                done["camera"] += 1
                cls.image.header.stamp = now
                cls.image_pub.publish(cls.image)
                if info is not None:
                    info.header.stamp = now
                    cls.info_pub.publish(info)
            if elapsed * 10.0 >= done["scan"]:
                done["scan"] += 1
                scan = LaserScan()
                scan.header.stamp, scan.header.frame_id = now, "laser"
                scan.angle_min, scan.angle_max = -math.pi, math.pi - 2 * math.pi / 360
                scan.angle_increment = 2 * math.pi / 360
                scan.range_min, scan.range_max = 0.15, 12.0
                scan.ranges = [2.0] * 360
                cls.scan_pub.publish(scan)
                with cls.lock:
                    cls.ticks += 1
            rate.sleep()

    @staticmethod
    def transform(stamp, parent, child, x, y, yaw):
        t = TransformStamped()
        t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
        t.transform.translation.x, t.transform.translation.y = x, y
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = quaternion_from_yaw(yaw)
        return t

    # -- helpers --------------------------------------------------------------------------
    def set_drivers(self, **values):
        """Change what the drivers send; return once a full loop ran with it."""
        with self.lock:
            for k, v in values.items():
                setattr(type(self), k, v)
            start = self.ticks
        wait_until(lambda: self.ticks >= start + 2, "the drivers' next loop", WAIT)

    def control(self, command):
        self.assertTrue(emulator_request(self.control_path, command, check=False)["ok"], command)

    def assert_failures(self, run, failures):
        self.assertEqual(run.code, 1, run.output)
        self.assertEqual(run.failed(), set(failures), run.output)

    # -- healthy --------------------------------------------------------------------------
    def test_all_lines_pass_but_the_docked_ones(self):
        run = run_preflight()
        print(run.output)           # the sample table, in the test's log
        self.assertEqual(run.code, 0, run.output)
        self.assertEqual({n: r.status for n, r in run.table.items() if r.status != PASS}, NOT_DOCKED, run.output)
        self.assert_line(run, "markers", PASS, "room301 in view at 0.80 m")
        self.assert_line(run, "camera_info", PASS, "1280x720")
        self.assert_line(run, "connector", PASS, "no contact")

    # -- faults ---------------------------------------------------------------------------
    def test_camera_info_of_another_size_fails(self):
        self.addCleanup(self.set_drivers, info=camera_info())
        self.set_drivers(info=camera_info(640, 480))
        run = run_preflight()
        # marker_detector drops frames of another size than their camera_info: no detections.
        self.assertIn("camera_info", run.failed(), run.output)
        self.assertLessEqual(run.failed(), {"camera_info", "topic detections", "markers"}, run.output)
        self.assertEqual(run.code, 1, run.output)
        self.assert_line(run, "camera_info", FAIL, "calibrated for 640x480, images are 1280x720", FIX_CAMERA_SIZE)

    def test_connector_not_answering_fails(self):
        self.control({"cmd": "silence", "on": True})
        self.addCleanup(self.restore_connector)
        wait_until(lambda: self.latest.get("connector_level") == 1, "dock_connector's warning", WAIT)
        run = run_preflight()
        self.assert_failures(run, {"connector"})
        self.assert_line(run, "connector", FAIL, "no valid answer", FIX_CONNECTOR_SILENT)

    def restore_connector(self):
        self.control({"cmd": "silence", "on": False})
        wait_until(lambda: self.latest.get("connector_level") == 0, "dock_connector answered again", WAIT)

    def test_missing_camera_info_fails(self):
        self.set_drivers(info=None)
        self.info_pub.unregister()
        self.addCleanup(self.restore_camera_info)
        wait_until(lambda: not publishers_of(INFO_TOPIC), "no publisher of camera_info", WAIT)
        run = run_preflight()
        # The detector keeps the calibration it had: its detections go on.
        self.assert_failures(run, {"topic camera_info", "camera_info"})
        self.assert_line(run, "topic camera_info", FAIL, "no publisher", "camera_info_url")
        self.assert_line(run, "camera_info", FAIL, "no camera_info received")

    def restore_camera_info(self):
        type(self).info_pub = rospy.Publisher(INFO_TOPIC, CameraInfo, queue_size=5)
        self.set_drivers(info=camera_info())
        wait_until(lambda: publishers_of(INFO_TOPIC), "camera_info published again", WAIT)

    def test_no_map_transform_fails_the_localisation(self):
        self.addCleanup(self.set_drivers, map_on=True)
        self.set_drivers(map_on=False)
        run = run_preflight()
        self.assert_failures(run, {"tf map"})
        self.assert_line(run, "tf map", FAIL, "map -> base_link: not available", FIX_TF_MAP)
        self.assert_line(run, "markers", PASS, "not localised")

    def test_silent_odometry_fails(self):
        self.addCleanup(self.set_drivers, odom_on=True)
        self.set_drivers(odom_on=False)
        run = run_preflight()
        self.assert_failures(run, {"topic odom"})
        self.assert_line(run, "topic odom", FAIL, "registered, no message", "/dev/usbLeela")

    def test_zz_dead_connector_fails(self):
        """Last (the name says so): dock_connector is not respawned."""
        node = rospy.resolve_name("dock_connector")
        rosnode.kill_nodes([node])
        # Gone: its process answers no more (a node that dies mid-shutdown may stay registered
        # at the master: preflight reports it not running either way).
        wait_until(lambda: not rosnode.rosnode_ping(node, max_count=1), "dock_connector gone", WAIT)
        run = run_preflight()
        self.assert_failures(run, {"connector", "topic dock_endstop", "topic battery_state"})
        self.assert_line(run, "connector", FAIL, "/dock_connector not running", FIX_CONNECTOR_START)
        self.assert_line(run, "topic dock_endstop", FAIL, "/dock_endstop", "dock_connector")
        self.assert_line(run, "charging", SKIP, "no dock_endstop")


if __name__ == "__main__":
    rospy.init_node("test_preflight_robot")
    rostest.rosrun("leela_docking", "preflight_robot", PreflightRobot, sys.argv)
