#!/usr/bin/env python3
"""rostest node (marker_detector_idle.test): nodes/marker_detector's ``detect: while_docking``.

Frames of room301 at 0.8 m (the tiny renderer of the unit tests) arrive at 10 Hz throughout and
a GoalStatusArray on /leela_docking/status at 5 Hz when a test sets its codes (None: silent, as
from a dead core). "Nothing published while idle" is judged over frames sent after the node
went idle (by the images' stamps), once the frames demonstrably passed it by: with
unsubscribe_idle (marker_detector_idle.test, the shipped default) the node has dropped its image
subscription (the publisher counts no subscriber) and 10 more frames went out; without it
(marker_detector_idle_subscribed.test) its /diagnostics counted 10 more frames skipped idle. A
waited condition, no fixed sleep.

- without a goal: no ArMarkers at all, /diagnostics says idle and why, frames counted skipped;
- a goal ACTIVE: the station's markers; the goal finished: idle again after hold_time;
- ~enable_detections true: searching without a goal; false: idle again; false never stops the
  search a goal needs;
- the status topic falling silent mid-goal stops the search after status_timeout;
- a goal message alone (no status at all) starts the search at once.
"""
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from actionlib_msgs.msg import GoalID, GoalStatus, GoalStatusArray
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import SetBool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "unit"))
import test_camera as synth  # the tiny renderer of the unit tests
from test_marker_detector import camera_info, image
from wall_wait import wait_until

from leela_docking.msg import ArMarkers, leela_dockingActionGoal

NODE = "/marker_detector"
WAIT = 20.0          # wall s, a limit for what must come
SKIPPED = 10         # idle frames (1 s of them) that must pass without an ArMarkers


class MarkerDetectorIdleTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.received = []              # ArMarkers
        cls.arrivals = []              # (arrival time, ArMarkers)
        cls.diagnostics = None         # (message, {key: value}) of the last "marker detector" status
        cls.status_codes = None        # None: no status published
        cls.published = 0              # frames sent
        cls.unsubscribing = rospy.get_param(NODE + "/unsubscribe_idle")
        rospy.Subscriber("/ar_pose_marker", ArMarkers, cls.on_markers)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        cls.image_pub = rospy.Publisher("/cv_camera/image_raw", Image, queue_size=1)
        cls.info_pub = rospy.Publisher("/cv_camera/camera_info", CameraInfo, queue_size=1, latch=True)
        cls.status_pub = rospy.Publisher("/leela_docking/status", GoalStatusArray, queue_size=5)
        cls.goal_pub = rospy.Publisher("/leela_docking/goal", leela_dockingActionGoal, queue_size=1)
        cls.info_pub.publish(camera_info())
        # (Its image subscription waits for a goal when it unsubscribes while idle.)
        wait_until(lambda: (cls.status_pub.get_num_connections() > 0 and cls.goal_pub.get_num_connections() > 0
                            and (cls.unsubscribing or cls.image_pub.get_num_connections() > 0)),
                   "marker_detector's subscriptions", 30.0)
        rospy.wait_for_service(NODE + "/enable_detections", 30.0)
        cls.enable = rospy.ServiceProxy(NODE + "/enable_detections", SetBool)
        cls.frame = image(synth.render(synth.view(0.8, 10.0, 3.0)))
        cls.threads = [threading.Thread(target=cls.publish_images, daemon=True),
                       threading.Thread(target=cls.publish_status, daemon=True)]
        for t in cls.threads:
            t.start()

    # -- the test's inputs: the camera and the docking action's status ---------------------
    @classmethod
    def publish_images(cls):
        rate = rospy.Rate(10.0)
        while not rospy.is_shutdown():
            cls.frame.header.stamp = rospy.Time.now()
            cls.image_pub.publish(cls.frame)
            with cls.lock:
                cls.published += 1
            rate.sleep()

    @classmethod
    def publish_status(cls):
        rate = rospy.Rate(5.0)        # actionlib's status_frequency
        while not rospy.is_shutdown():
            with cls.lock:
                codes = cls.status_codes
            if codes is not None:
                msg = GoalStatusArray()
                msg.header.stamp = rospy.Time.now()
                msg.status_list = [GoalStatus(goal_id=GoalID(id=f"goal-{i}"), status=c) for i, c in enumerate(codes)]
                cls.status_pub.publish(msg)
            rate.sleep()

    def set_status(self, codes):
        with self.lock:
            type(self).status_codes = codes

    # -- what the node says ------------------------------------------------------------------
    @classmethod
    def on_markers(cls, msg):
        with cls.lock:
            cls.received.append(msg)
            cls.arrivals.append((rospy.Time.now(), msg))

    @classmethod
    def on_diagnostics(cls, msg):
        for status in msg.status:
            if "marker detector" in status.name:
                with cls.lock:
                    cls.diagnostics = (status.message, {kv.key: kv.value for kv in status.values})

    def diag(self):
        with self.lock:
            return self.diagnostics or ("", {})

    def skipped(self) -> int:
        return int(self.diag()[1].get("frames skipped idle", 0))

    def markers_after(self, stamp: rospy.Time):
        with self.lock:
            return [m for m in self.received if m.header.stamp > stamp]

    def wait_state(self, detecting: bool, why: str = ""):
        """Until /diagnostics says ``detecting`` and its why contains ``why``."""
        def ok():
            message, values = self.diag()
            return values.get("detecting") == str(detecting) and why in values.get("why", "")
        wait_until(ok, f"/diagnostics detecting={detecting} '{why}' (last: {self.diag()[0]!r})", WAIT)

    def wait_markers_after(self, stamp: rospy.Time):
        """Until an ArMarkers of a frame taken after ``stamp`` lists the station's three markers."""
        wait_until(lambda: any(sorted(m.id for m in msg.markers) == [0, 1, 2] for msg in self.markers_after(stamp)),
                   "the station's markers on /ar_pose_marker", WAIT)

    def sent(self) -> int:
        with self.lock:
            return self.published

    def unsubscribed(self) -> bool:
        return (self.image_pub.get_num_connections() == 0
                and self.diag()[1].get("image subscription", "").startswith("dropped while idle"))

    def assert_idle_from(self, stamp: rospy.Time):
        """SKIPPED more frames passed the node by after ``stamp`` (unsubscribed, or counted skipped
        idle), and no ArMarkers of any frame after it."""
        if self.unsubscribing:
            wait_until(self.unsubscribed, "the image subscription dropped", WAIT)
            before = self.sent()
            wait_until(lambda: self.sent() >= before + SKIPPED, f"{SKIPPED} more frames sent", WAIT)
            self.assertTrue(self.unsubscribed(), "subscribed again while idle")
        else:
            before = self.skipped()
            wait_until(lambda: self.skipped() >= before + SKIPPED, f"{SKIPPED} more frames skipped idle", WAIT)
        self.assertEqual(self.markers_after(stamp), [], "ArMarkers published while idle")

    # -- the tests ---------------------------------------------------------------------------
    def test_1_idle_by_default_without_a_goal(self):
        self.wait_state(False, "idle: no docking goal active (mode while_docking")
        self.assert_idle_from(rospy.Time(0))
        if self.unsubscribing:
            self.assertEqual(self.image_pub.get_num_connections(), 0, "subscribed to the images while idle")
        message, values = self.diag()
        self.assertTrue(message.startswith("idle: no docking goal active (mode while_docking"), message)
        self.assertEqual(values["mode (detect)"], "while_docking")
        self.assertEqual(values["detecting"], "False")
        self.assertEqual(values["frames"], "0")
        with self.lock:
            self.assertEqual(self.received, [], "ArMarkers published without a goal")

    def test_2_searches_while_a_goal_is_active(self):
        start = rospy.Time.now()
        self.set_status([GoalStatus.SUCCEEDED, GoalStatus.ACTIVE])
        self.wait_markers_after(start)
        self.wait_state(True, "docking goal ACTIVE")
        self.assertTrue(self.diag()[0].startswith("searching (docking goal ACTIVE)"), self.diag()[0])
        self.set_status([GoalStatus.SUCCEEDED])        # the goal ended, the core lives on
        self.wait_state(False, "idle: no docking goal active (mode while_docking)")
        self.assert_idle_from(rospy.Time.now())
        self.assertGreaterEqual(int(self.diag()[1]["fresh starts after idle"]), 1)

    def test_3_enable_detections_forces_on_and_off(self):
        self.set_status([])                            # a core without a goal
        self.wait_state(False, "idle: no docking goal active")
        start = rospy.Time.now()
        answer = self.enable(True)
        self.assertTrue(answer.success)
        self.assertIn("searching (enable_detections on", answer.message)
        self.wait_markers_after(start)
        self.wait_state(True, "enable_detections on")
        self.assertEqual(self.diag()[1]["enable_detections"], "on")
        answer = self.enable(False)
        self.assertTrue(answer.success)
        self.assertIn("back to automatic", answer.message)
        self.assertIn("idle: no docking goal active", answer.message)
        self.assert_idle_from(rospy.Time.now())
        # false never blinds a goal: the search goes on while one is active.
        self.set_status([GoalStatus.ACTIVE])
        self.wait_state(True, "docking goal ACTIVE")
        answer = self.enable(False)
        self.assertIn("searching (docking goal ACTIVE)", answer.message)
        self.wait_markers_after(rospy.Time.now())
        self.set_status([])

    def test_4_a_silent_status_topic_disables(self):
        start = rospy.Time.now()
        self.set_status([GoalStatus.ACTIVE])
        self.wait_markers_after(start)
        self.set_status(None)                          # the core died mid-goal
        silenced = time.monotonic()
        self.wait_state(False, "/leela_docking/status silent for")
        self.assertGreater(time.monotonic() - silenced, 1.5, "disabled before status_timeout (2 s)")
        self.assertIn("docking core gone?", self.diag()[0])
        self.assert_idle_from(rospy.Time.now())

    def test_5_a_goal_message_alone_starts_the_search_at_once(self):
        self.set_status(None)                          # no status at all: only the goal can enable
        self.wait_state(False, "silent")
        self.assert_idle_from(rospy.Time.now())
        fresh = int(self.diag()[1]["fresh starts after idle"])
        sent = rospy.Time.now()
        goal = leela_dockingActionGoal()
        goal.header.stamp = sent
        goal.goal_id = GoalID(stamp=sent, id="test-goal")
        self.goal_pub.publish(goal)
        self.wait_markers_after(sent)
        with self.lock:
            first = min(t for t, m in self.arrivals if t > sent and m.markers)
        # Within a frame or two (10 Hz) of the goal: the goal message enabled it (no status here).
        self.assertLess((first - sent).to_sec(), 0.5, "the first detection came late after the goal")
        # The first frame searched after idle ones started afresh (no ROI track from before).
        wait_until(lambda: int(self.diag()[1]["fresh starts after idle"]) > fresh, "a fresh start counted", WAIT)
        self.assert_idle_from(rospy.Time.now() + rospy.Duration(1.0))   # hold_time (1 s) after the goal
        self.assertIn("silent", self.diag()[1]["why"])


if __name__ == "__main__":
    rospy.init_node("test_marker_detector_idle")
    rostest.rosrun("leela_docking", "marker_detector_idle_test", MarkerDetectorIdleTest, sys.argv)
