#!/usr/bin/env python3
"""rostest node: leela_docking_core against bad input.

- A wrong parameter (out of range, misspelt, unknown station, a former one whose value lives
  elsewhere now) stops a second core instance at start with exit code 1 and a message naming the
  parameter.
- NaN, infinite and zero-quaternion marker poses of the station's own ids, poses 1e9 m away or
  behind the camera, and markers of ids no station has, are dropped: the running core stays alive, a dock goal finds no station
  (STATION_NOT_FOUND after the shortened search) and the mux is handed back.
"""
import subprocess
import sys
import threading
import time
import unittest

import actionlib
import roslib.packages
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String, UInt8

from leela_docking.core.errors import DockingResult
from leela_docking.msg import ArMarker, ArMarkers, leela_dockingAction, leela_dockingGoal


def run_core(name, *args, timeout=60.0):
    """Start another leela_docking_core with private parameters ``args``; (exit code, output)."""
    executable = roslib.packages.find_node("leela_docking", "leela_docking_core")[0]
    cmd = [executable, f"__name:={name}"] + list(args)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout)
    return proc.returncode, proc.stdout.decode(errors="replace")


def wait_for(predicate, timeout=20.0):
    """Poll ``predicate`` until true; False after ``timeout`` wall seconds (a limit for messages
    that never come, not a measurement: the world runs at real_time_factor 4)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not rospy.is_shutdown():
        if predicate():
            return True
        time.sleep(0.01)
    return False


def marker(marker_id, x, y, z, qw=1.0):
    pose = PoseStamped()
    pose.header.frame_id = "camera_optical_frame"
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
    pose.pose.orientation.w = qw
    return ArMarker(id=marker_id, confidence=100, pose=pose)


class BadInputTest(unittest.TestCase):

    def test_wrong_parameters_stop_the_node_naming_them(self):
        # Private parameters stay on the server: one node name per case.
        for i, (args, name) in enumerate(((["_cruise_speed:=-0.1"], "/bad_core_0/cruise_speed"),
                                          (["_mating_timout:=3.0"], "/bad_core_1/mating_timout"),
                                          (["_search_angular_speed:=0.5"], "/bad_core_2/search_angular_speed"),
                                          (["_station:=kitchen"], "station"),
                                          # a former parameter: its value is the URDF's now
                                          (["_robot_connector_x:=0.2"], "/bad_core_4/robot_connector_x"))):
            code, output = run_core(f"bad_core_{i}", *args)
            self.assertEqual(code, 1, f"{args}: exit code {code}, output:\n{output}")
            self.assertIn(f"parameter '{name}'", output, f"{args}: output:\n{output}")
        self.assertIn("is no longer a parameter: the robot's contact plates are connector_joint's x in the URDF",
                      output)

    def test_bad_markers_are_dropped_and_the_core_keeps_running(self):
        pub = rospy.Publisher("ar_pose_marker", ArMarkers, queue_size=5)
        # No lidar here: a free dock zone, kept fresh (a silent flag would read as an obstacle).
        obstacle_pub = rospy.Publisher("obstacle_detected", UInt8, queue_size=5)
        obstacle_timer = rospy.Timer(rospy.Duration(0.1), lambda _e: obstacle_pub.publish(UInt8(0)))
        self.addCleanup(obstacle_timer.shutdown)
        selected = []
        rospy.Subscriber("mux_cmdvel/selected", String, lambda m: selected.append(m.data))
        stop = threading.Event()
        sent = []       # stamps of the frames published while the core was connected

        def flood():
            rate = rospy.Rate(14.0)
            while not stop.is_set() and not rospy.is_shutdown():
                msg = ArMarkers()
                msg.header.stamp = rospy.Time.now()
                msg.header.frame_id = "camera_optical_frame"
                msg.markers = [marker(1, float("nan"), 0.0, 0.5), marker(0, 0.0, float("inf"), 0.5),
                               marker(2, 0.0, 0.0, 0.5, qw=0.0),       # zero quaternion
                               marker(1, 0.0, 0.0, 1e9),               # beyond any detection range
                               marker(1, 0.0, 0.0, -0.5),              # behind the camera
                               marker(77, 0.0, 0.0, 0.6)]             # an id of no station
                connected = pub.get_num_connections() > 0
                pub.publish(msg)
                if connected:
                    sent.append(msg.header.stamp)
                rate.sleep()

        client = actionlib.SimpleActionClient("leela_docking", leela_dockingAction)
        self.assertTrue(client.wait_for_server(rospy.Duration(30.0)), "no leela_docking server")
        thread = threading.Thread(target=flood, daemon=True)
        thread.start()
        try:
            # The core gets bad frames before the goal starts, and through it: wait until it is
            # connected to this publisher and a few frames went out to it.
            self.assertTrue(wait_for(lambda: len(sent) >= 5), "leela_docking_core never subscribed to ar_pose_marker")
            client.send_goal(leela_dockingGoal(docking_command=leela_dockingGoal.DOCK))
            self.assertTrue(client.wait_for_result(rospy.Duration(60.0)), "no result")
        finally:
            stop.set()
        result = client.get_result()
        self.assertEqual(result.docking_result, DockingResult.STATION_NOT_FOUND, result.message)
        # Still alive and serving: a second goal is answered, here with its own error code.
        client.send_goal(leela_dockingGoal(docking_command=7))
        self.assertTrue(client.wait_for_result(rospy.Duration(20.0)))
        self.assertEqual(client.get_result().docking_result, DockingResult.INVALID_COMMAND)
        # The core hands the mux back before it answers: only the message has to arrive.
        self.assertTrue(wait_for(lambda: selected and selected[-1] == "/cmd_vel_nav"), f"mux selected: {selected[-3:]}")


if __name__ == "__main__":
    rospy.init_node("test_bad_input")
    rostest.rosrun("leela_docking", "bad_input", BadInputTest, sys.argv)
