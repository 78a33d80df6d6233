#!/usr/bin/env python3
"""rostest node (docking_namespace.test), running in /leela2 beside the robot it tests: every
node, topic and robot frame of the simulated robot is in the robot's namespace or under its tf
prefix, the shared map frame is not, and the robot docks and undocks there."""
import sys

import rosgraph
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus

from scenario import Scenario, run_scenarios
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState

ROBOT = "leela2"
ROBOT_NODES = ("leela_simulator", "robot_state_publisher", "camera_renderer", "marker_detector",
               "fake_move_base", "mux_cmdvel", "cmd_vel_watchdog", "cmd_vel_standby", "leela_docking_core",
               "lidarSafety")
# (topic_tools mux advertises cmd_vel_mux only once an input has spoken.)
ROBOT_TOPICS = ("odom", "cmd_vel", "cmd_vel_nav", "cmd_vel_docking", "scan", "dock_endstop",
                "obstacle_detected", "ar_pose_marker", "cv_camera/image_raw", "cv_camera/camera_info",
                "battery_state", "docking_state", "leela_docking/goal", "move_base/goal")
ROBOT_FRAMES = ("odom", "base_link", "laser", "camera_optical_frame", "connector_link")
DOCK_TIMEOUT = 120.0      # sim s from the approach point (the rendered camera; about 12 s needed)
UNDOCK_TIMEOUT = 30.0


class NamespacedDocking(Scenario):

    def test_1_graph_is_in_the_namespace(self):
        master = rosgraph.Master(rospy.get_name())

        def graph():
            publishers, _, _ = master.getSystemState()
            nodes = {n for _, names in publishers for n in names}
            return nodes, {name for name, _ in master.getPublishedTopics("/")}

        expected = {f"/{ROBOT}/{t}" for t in ROBOT_TOPICS}
        # The camera renderer and the detector take a few seconds to start.
        self.world.delivered(lambda: expected <= graph()[1])
        nodes, topics = graph()
        for node in ROBOT_NODES:
            self.assertIn(f"/{ROBOT}/{node}", nodes)
            self.assertNotIn(f"/{node}", nodes)
        for topic in ROBOT_TOPICS:
            self.assertIn(f"/{ROBOT}/{topic}", topics)
            self.assertNotIn(f"/{topic}", topics)
        self.assertIn("/clock", topics)     # the simulator's clock stays global
        self.assertIn("/tf", topics)

    def test_2_frames_are_prefixed(self):
        buffer = tf2_ros.Buffer()
        tf2_ros.TransformListener(buffer)
        # can_transform waits for each prefixed frame; then a window (sim s) for an unprefixed one
        # to show, which can only be watched for, not waited on.
        for frame in ROBOT_FRAMES:
            self.assertTrue(buffer.can_transform("map", f"{ROBOT}/{frame}", rospy.Time(0), rospy.Duration(10.0)),
                            f"no transform map -> {ROBOT}/{frame}")
        self.world.sleep(2.0)
        for frame in ROBOT_FRAMES:
            self.assertFalse(buffer._frameExists(frame), f"unprefixed frame '{frame}' on /tf")
        self.assertFalse(buffer._frameExists(f"{ROBOT}/map"), "the map frame is shared, not the robot's")

    def test_3_dock_and_undock(self):
        w = self.world
        self.start_at(w.approach_pose())
        buffer = tf2_ros.Buffer()      # hears the goal's tf (the core's estimate: while it docks)
        tf2_ros.TransformListener(buffer)
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertIn(DockingState.MATING, w.feedback_states())
        self.assert_docked()
        # The core's and the detector's station frames carry the prefix too.
        for frame in ("station_estimate", "station_room301_detected"):
            self.assertTrue(buffer.can_transform("map", f"{ROBOT}/{frame}", rospy.Time(0), rospy.Duration(10.0)),
                            f"no transform map -> {ROBOT}/{frame}")
        self.run_goal(DockingCommand.UNDOCK, UNDOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()


if __name__ == "__main__":
    run_scenarios("test_docking_namespace", "docking_namespace", NamespacedDocking, sys.argv)
