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
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.msg import ArMarkers

DOCK_TIMEOUT = 150.0   # sim s
SHORT_TIMEOUT = 5.0    # sim s, obstacle_timeout and mating_timeout in docking_faults.test


class Relay:
    """/ar_pose_marker -> test/ar_pose_marker and /dock_endstop -> test/dock_endstop, or, when
    switched off, camera frames without markers and an endstop that stays open."""

    def __init__(self):
        self.markers = True
        self.endstop = True
        self.last_marker_stamp = None   # header stamp of the last frame with markers passed on
        self.marker_pub = rospy.Publisher("/test/ar_pose_marker", ArMarkers, queue_size=10)
        self.endstop_pub = rospy.Publisher("/test/dock_endstop", Bool, queue_size=10)
        rospy.Subscriber("/ar_pose_marker", ArMarkers, self.on_markers, queue_size=10)
        rospy.Subscriber("/dock_endstop", Bool, self.on_endstop, queue_size=10)

    def on_markers(self, msg):
        if not self.markers:
            msg = ArMarkers(header=msg.header)
        elif msg.markers:
            self.last_marker_stamp = msg.header.stamp.to_sec()
        self.marker_pub.publish(msg)

    def on_endstop(self, msg):
        self.endstop_pub.publish(msg if self.endstop else Bool(False))


def first(steps, predicate, start=0):
    """Index of the first control step from ``start`` that satisfies ``predicate``, or None."""
    return next((i for i in range(start, len(steps)) if predicate(steps[i][1])), None)


# The core reads the clock at the start of each control step and stamps the step's feedback when
# it publishes it, a little later: a step's stamp is at or after its clock reading, and the next
# step's reading at or after that stamp. So a duration the core measured between two steps is
# bounded by the stamps of the steps around them, whatever the load, and at most two steps (the
# one under way when a time limit passed, and the next, which must act on it) carry stamps after
# the limit.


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
        self.assert_result(20.0, GoalStatus.ABORTED, DockingResult.MARKERS_LOST)
        steps = w.goal_steps()
        self.assertTrue(steps, "the goal's last control step never arrived")
        last_marker = self.relay.last_marker_stamp
        timeout = rospy.get_param("/leela_docking_core/markers_lost_timeout")
        # The core times the loss from the stamp of the last frame with markers it got: that is
        # the relay's last one, or (if the core dropped that frame) one camera period earlier.
        frame = 1.0 / rospy.get_param("/fake_marker/rate", 14.0)
        self.assertGreater(steps[-1][0] - last_marker, timeout - frame, "gave up before markers_lost_timeout")
        late = [t for t, _ in steps if t > last_marker + timeout]
        self.assertLessEqual(len(late), 2, f"went on for {len(late)} control periods after markers_lost_timeout")
        self.assertEqual(w.cmd_docking.latest, (0.0, 0.0), "the last cmd_vel_docking command is not zero")
        self.assert_still()
        self.assertGreater(w.alignment().distance_m, 0.05, "reached the station without markers")
        self.assert_mux_released()

    def test_obstacle_pauses_approach(self):
        w = self.world
        self.start_approach()
        t_obstacle = rospy.get_time()
        w.obstacle = 1
        self.assertTrue(w.delivered(lambda: any(s.waiting_for_obstacle for _, s in w.steps.since(t_obstacle))),
                        "no control step showed waiting_for_obstacle")
        steps = w.steps.since(t_obstacle)
        driving = first(steps, lambda s: s.waiting_for_obstacle)
        # A failure guard, in control periods (2 s sim): the flag reaches the core within a few.
        self.assertLessEqual(driving, 20, f"{driving} control steps after the obstacle appeared before pausing")
        self.assert_still(duration=1.5, settle=0.5)
        self.assertTrue(w.goal_active(), "the goal ended while waiting for the obstacle")
        # The step that sees the obstacle commands zero, and so does every step while it stays:
        # from the first zero after the obstacle on, the commands are zero (in the order sent;
        # the ones before it were sent before the flag reached the core).
        after = [c for _, c in w.cmd_docking.since(t_obstacle)]
        self.assertIn((0.0, 0.0), after, "no zero command after the obstacle appeared")
        self.assertEqual([c for c in after[after.index((0.0, 0.0)):] if c != (0.0, 0.0)], [],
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
        steps = w.goal_steps()
        self.assertTrue(steps, "the goal's last control step never arrived")
        i = first(steps, lambda s: s.waiting_for_obstacle)
        self.assertIsNotNone(i, "no control step showed waiting_for_obstacle")
        self.assertGreater(i, 0, "waiting from the goal's first step: start_approach did not drive")
        # The core's wait began at the clock reading of step i: after step i-1's stamp, at or
        # before step i's.
        waiting = steps[i][0]
        self.assertGreater(steps[-1][0] - steps[i - 1][0], SHORT_TIMEOUT, "gave up before obstacle_timeout")
        late = [t for t, _ in steps if t > waiting + SHORT_TIMEOUT]
        self.assertLessEqual(len(late), 2, f"waited {len(late)} control periods longer than obstacle_timeout")
        poses = [p for _, p in w.truth.since(waiting + 0.5)]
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
        steps = w.goal_steps()
        self.assertTrue(steps, "the goal's last control step never arrived")
        mating = first(steps, lambda s: s.docking_state == DockingState.MATING)
        self.assertIsNotNone(mating, "never mated")
        backing = first(steps, lambda s: s.docking_state == DockingState.UNDOCKING, mating)
        self.assertIsNotNone(backing, "did not back off")
        self.assertGreater(mating, 0)
        # Mating time counts from the clock reading of the first MATING step (after the stamp of
        # the step before it) to that of the first backing-off step (at or before its stamp).
        self.assertGreater(steps[backing][0] - steps[mating - 1][0], SHORT_TIMEOUT, "backed off before mating_timeout")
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
