#!/usr/bin/env python3
"""rostest node (docking_faults.test): faults during a dock goal. The core's ar_pose_marker and
dock_endstop inputs come through this node's relay, which can withhold them; the obstacle flag is
this node's own; obstacle_timeout and mating_timeout are 5 s (sim)."""
import math
import sys

import rospy
from actionlib_msgs.msg import GoalStatus
from std_msgs.msg import Bool

from scenario import Scenario, run_scenarios
from leela_docking.errors import DockingCommand, DockingResult, DockingState
from leela_docking.msg import ArMarkers

DOCK_TIMEOUT = 150.0   # sim s
SHORT_TIMEOUT = 5.0    # sim s, obstacle_timeout and mating_timeout in docking_faults.test


class Relay:
    """/ar_pose_marker -> test/ar_pose_marker and /dock_endstop -> test/dock_endstop, or, when
    switched off, camera frames without markers and an endstop that stays open."""

    def __init__(self):
        self.markers = True
        self.endstop = True
        self.marker_pub = rospy.Publisher("/test/ar_pose_marker", ArMarkers, queue_size=10)
        self.endstop_pub = rospy.Publisher("/test/dock_endstop", Bool, queue_size=10)
        rospy.Subscriber("/ar_pose_marker", ArMarkers, self.on_markers, queue_size=10)
        rospy.Subscriber("/dock_endstop", Bool, self.on_endstop, queue_size=10)

    def on_markers(self, msg):
        if not self.markers:
            msg = ArMarkers(header=msg.header)
        self.marker_pub.publish(msg)

    def on_endstop(self, msg):
        self.endstop_pub.publish(msg if self.endstop else Bool(False))


class DockingFaults(Scenario):
    relay: Relay = None

    def setUp(self):
        super().setUp()
        self.relay.markers = self.relay.endstop = True
        for name in ("obstacle_timeout", "mating_timeout"):
            self.assertEqual(rospy.get_param("/leela_docking_core/" + name), SHORT_TIMEOUT)

    def tearDown(self):
        super().tearDown()
        self.relay.markers = self.relay.endstop = True

    def test_markers_lost_mid_approach(self):
        w = self.world
        self.start_approach()
        self.relay.markers = False
        t_lost = rospy.get_time()
        self.assert_result(20.0, GoalStatus.ABORTED, DockingResult.MARKERS_LOST)
        t_end = rospy.get_time()
        timeout = rospy.get_param("/leela_docking_core/markers_lost_timeout")
        self.assertGreaterEqual(t_end - t_lost, timeout - 0.2, "gave up before markers_lost_timeout")
        self.assertLessEqual(t_end - t_lost, timeout + 2.0, "went on long after markers_lost_timeout")
        self.assertEqual(w.cmd_docking.latest, (0.0, 0.0), "the last cmd_vel_docking command is not zero")
        self.assert_still()
        self.assertGreater(w.alignment().distance_m, 0.05, "reached the station without markers")
        self.assert_mux_released()

    def test_obstacle_pauses_approach(self):
        w = self.world
        self.start_approach()
        w.obstacle = 1
        self.assertTrue(w.wait(lambda: w.feedback and w.feedback[-1][1].waiting_for_obstacle, 2.0),
                        "feedback never showed waiting_for_obstacle")
        t_blocked = rospy.get_time()
        self.assert_still(duration=1.5, settle=0.5)
        self.assertTrue(w.goal_active(), "the goal ended while waiting for the obstacle")
        self.assertEqual([c for t, c in w.cmd_docking.since(t_blocked + 0.3) if c != (0.0, 0.0)], [],
                         "non-zero commands while the obstacle was there")
        last = w.feedback[-1][1]
        self.assertTrue(last.waiting_for_obstacle)
        self.assertEqual(last.docking_state, DockingState.DOCKING_STATION)
        w.obstacle = 0
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertFalse(w.feedback[-1][1].waiting_for_obstacle)
        self.assert_docked()
        self.assert_still()
        self.assert_mux_released()

    def test_obstacle_timeout(self):
        w = self.world
        self.start_approach()
        w.obstacle = 1
        self.assert_result(SHORT_TIMEOUT + 10.0, GoalStatus.ABORTED, DockingResult.OBSTACLE_TIMEOUT)
        t_end = rospy.get_time()
        waiting = w.first_feedback(lambda f: f.waiting_for_obstacle)
        self.assertIsNotNone(waiting, "feedback never showed waiting_for_obstacle")
        self.assertGreaterEqual(t_end - waiting[0], SHORT_TIMEOUT - 0.3, "gave up before obstacle_timeout")
        self.assertLessEqual(t_end - waiting[0], SHORT_TIMEOUT + 1.5, "waited far longer than obstacle_timeout")
        poses = [p for _, p in w.truth.since(waiting[0] + 0.5)]
        self.assertLess(max(math.hypot(p.x - poses[0].x, p.y - poses[0].y) for p in poses), 0.003,
                        "the robot moved while the obstacle was there")
        self.assert_still()
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()

    def test_mating_timeout_backs_off(self):
        w = self.world
        self.relay.endstop = False
        self.start_at(w.approach_pose())
        t0 = rospy.get_time()
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.ABORTED, DockingResult.MATING_TIMEOUT)
        mating = w.first_feedback(lambda f: f.docking_state == DockingState.MATING)
        backing = w.first_feedback(lambda f: f.docking_state == DockingState.UNDOCKING)
        self.assertIsNotNone(mating, "never mated")
        self.assertIsNotNone(backing, "did not back off")
        self.assertGreaterEqual(backing[0] - mating[0], SHORT_TIMEOUT - 0.3, "backed off before mating_timeout")
        closest = min(w.alignment(p).distance_m for _, p in w.truth.since(t0))
        self.assertLess(closest, 0.03, "never got near the face")
        self.assert_still()
        final = w.alignment().distance_m
        self.assertGreaterEqual(final, w.undock_distance - 0.03, f"backed off only to {final:.3f} m")
        self.assertGreater(final, closest + 0.3)
        self.assertFalse(w.endstop.latest)
        self.assert_mux_released()


if __name__ == "__main__":
    rospy.init_node("test_docking_faults")
    DockingFaults.relay = Relay()
    run_scenarios("test_docking_faults", "docking_faults", DockingFaults, sys.argv)
