#!/usr/bin/env python3
"""rostest node (check_camera.test): nodes/check_camera against the simulated camera 0.50 m from
room301's markers exits 0 with every line passed; against a camera_info whose focal length is 10 %
too long (republished here on another topic, the node's topic remapped to it) it exits 1 naming
the distance line and the focal length."""
import itertools
import os
import subprocess
import sys
import tempfile
import unittest

import roslib.packages
import rospy
import rostest
from sensor_msgs.msg import CameraInfo

from wall_wait import wait_until

WAIT = 30.0      # s (wall), for the simulated camera's first frames
_runs = itertools.count()


def run_check(*args):
    executable = roslib.packages.find_node("leela_docking", "check_camera")[0]
    proc = subprocess.run([executable, "distance:=0.50", "timeout:=20"] + list(args),
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60)
    out = proc.stdout.decode(errors="replace")
    # What the check printed, kept in the ROS log folder (rostest does not keep a test's stdout).
    folder = os.environ.get("ROS_LOG_DIR") or tempfile.gettempdir()
    with open(os.path.join(folder, f"test_check_camera_{os.getpid()}_run{next(_runs)}.txt"), "w") as f:
        f.write(" ".join(args) + "\n" + out)
    return proc.returncode, out


def line(out, name):
    return next((text for text in out.splitlines() if text[6:].startswith(name)), "")


class CheckCameraTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.infos = []
        cls.wrong = rospy.Publisher("/cv_camera_wrong/camera_info", CameraInfo, queue_size=2)

        def on_info(msg):
            # fx and fy (K and P) 10 % long: the distance reads 10 % far.
            k, p = list(msg.K), list(msg.P)
            k[0], k[4], p[0], p[5] = k[0] * 1.1, k[4] * 1.1, p[0] * 1.1, p[5] * 1.1
            msg.K, msg.P = k, p
            cls.infos.append(msg)
            cls.wrong.publish(msg)

        cls.sub = rospy.Subscriber("/cv_camera/camera_info", CameraInfo, on_info, queue_size=2)
        wait_until(lambda: len(cls.infos) >= 3, "the simulated camera's camera_info", WAIT)

    def test_a_right_calibration_passes(self):
        code, out = run_check()
        self.assertEqual(code, 0, out)
        for name in ("camera_info size", "focal length", "principal point", "distortion", "marker seen",
                     "distance", "marker side", "marker spacing"):
            self.assertTrue(line(out, name).startswith("pass"), f"{name}: {out}")
        self.assertIn("all checks passed", out)

    def test_a_focal_length_10_percent_long_fails_naming_the_distance(self):
        code, out = run_check("cv_camera/camera_info:=/cv_camera_wrong/camera_info")
        self.assertEqual(code, 1, out)
        self.assertTrue(line(out, "distance").startswith("FAIL"), out)
        self.assertIn("+10.", line(out, "distance"))
        self.assertIn("the focal length fx and fy are off", out)
        self.assertTrue(line(out, "camera_info size").startswith("pass"), out)


if __name__ == "__main__":
    rospy.init_node("test_check_camera")
    rostest.rosrun("leela_docking", "check_camera", CheckCameraTest, sys.argv)
