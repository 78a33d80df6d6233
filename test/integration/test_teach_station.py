#!/usr/bin/env python3
"""rostest node (teach_station.test): teach room301_middle where the world stands it, 0.3 m and
10 deg off config/stations.yaml. The robot is teleported 0.8 m in front of it; the teach launch
runs as a subprocess; the taught pose must be the world's within 1 cm and 0.5 deg, the scatter
reported, the entry loadable with the robot's other stations; teaching it again is refused."""
import math
import os
import re
import subprocess
import sys
import tempfile
import time
import unittest

import rospkg
import rospy
import yaml
from geometry_msgs.msg import Pose2D as Pose2DMsg
from nav_msgs.msg import Odometry

from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.msg import ArMarkers
from leela_docking.ros.conversions import pose2d_from_pose
from leela_docking.core.station import Station, StationDatabase
from wall_wait import wait_until

POSITION_TOLERANCE = 0.01              # m, taught against the world's truth
ANGLE_TOLERANCE = math.radians(0.5)
LAYOUT_TOLERANCE = 0.003               # m, each marker's y and z on the face
RUN_TIMEOUT = 60.0                     # s wall for one teach run (a 3 s sim window at 2x)
NAME = "room301_middle"


class TeachStation(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.truth = StationDatabase.from_yaml_file(rospy.get_param("~world_stations_file")).get(NAME)
        cls.robot_file = rospy.get_param("~robot_stations_file")
        cls.pose = None
        cls.pose_stamp = 0.0          # sim time of the ground truth in cls.pose
        cls.frame_stamp = -1.0        # sim time of the latest camera frame's markers
        rospy.Subscriber("base_pose_ground_truth", Odometry, cls.on_truth, queue_size=5)
        rospy.Subscriber("ar_pose_marker", ArMarkers, cls.on_markers, queue_size=5)
        cls.set_pose = rospy.Publisher("simulator/set_pose", Pose2DMsg, queue_size=5, latch=False)
        cls.folder = tempfile.mkdtemp(prefix="teach_station_")
        cls.output = os.path.join(cls.folder, "stations_taught.yaml")

    @classmethod
    def on_truth(cls, msg):
        cls.pose, cls.pose_stamp = pose2d_from_pose(msg.pose.pose), msg.header.stamp.to_sec()

    @classmethod
    def on_markers(cls, msg):
        cls.frame_stamp = msg.header.stamp.to_sec()

    def teleport(self, pose: Pose2D) -> None:
        def there():
            p = self.pose
            return p is not None and math.hypot(p.x - pose.x, p.y - pose.y) < 1e-3 \
                and abs(wrap_angle(p.yaw - pose.yaw)) < 1e-3
        deadline = time.monotonic() + 30.0
        while not there():
            self.assertLess(time.monotonic(), deadline, f"teleport to {pose} did not happen")
            self.set_pose.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))
            time.sleep(0.2)
        there_since = self.pose_stamp
        # Frames stamped before the jump have been delivered: one taken there has arrived.
        wait_until(lambda: self.frame_stamp >= there_since, "a camera frame from after the teleport", 30.0)

    def teach(self, *extra):
        return subprocess.run(
            ["roslaunch", "leela_docking", "leela_teach_station.launch", f"name:={NAME}",
             "marker_ids:=3,4,5", f"output:={self.output}", f"stations_file:={self.robot_file}"] + list(extra),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True, timeout=RUN_TIMEOUT)

    def test_1_taught_where_the_world_stands_it(self):
        wait_until(lambda: self.pose is not None, "ground truth", 30.0)
        self.teleport(self.truth.pose.compose(Pose2D(0.8, 0.0, math.pi)))
        run = self.teach()
        out = run.stdout
        print(out, flush=True)
        self.assertIn("appended to", out, out)
        match = re.search(r"scatter over (\d+) frames: std x ([\d.]+) mm, y ([\d.]+) mm, yaw ([\d.]+) deg", out)
        self.assertIsNotNone(match, out)
        self.assertGreaterEqual(int(match.group(1)), 20, out)
        with open(self.output) as f:
            taught = Station.from_dict(yaml.safe_load(f)["stations"][0])
        error = math.hypot(taught.pose.x - self.truth.pose.x, taught.pose.y - self.truth.pose.y)
        angle = abs(wrap_angle(taught.pose.yaw - self.truth.pose.yaw))
        print(f"taught {taught.pose}, truth {self.truth.pose}: {error * 1e3:.1f} mm, "
              f"{math.degrees(angle):.3f} deg; {match.group(0)}", flush=True)
        self.assertLess(error, POSITION_TOLERANCE, out)
        self.assertLess(angle, ANGLE_TOLERANCE, out)
        for m in self.truth.markers:
            t = taught.marker(m.id)
            self.assertLess(abs(t.y - m.y), LAYOUT_TOLERANCE, f"marker {m.id}: {t} vs {m}")
            self.assertLess(abs(t.z - m.z), LAYOUT_TOLERANCE, f"marker {m.id}: {t} vs {m}")
        self.assertEqual(taught.centre_marker_id, self.truth.centre_marker_id)
        # The taught entry joins the robot's other stations.
        database = StationDatabase(list(StationDatabase.from_yaml_file(self.robot_file)) + [taught])
        self.assertEqual(database.by_marker_id(4).name, NAME)

    def test_2_teaching_it_again_is_refused(self):
        with open(self.output) as f:
            before = f.read()
        node = os.path.join(rospkg.RosPack().get_path("leela_docking"), "nodes", "teach_station")
        run = subprocess.run([sys.executable, node, "__name:=teach_again",
                              f"_name:={NAME}", "_marker_ids:=3,4,5", f"_output:={self.output}",
                              f"_stations_file:={self.robot_file}"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                             timeout=RUN_TIMEOUT)
        self.assertEqual(run.returncode, 1, run.stdout)
        self.assertIn(f"station '{NAME}' is already in {self.output}", run.stdout)
        with open(self.output) as f:
            self.assertEqual(f.read(), before)


if __name__ == "__main__":
    import rostest
    rospy.init_node("test_teach_station")
    rostest.rosrun("leela_docking", "teach_station_test", TeachStation, sys.argv)
