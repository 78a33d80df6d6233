#!/usr/bin/env python3
"""rostest node: the package's generated messages import, and an ArMarkers message published on a
topic comes back to this node's own subscriber unchanged."""
import sys
import threading
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped

from leela_docking.msg import (ArMarker, ArMarkers, leela_dockingAction, leela_dockingFeedback,
                               leela_dockingGoal, leela_dockingResult)

TOPIC = "smoke_markers"


class SmokeTest(unittest.TestCase):

    def test_action_messages_generated(self):
        action = leela_dockingAction()
        self.assertEqual(leela_dockingGoal.DOCK, 0)
        self.assertEqual(leela_dockingGoal.UNDOCK, 2)
        self.assertEqual(leela_dockingResult.SUCCESS, 0)
        self.assertEqual(leela_dockingFeedback.MATING, 3)
        self.assertEqual(action.action_goal.goal.docking_command, 0)
        self.assertIsInstance(action.action_result.result, leela_dockingResult)

    def test_markers_round_trip(self):
        received = []
        got = threading.Event()

        def callback(msg):
            received.append(msg)
            got.set()

        sub = rospy.Subscriber(TOPIC, ArMarkers, callback)
        pub = rospy.Publisher(TOPIC, ArMarkers, queue_size=1, latch=True)
        sent = ArMarkers()
        sent.header.frame_id = "camera_optical"
        sent.header.stamp = rospy.Time(12, 345)
        for marker_id, x in ((0, 0.1), (1, 0.0), (2, -0.1)):
            pose = PoseStamped()
            pose.header.frame_id = "camera_optical"
            pose.pose.position.x = x
            pose.pose.position.z = 0.8
            pose.pose.orientation.w = 1.0
            sent.markers.append(ArMarker(id=marker_id, confidence=100, pose=pose))
        pub.publish(sent)
        self.assertTrue(got.wait(15.0), "no ArMarkers came back on /%s" % TOPIC)
        sub.unregister()
        msg = received[0]
        self.assertEqual(msg.header.frame_id, "camera_optical")
        self.assertEqual(msg.header.stamp, rospy.Time(12, 345))
        self.assertEqual([m.id for m in msg.markers], [0, 1, 2])
        self.assertEqual([m.confidence for m in msg.markers], [100, 100, 100])
        self.assertAlmostEqual(msg.markers[2].pose.pose.position.x, -0.1)
        self.assertAlmostEqual(msg.markers[1].pose.pose.position.z, 0.8)


if __name__ == "__main__":
    rospy.init_node("test_smoke")
    rostest.rosrun("leela_docking", "smoke", SmokeTest, sys.argv)
