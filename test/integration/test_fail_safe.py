#!/usr/bin/env python3
"""rostest node (fail_safe.test): inputs that lie, go silent or hang never move the robot on, and
never end in a false success. Each test names its expected outcome; every outcome is
checked on the ground truth and the commands, not only on the result code."""
import math
import os
import signal
import sys
import time

import actionlib
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Bool

from scenario import Recorder, Scenario, node_pid, run_scenarios
from test_docking_faults import Relay
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.msg import ArMarker, ArMarkers, leela_dockingAction, leela_dockingGoal

DOCK_TIMEOUT = 150.0   # sim s
SHORT_TIMEOUT = 5.0    # sim s, obstacle_timeout in fail_safe.test


class InjectingRelay(Relay):
    """The faults relay, plus an endstop forced closed and extra marker messages."""

    def __init__(self):
        super().__init__()
        self.force_closed = False

    def on_endstop(self, msg):
        self.endstop_pub.publish(Bool(True) if self.force_closed else (msg if self.endstop else Bool(False)))

    def inject_marker(self, marker_id: int, distance: float) -> None:
        msg = ArMarkers()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = "camera_optical_frame"
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.z = distance
        pose.pose.orientation.x = 1.0    # marker z toward the camera: a face seen head on
        msg.markers.append(ArMarker(header=msg.header, id=marker_id, confidence=100, pose=pose))
        self.marker_pub.publish(msg)


class FailSafe(Scenario):
    relay: InjectingRelay = None
    diagnostics: Recorder = None

    def setUp(self):
        super().setUp()
        self.relay.markers = self.relay.endstop = True
        self.relay.force_closed = False
        self.tf_buffer = getattr(FailSafe, "tf_buffer", None)
        if FailSafe.diagnostics is None:
            FailSafe.diagnostics = Recorder("/diagnostics", DiagnosticArray)

    def tearDown(self):
        self.relay.force_closed = False
        super().tearDown()

    def core_diagnostics(self) -> dict:
        """The key/values of leela_docking_core's latest diagnostic status."""
        latest = self.diagnostics.latest
        for status in (latest.status if latest else []):
            if "Docking core" in status.name:
                return {kv.key: kv.value for kv in status.values}
        return {}

    def pulse_endstop(self, duration: float) -> float:
        """Close the endstop for ``duration`` sim s; returns the pulse's start time."""
        t0 = rospy.get_time()
        self.relay.force_closed = True
        self.world.sleep(duration)
        self.relay.force_closed = False
        return t0

    def test_endstop_pulse_while_searching_is_no_success(self):
        """Facing away 0.98 m from the face, 1 s of endstop while SEARCHING: the robot stops for
        the pulse (never turns with a closed endstop), the goal does not end, and afterwards it
        searches on, finds the station and docks for real."""
        w = self.world
        self.start_at(w.station_pose(0.98, 0.0, turned=math.pi))
        w.send_goal(DockingCommand.DOCK)
        self.wait_for_state(DockingState.SEARCHING_STATION, 10.0)
        self.assertTrue(w.wait(lambda: w.cmd_docking.latest is not None and abs(w.cmd_docking.latest[1]) > 0.05, 5.0),
                        "the robot is not turning to search")
        t0 = self.pulse_endstop(1.0)
        t1 = rospy.get_time()
        self.assertTrue(w.goal_active(), f"the goal ended on a 1 s endstop pulse: {w.client.get_result()}")
        # Counted in control periods, not seconds: the closure reaches the core within a period
        # or two of the relay, the turn ramps down within one more, then only zeros.
        # (The relay forwards the closure with the simulator's next endstop message; under load a
        # few periods pass before the core sees it. 1e-9: the limiter's ramp ends at float dust.)
        during = [c for t, c in w.cmd_docking.since(t0, t1)]
        still = [max(abs(v) for v in c) < 1e-9 for c in during]
        first_zero = next((i for i, z in enumerate(still) if z), None)
        self.assertIsNotNone(first_zero, f"never stopped during the pulse: {during}")
        self.assertLessEqual(first_zero, 6, f"stopped only after {first_zero} commands: {during}")
        self.assertTrue(all(still[first_zero:]), f"the robot was commanded to move with the endstop closed: {during}")
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertNotIn("already docked", w.client.get_result().message)
        self.assert_docked()
        self.assert_mux_released()

    def test_endstop_pulse_while_docking_is_ignored(self):
        """1 s of endstop mid-approach, 0.5 m from the face: a false contact by the station
        estimate, ignored; the approach goes on and ends docked and charging at the station."""
        w = self.world
        self.start_approach()
        self.pulse_endstop(1.0)
        self.assertTrue(w.goal_active(), f"the goal ended on a false contact: {w.client.get_result()}")
        self.assertGreater(w.alignment().distance_m, 0.2, "the robot was already at the station")
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assertIn("charging", w.client.get_result().message)
        self.assert_docked()
        self.assert_mux_released()

    def test_marker_at_1e9_m_is_dropped(self):
        """A centre-marker pose 1e9 m away mid-approach: dropped; the station estimate (tf
        odom -> station_estimate) does not move and the robot docks."""
        w = self.world
        self.start_approach()
        before = self.tf_buffer.lookup_transform("odom", "station_estimate", rospy.Time(0), rospy.Duration(2.0))
        for _ in range(5):
            self.relay.inject_marker(w.station.centre_marker_id, 1e9)
            w.sleep(0.1)
        after = self.tf_buffer.lookup_transform("odom", "station_estimate", rospy.Time(0), rospy.Duration(2.0))
        a, b = before.transform.translation, after.transform.translation
        self.assertLess(math.hypot(a.x - b.x, a.y - b.y), 0.05, "the station estimate jumped")
        # A station estimate pulled toward a marker 1e9 m away would turn the robot toward it at up
        # to max_angular_speed; the approach from the approach point stays well below half of that.
        hard = 0.5 * float(rospy.get_param("/leela_docking_core/max_angular_speed"))
        turns = [abs(c[1]) for _, c in w.cmd_docking.since(rospy.get_time() - 0.5)]
        self.assertLess(max(turns, default=0.0), hard, "the robot turned hard after the bad marker")
        # The core's diagnostics count the drops and report its inputs.
        self.assertTrue(w.wait(lambda: int(self.core_diagnostics().get("dropped: out_of_range", 0)) >= 5, 5.0),
                        f"diagnostics: {self.core_diagnostics()}")
        values = self.core_diagnostics()
        for key in ("state", "odom age (s)", "obstacle_detected age (s)", "dock_endstop age (s)",
                    "detections per second", "mux selected", "mux held by the core"):
            self.assertIn(key, values)
        self.assertEqual(values["mux selected"], "/cmd_vel_docking")
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assert_docked()

    def test_rapid_goal_cancel_pairs_never_report_success(self):
        """50 goal/cancel pairs as fast as a client can send them: every goal ends in a terminal
        state that is not SUCCEEDED, with docking_result PREEMPTED (never 0); none runs later; the
        robot ends still with a zero command and the mux handed back."""
        w = self.world
        self.start_at(w.approach_pose())
        client = actionlib.ActionClient("leela_docking", leela_dockingAction)
        self.assertTrue(client.wait_for_server(rospy.Duration(10.0)))
        handles = []
        for _ in range(50):
            gh = client.send_goal(leela_dockingGoal(docking_command=DockingCommand.DOCK))
            gh.cancel()
            handles.append(gh)
        done = lambda: all(gh.get_comm_state() == actionlib.CommState.DONE for gh in handles)  # noqa: E731
        self.assertTrue(w.wait(done, 30.0), "not every goal reached a terminal state")
        ends = [(gh.get_terminal_state(), gh.get_result()) for gh in handles]
        self.assertFalse([s for s, _ in ends if s == GoalStatus.SUCCEEDED], "a cancelled goal succeeded")
        codes = sorted({(s, r.docking_result if r is not None else None) for s, r in ends}, key=str)
        # Every result the server sent says PREEMPTED. A goal whose cancel overtook it may be given
        # up by actionlib's client (LOST, no result): a failure for the clients, never a success.
        self.assertEqual({c for s, c in codes if s != GoalStatus.LOST}, {DockingResult.PREEMPTED},
                         f"terminal (status, result) {codes}")
        self.assertEqual({c for s, c in codes if s == GoalStatus.LOST} - {None}, set(), f"{codes}")
        # No goal runs after its client gave it up, however late it reaches the server.
        t_done = rospy.get_time()
        w.sleep(6.0)    # past actionlib's 5 s status_list_timeout, which once let a late goal run
        running = [s for t, s in w.state.since(t_done) if s != DockingState.IDLE]
        self.assertEqual(running, [], "a cancelled goal ran after its client was told it ended")
        self.assert_still()
        self.assert_mux_released()

    def test_undock_when_not_docked_is_refused(self):
        """UNDOCK at the approach point (no contact, 0.6 m from the plates): NOT_DOCKED, and the
        robot does not move."""
        w = self.world
        self.start_at(w.approach_pose())
        start = w.pose()
        self.run_goal(DockingCommand.UNDOCK, 10.0, GoalStatus.ABORTED, DockingResult.NOT_DOCKED)
        self.assert_still()
        p = w.pose()
        self.assertLess(math.hypot(p.x - start.x, p.y - start.y), 0.003, "the robot moved")
        self.assert_mux_released()

    def test_silent_obstacle_flag_stops_the_robot(self):
        """obstacle_detected goes silent mid-approach (lidarSafety dead or hung): within
        obstacle_max_age plus a control period the robot is commanded to zero and stands still
        waiting; when the flag comes back the approach resumes and docks."""
        w = self.world
        self.start_approach()
        w.obstacle_timer.shutdown()
        t_silent = rospy.get_time()
        try:
            self.assertTrue(w.wait(lambda: w.feedback and w.feedback[-1][1].waiting_for_obstacle, 2.0),
                            "the core did not treat the silent flag as an obstacle")
            max_age = rospy.get_param("/leela_docking_core/obstacle_max_age")
            stopped = next((t for t, c in w.cmd_docking.since(t_silent) if c == (0.0, 0.0)), None)
            self.assertIsNotNone(stopped)
            self.assertLess(stopped - t_silent, max_age + 0.25, "stopped too late after the flag went silent")
            self.assert_still(duration=1.0, settle=0.5)
            self.assertTrue(w.goal_active())
        finally:
            w.obstacle_timer = rospy.Timer(rospy.Duration(0.05), w._publish_obstacle)
        self.assert_result(DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assert_docked()

    def test_zz_hung_camera_source_ends_markers_lost(self):
        """fake_marker hung (SIGSTOP) mid-approach: no detections; MARKERS_LOST after
        markers_lost_timeout, the robot stopped short of the station. (Runs last: it leaves the
        camera source resumed, but its timing disturbed.)"""
        w = self.world
        self.start_approach()
        pid = node_pid("/fake_marker", required=True)
        os.kill(pid, signal.SIGSTOP)
        try:
            self.assert_result(20.0, GoalStatus.ABORTED, DockingResult.MARKERS_LOST)
            self.assert_still()
            self.assertGreater(w.alignment().distance_m, 0.05, "reached the station without markers")
        finally:
            os.kill(pid, signal.SIGCONT)
        self.assert_mux_released()

    def test_zzz_stopped_ros_time_ends_the_goal_time_stopped(self):
        """leela_simulator hung (SIGSTOP) mid-approach: /clock stops, so ROS time stands still
        for every node. The core's loop sees it on the wall clock: zero on cmd_vel_docking and
        TIME_STOPPED within clock_stall_timeout (1 s) plus a control period, not never.
        (Runs after everything else: the clock resumes, but every node's timing is disturbed.)"""
        w = self.world
        self.start_approach()
        pid = node_pid("/leela_simulator", required=True)
        os.kill(pid, signal.SIGSTOP)
        try:
            t0 = time.monotonic()
            while w.goal_active() and time.monotonic() - t0 < 15.0:
                time.sleep(0.02)     # wall clock: rospy's time stands still
            elapsed = time.monotonic() - t0
            result = w.client.get_result()
            time.sleep(0.2)
            last_command = w.cmd_docking.latest
        finally:
            os.kill(pid, signal.SIGCONT)
        self.assertFalse(w.goal_active(), "the goal never ended with ROS time stopped")
        self.assertEqual(result.docking_result, DockingResult.TIME_STOPPED, result.message)
        self.assertIn("not advanced", result.message)
        self.assertLess(elapsed, 3.0)
        self.assertEqual(last_command, (0.0, 0.0))


if __name__ == "__main__":
    rospy.init_node("test_fail_safe")
    FailSafe.relay = InjectingRelay()
    FailSafe.tf_buffer = tf2_ros.Buffer()
    FailSafe.tf_listener = tf2_ros.TransformListener(FailSafe.tf_buffer)
    run_scenarios("test_fail_safe", "fail_safe", FailSafe, sys.argv)
