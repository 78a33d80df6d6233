#!/usr/bin/env python3
"""rostest node (docking_apriltag.test): the docking core docks from the approach point with
only apriltag_relay's ar_pose_marker to go by, and what the relay publishes is what fake_marker
saw (ids and poses, frame by frame): the 180 deg turn of the marker sheet's tags is undone."""
import sys
import threading

import numpy as np
import rospy
from actionlib_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray

from scenario import Scenario, run_scenarios
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.msg import ArMarkers
from leela_docking.ros.conversions import transform3d_from_pose

DOCK_TIMEOUT = 150.0     # sim s, as docking_scenarios


class DockingThroughApriltagRelay(Scenario):
    def setUp(self):
        super().setUp()
        self.lock = threading.Lock()
        self.seen = {}        # stamp -> {id: Transform3D} of fake_marker
        self.relayed = {}     # stamp -> {id: Transform3D} of apriltag_relay
        self.diagnostics = {}
        self.subs = [rospy.Subscriber("fake_marker/markers", ArMarkers, self._keep(self.seen), queue_size=50),
                     rospy.Subscriber("ar_pose_marker", ArMarkers, self._keep(self.relayed), queue_size=50),
                     rospy.Subscriber("/diagnostics", DiagnosticArray, self._on_diagnostics, queue_size=20)]

    def tearDown(self):
        for s in self.subs:
            s.unregister()
        super().tearDown()

    def _keep(self, into):
        def on_markers(msg):
            with self.lock:
                into[msg.header.stamp.to_nsec()] = {m.id: transform3d_from_pose(m.pose.pose) for m in msg.markers}
        return on_markers

    def _on_diagnostics(self, msg):
        for s in msg.status:
            if s.name.startswith("apriltag_relay"):
                with self.lock:
                    self.diagnostics = {v.key: v.value for v in s.values}

    def test_dock_from_approach_point_through_apriltag_relay(self):
        w = self.world
        self.start_at(w.approach_pose())
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertIn(DockingState.DOCKING_STATION, w.feedback_states())
        self.assertIn(DockingState.MATING, w.feedback_states())
        self.assert_docked()
        self.assert_still()
        with self.lock:
            both = sorted(set(self.seen) & set(self.relayed))
            pairs = [(self.seen[t], self.relayed[t]) for t in both]
            diagnostics = dict(self.diagnostics)
        self.assertGreater(len(pairs), 20, "too few camera frames both seen and relayed")
        with_markers = 0
        for seen, relayed in pairs:
            self.assertEqual(sorted(seen), sorted(relayed))
            with_markers += bool(seen)
            for marker_id, pose in seen.items():
                np.testing.assert_allclose(relayed[marker_id].rotation, pose.rotation, atol=1e-6)
                np.testing.assert_allclose(relayed[marker_id].translation, pose.translation, atol=1e-6)
        self.assertGreater(with_markers, 10, "the station was hardly ever in view")
        self.assertFalse([k for k in diagnostics if k.startswith("dropped")], diagnostics)


if __name__ == "__main__":
    run_scenarios("test_docking_apriltag", "docking_apriltag", DockingThroughApriltagRelay, sys.argv)
