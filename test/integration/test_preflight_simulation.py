#!/usr/bin/env python3
"""rostest node: nodes/preflight against the simulated world (fake_marker's camera) and the
package's nodes (preflight_simulation.test).

- At room301's approach point every line passes, or is a documented skip or warning (no images
  and no connector node in simulation, the lidar mask not docked, charging not docked): exit
  code 0, the centre marker seen.
- Docked (teleported into contact, the simulated charger on): the lidar mask and the charging
  current pass, exit code 0.
- Each failure names its line and its fix, exit code 1, no other line failing: a body beside the
  docked robot in the dock zone (lidar mask), a second publisher of cmd_vel, an invalid stations
  file (duplicate marker ids).
Each test stands the robot where it needs it (unittest runs them in alphabetical order).
"""
import math
import os
import sys
import tempfile
import threading
import unittest

import rospy
import rostest
from geometry_msgs.msg import Pose2D as Pose2DMsg
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool, UInt8
from visualization_msgs.msg import Marker

from preflight_run import PreflightAssertions, publishers_of, run_preflight
from wall_wait import wait_until
from leela_docking.core.geometry import Pose2D, wrap_angle
from leela_docking.tools.preflight import FAIL, PASS, SKIP, WARN
from leela_docking.ros.conversions import pose2d_from_pose
from leela_docking.ros.params import default_stations_file, load_robot_geometry_param
from leela_docking.safety.zones import DOCK_ZONE
from leela_docking.core.station import StationDatabase

WAIT = 30.0           # s (wall): a limit for what never comes
STEADY_ODOM = 10      # odometry messages after a teleport before a check (the simulator's pause)
# The simulator publishes dock_endstop and battery_state; fake_marker sends no images.
SIMULATION = ("_connector:=false", "_camera:=false")
CAMERA_SKIPPED = {name: SKIP for name in ("topic image", "topic camera_info", "tf camera", "camera_info")}


class PreflightSimulation(PreflightAssertions, unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.station = StationDatabase.from_yaml_file(default_stations_file()).get("room301")
        cls.connector_x = load_robot_geometry_param().connector_x
        cls.lock = threading.Lock()
        cls.latest = {}
        cls.odom_count = 0
        rospy.Subscriber("base_pose_ground_truth", Odometry,
                         lambda m: cls.latest.__setitem__("truth", pose2d_from_pose(m.pose.pose)))
        rospy.Subscriber("dock_endstop", Bool, lambda m: cls.latest.__setitem__("endstop", m.data))
        rospy.Subscriber("battery_state", BatteryState, lambda m: cls.latest.__setitem__("battery", m))
        rospy.Subscriber("obstacle_detected", UInt8, lambda m: cls.latest.__setitem__("obstacle", m.data))
        rospy.Subscriber("odom", Odometry, cls.on_odom)
        cls.pose_pub = rospy.Publisher("simulator/set_pose", Pose2DMsg, queue_size=5)
        cls.obstacle_pub = rospy.Publisher("simulator/obstacles", Marker, queue_size=5, latch=True)
        wait_until(lambda: cls.pose_pub.get_num_connections() and cls.obstacle_pub.get_num_connections(),
                   "the simulator's teleport and obstacle topics", WAIT)

    @classmethod
    def on_odom(cls, _msg):
        with cls.lock:
            cls.odom_count += 1

    # -- helpers --------------------------------------------------------------------------
    def stand_at(self, pose: Pose2D, docked: bool) -> None:
        """Teleport; wait for the ground truth there, the endstop (and, docked, the charging
        current) and steady odometry again."""
        self.pose_pub.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))

        def there():
            t = self.latest.get("truth")
            return (t is not None and math.hypot(t.x - pose.x, t.y - pose.y) < 0.01
                    and abs(wrap_angle(t.yaw - pose.yaw)) < 0.01 and self.latest.get("endstop") is docked)
        wait_until(there, f"the robot at {pose} (endstop {docked})", WAIT)
        if docked:
            wait_until(lambda: getattr(self.latest.get("battery"), "current", 0.0) >= 0.1, "the charging current",
                       WAIT)
        with self.lock:
            start = self.odom_count
        wait_until(lambda: self.odom_count >= start + STEADY_ODOM, "steady odometry", WAIT)

    def approach(self) -> None:
        self.stand_at(self.station.approach_pose(), docked=False)

    def dock(self) -> None:
        self.stand_at(self.station.pose.compose(self.station.mating_pose(self.connector_x)), docked=True)

    def assert_healthy(self, run, expected):
        """Exit 0; every line passes except those of ``expected`` (name -> status)."""
        self.assertEqual(run.code, 0, run.output)
        statuses = {name: r.status for name, r in run.table.items()}
        self.assertGreaterEqual(len(statuses), 20, run.output)
        self.assertEqual({n: s for n, s in statuses.items() if s != PASS}, expected, run.output)

    def assert_only_failure(self, run, name, value="", fix=""):
        self.assertEqual(run.code, 1, run.output)
        self.assertEqual(run.failed(), {name}, run.output)
        self.assert_line(run, name, FAIL, value, fix)

    # -- healthy --------------------------------------------------------------------------
    def test_approach_point_every_line_passes_or_is_a_documented_skip(self):
        self.approach()
        run = run_preflight(*SIMULATION)
        print(run.output)           # the sample table, in the test's log
        self.assert_healthy(run, {**CAMERA_SKIPPED, "lidar mask": SKIP, "connector": SKIP, "charging": WARN})
        self.assert_line(run, "markers", PASS, "room301 in view at 0.80 m")
        self.assertIn("centre marker 1 in", run.table["markers"].value)
        self.assert_line(run, "topic detections", PASS)
        self.assert_line(run, "cmd_vel publishers", PASS, "/cmd_vel_watchdog only (+ /cmd_vel_standby, silent)")
        self.assert_line(run, "charging", WARN, "not docked: charging not checked")

    def test_docked_the_mask_and_the_charging_current_pass(self):
        self.dock()
        run = run_preflight(*SIMULATION)
        self.assert_healthy(run, {**CAMERA_SKIPPED, "markers": SKIP, "connector": SKIP})
        self.assert_line(run, "lidar mask", PASS, "docked at room301")
        self.assert_line(run, "charging", PASS, "docked")

    # -- failures -------------------------------------------------------------------------
    def test_docked_a_body_beside_the_robot_fails_the_lidar_mask(self):
        self.dock()
        # A post 4 cm thick right beside the robot's side, inside the dock zone (bD 0.20 m), away
        # from the station's body: not masked.
        post = Marker(type=Marker.CYLINDER, action=Marker.ADD, ns="preflight", id=0)
        post.header.frame_id = "base_link"
        post.pose.position.y, post.pose.position.z, post.pose.orientation.w = 0.19, 0.15, 1.0
        post.scale.x = post.scale.y = 0.04
        post.scale.z = 0.3
        self.obstacle_pub.publish(post)
        self.addCleanup(self.remove_obstacles)
        wait_until(lambda: self.latest.get("obstacle", 0) & DOCK_ZONE, "lidarSafety seeing the post", WAIT)
        run = run_preflight(*SIMULATION)
        self.assert_only_failure(run, "lidar mask", "dock zone blocked", "face_width")

    def remove_obstacles(self):
        self.obstacle_pub.publish(Marker(action=Marker.DELETEALL, ns="preflight"))
        wait_until(lambda: not self.latest.get("obstacle", 0) & DOCK_ZONE, "the dock zone clear again", WAIT)

    def test_invalid_stations_file_fails_with_the_validations_message(self):
        self.approach()
        with open(default_stations_file()) as f:
            text = f.read()
        # room301_middle with room301's marker ids: the database refuses ids used twice.
        text = text.replace("{id: 3,", "{id: 0,").replace("{id: 4,", "{id: 1,").replace("{id: 5,", "{id: 2,")
        text = text.replace("centre_marker_id: 4", "centre_marker_id: 1")
        handle, path = tempfile.mkstemp(suffix=".yaml")
        with os.fdopen(handle, "w") as f:
            f.write(text)
        self.addCleanup(os.remove, path)
        run = run_preflight(*SIMULATION, f"_stations_file:={path}")
        self.assert_only_failure(run, "stations", "invalid", "marker id 0 is also used by station 'room301'")
        self.assert_line(run, "markers", SKIP, "no valid stations file")

    def test_second_publisher_of_cmd_vel_fails(self):
        self.approach()
        # Registered on the motors' topic (a teleop started without the mux); it need not send.
        pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.addCleanup(pub.unregister)
        me = rospy.get_name()
        wait_until(lambda: me in publishers_of("/cmd_vel"), "this node registered on /cmd_vel", WAIT)
        run = run_preflight(*SIMULATION)
        self.assert_only_failure(run, "cmd_vel publishers", f"also published by {me}", "cmd_vel_nav")


if __name__ == "__main__":
    rospy.init_node("test_preflight_simulation")
    rostest.rosrun("leela_docking", "preflight_simulation", PreflightSimulation, sys.argv)
