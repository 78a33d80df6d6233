#!/usr/bin/env python3
"""rostest node (lidar_camera_faults.test): lidarSafety and the camera source die or hang
mid-approach. lidarSafety, on the simulated lidar, is the only source of obstacle_detected
here. Each test names its expected outcome and checks it on the ground truth and the commands.
Tests that kill a node run last (alphabetical order), as nothing respawns it."""
import os
import signal
import sys

import rospy
from actionlib_msgs.msg import GoalStatus

from scenario import Scenario, node_pid, run_scenarios
from leela_docking.core.errors import DockingResult

DOCK_TIMEOUT = 150.0   # sim s
SHORT_TIMEOUT = 5.0    # sim s, obstacle_timeout in lidar_camera_faults.test


class LidarCameraFaults(Scenario):

    @classmethod
    def setUpClass(cls):
        cls.world.obstacle_timer.shutdown()   # obstacle_detected comes from lidarSafety alone

    def setUp(self):
        pass   # the base class would set the test's own obstacle flag, unused here

    def stop_time(self, t_fault: float) -> float:
        """Sim s from ``t_fault`` to the first zero command on cmd_vel_docking."""
        w = self.world
        self.assertTrue(w.wait(lambda: any(c == (0.0, 0.0) for _, c in w.cmd_docking.since(t_fault)), 5.0),
                        "the core never commanded zero")
        return next(t for t, c in w.cmd_docking.since(t_fault) if c == (0.0, 0.0)) - t_fault

    def test_a_dock_through_lidar_safety(self):
        """Baseline: with lidarSafety watching the dock zone the robot docks and charges."""
        w = self.world
        self.start_at(w.approach_pose())
        self.run_goal(0, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assert_docked()

    def test_b_lidar_safety_hung_pauses_then_resumes(self):
        """SIGSTOP of lidarSafety mid-approach: its flag goes stale; within obstacle_max_age and
        a few control periods the robot is commanded to zero and stands waiting; after SIGCONT
        the approach resumes and docks."""
        w = self.world
        self.start_approach()
        pid = node_pid("/lidarSafety", required=True)
        os.kill(pid, signal.SIGSTOP)
        t_fault = rospy.get_time()
        try:
            stop = self.stop_time(t_fault)
            rospy.loginfo("LATENCY lidarSafety SIGSTOP -> zero: %.2f sim s", stop)
            self.assertLess(stop, rospy.get_param("/leela_docking_core/obstacle_max_age") + 0.5)
            self.assertTrue(w.wait(lambda: w.feedback and w.feedback[-1][1].waiting_for_obstacle, 2.0))
            self.assert_still(duration=1.0, settle=0.5)
            self.assertTrue(w.goal_active())
        finally:
            os.kill(pid, signal.SIGCONT)
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assert_docked()

    def test_y_lidar_safety_killed_ends_obstacle_timeout(self):
        """kill -9 of lidarSafety mid-approach: the robot stops and waits; after obstacle_timeout
        the goal ends OBSTACLE_TIMEOUT, its message naming the stale flag; the robot stays still
        short of the station."""
        w = self.world
        self.start_approach()
        os.kill(node_pid("/lidarSafety", required=True), signal.SIGKILL)
        t_fault = rospy.get_time()
        stop = self.stop_time(t_fault)
        rospy.loginfo("LATENCY lidarSafety kill -9 -> zero: %.2f sim s", stop)
        self.assertLess(stop, rospy.get_param("/leela_docking_core/obstacle_max_age") + 0.5)
        self.assert_result(SHORT_TIMEOUT + 10.0, GoalStatus.ABORTED, DockingResult.OBSTACLE_TIMEOUT)
        self.assertIn("obstacle_detected", w.client.get_result().message)
        self.assert_still()
        self.assertGreater(w.alignment().distance_m, 0.05, "reached the station with no lidar")
        self.assert_mux_released()

    def test_z_camera_killed_ends_markers_lost(self):
        """kill -9 of fake_marker (the camera source) mid-approach - lidarSafety is dead too by
        now, so the flag is re-published here by hand: MARKERS_LOST after markers_lost_timeout,
        the robot stopped short of the station."""
        w = self.world
        w.obstacle = 0
        w.obstacle_timer = rospy.Timer(rospy.Duration(0.05), w._publish_obstacle)
        self.start_approach()
        os.kill(node_pid("/fake_marker", required=True), signal.SIGKILL)
        self.assert_result(20.0, GoalStatus.ABORTED, DockingResult.MARKERS_LOST)
        self.assert_still()
        self.assertGreater(w.alignment().distance_m, 0.05, "reached the station without markers")
        self.assert_mux_released()


if __name__ == "__main__":
    rospy.init_node("test_lidar_camera_faults")
    run_scenarios("test_lidar_camera_faults", "lidar_camera_faults", LidarCameraFaults, sys.argv)
