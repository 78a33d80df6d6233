#!/usr/bin/env python3
"""rostest node (command_watchdog_clock.test): cmd_vel_watchdog alone with ROS time stopped.

/use_sim_time is true and nothing publishes /clock, so every node's rospy.get_time() stays 0 (the
roscore an earlier simulation left behind). Before the wall-clock backstop one non-zero
command stayed "fresh" for ever and the rospy.Timer of the checks never fired. Now:

- one non-zero Twist on cmd_vel_mux is forwarded and followed by a zero on cmd_vel within
  STOP_DEADLINE (0.5 s) of wall time, and the zero is repeated at the check rate;
- a teleop-like sender at 10 Hz of wall time gets every message through with no zero between;
- the diagnostics report the stopped ROS time (WARN).

This node cannot use ROS time either: every wait and measurement is time.monotonic() and
time.sleep (rospy.sleep and rospy.Rate would block for ever). Message times are taken in the
subscriber callback, on arrival.
"""
import sys
import threading
import time
import unittest

import rosgraph
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist

from wall_wait import wait_until

STOP_DEADLINE = 0.5      # s of wall time, the last command -> zero on cmd_vel
CHECK_RATE = 20.0        # Hz, config/cmd_vel_watchdog.yaml's check_rate
SPEED = 0.2              # m/s, the command of the issue


def values(msg):
    return (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z)


def twist(linear_x):
    msg = Twist()
    msg.linear.x = linear_x
    return msg


class WatchdogWithStoppedRosTime(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.received = []          # (wall time of arrival, the six components)
        cls.diagnostics = []       # (wall time, DiagnosticStatus of the watchdog)
        cls.pub = rospy.Publisher("/cmd_vel_mux", Twist, queue_size=10, tcp_nodelay=True)
        cls.sub = rospy.Subscriber("/cmd_vel", Twist, cls.on_cmd_vel, queue_size=100, tcp_nodelay=True)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics, queue_size=20)
        wait_until(lambda: cls.pub.get_num_connections() > 0, "cmd_vel_watchdog subscribing to /cmd_vel_mux", 30.0)
        wait_until(lambda: cls.sub.get_num_connections() > 0, "cmd_vel_watchdog publishing /cmd_vel", 30.0)
        # Both connections through: the stale watchdog's zeros (at its check rate) arrive here.
        wait_until(lambda: cls.received, "the watchdog's first message on /cmd_vel", 30.0)

    @classmethod
    def on_cmd_vel(cls, msg):
        with cls.lock:
            cls.received.append((time.monotonic(), values(msg)))

    @classmethod
    def on_diagnostics(cls, msg):
        with cls.lock:
            cls.diagnostics += [(time.monotonic(), s) for s in msg.status if "watchdog" in s.name.lower()]

    def since(self, t0):
        with self.lock:
            return [(t, v) for t, v in self.received if t >= t0]

    def zero_after(self, t0, command):
        """Wall time of the first zero on cmd_vel after ``command`` was forwarded (sent at t0), or
        None (not forwarded yet, or no zero after it yet)."""
        got = self.since(t0)
        forwarded = [i for i, (_, v) in enumerate(got) if v == command]
        if not forwarded:
            return None
        zeros = [t for t, v in got[forwarded[-1] + 1:] if v == (0.0,) * 6]
        return zeros[0] if zeros else None

    def wait_zero_after(self, t0, command):
        """Wall time of the first zero on cmd_vel after ``command`` (sent at t0) was forwarded."""
        try:
            wait_until(lambda: self.zero_after(t0, command) is not None,
                       f"{command} forwarded to /cmd_vel and a zero after it", 5.0)
        except AssertionError as error:
            raise AssertionError(f"{error}; /cmd_vel since: {[v for _, v in self.since(t0)][:8]}")
        return self.zero_after(t0, command)

    def test_1_ros_time_is_stopped(self):
        """The situation of the issue: use_sim_time true, no /clock, ROS time 0."""
        self.assertIs(rospy.get_param("/use_sim_time"), True)
        published = [topic for topic, _ in rosgraph.Master(rospy.get_name()).getPublishedTopics("")]
        self.assertNotIn("/clock", published)
        self.assertEqual(rospy.get_time(), 0.0)

    def test_2_one_command_is_stopped_within_half_a_second_of_wall_time(self):
        command = (SPEED, 0.0, 0.0, 0.0, 0.0, 0.0)
        t0 = time.monotonic()
        self.pub.publish(twist(SPEED))
        delay = self.wait_zero_after(t0, command) - t0
        print(f"command_watchdog_clock: zero on /cmd_vel {delay:.3f} s of wall time after the "
              f"{SPEED} m/s command (ROS time {rospy.get_time():g})", flush=True)
        rospy.loginfo("zero on /cmd_vel %.3f s of wall time after the command", delay)
        self.assertLessEqual(delay, STOP_DEADLINE, f"zero {delay:.3f} s after the command")
        # Repeated at the check rate while nothing fresh arrives.
        t1 = time.monotonic()
        time.sleep(1.0)
        zeros = [v for _, v in self.since(t1) if v == (0.0,) * 6]
        self.assertEqual(len(zeros), len(self.since(t1)), "only zeros while stale")
        self.assertGreaterEqual(len(zeros), 0.7 * CHECK_RATE, f"{len(zeros)} zeros in 1 s")
        self.assertEqual(rospy.get_time(), 0.0, "ROS time moved: the test did not test a stopped clock")

    def test_3_a_live_sender_is_not_interrupted(self):
        """teleop at 10 Hz of wall time: every message through, no zero between them."""
        t0 = time.monotonic()
        sent = []
        for i in range(15):
            command = (0.1 + 1e-3 * i, 0.0, 0.0, 0.0, 0.0, 0.3)
            msg = twist(command[0])
            msg.angular.z = command[5]
            self.pub.publish(msg)
            sent.append(command)
            time.sleep(max(0.0, t0 + 0.1 * (i + 1) - time.monotonic()))
        last = sent[-1]
        self.wait_zero_after(t0, last)
        got = [v for _, v in self.since(t0)]
        first = got.index(sent[0])
        stream = got[first:got.index(last) + 1]
        self.assertEqual(stream, sent, "every command forwarded, in order, with no zero between them")

    def test_4_the_stopped_ros_time_is_reported(self):
        def reported():
            with self.lock:
                return [s for _, s in self.diagnostics
                        if s.level == DiagnosticStatus.WARN and "ROS time stopped" in s.message]
        t0 = time.monotonic()
        self.pub.publish(twist(SPEED))     # commands arriving while ROS time stands still
        wait_until(lambda: reported(), "a WARN of the stopped ROS time on /diagnostics", 5.0)
        status = reported()[-1]
        keys = {kv.key: kv.value for kv in status.values}
        self.assertIn("use_sim_time", status.message)
        self.assertNotEqual(keys.get("ROS time stopped (s of wall time)", "no"), "no")
        self.assertGreaterEqual(int(keys["ROS time stops (while commands arrive)"]), 1)
        self.wait_zero_after(t0, (SPEED, 0.0, 0.0, 0.0, 0.0, 0.0))


if __name__ == "__main__":
    rospy.init_node("test_command_watchdog_clock")
    rostest.rosrun("leela_docking", "command_watchdog_clock", WatchdogWithStoppedRosTime, sys.argv)
