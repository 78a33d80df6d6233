#!/usr/bin/env python3
"""rostest node (command_watchdog_standby.test): cmd_vel_standby when cmd_vel_watchdog is killed
(kill -9; it respawns 3 s later) or hung (SIGSTOP), while 0.2 m/s Twists come in on cmd_vel_mux
at 10 Hz as from the mux.

- While the watchdog lives - forwarding 10 Hz, forwarding a 3.5 Hz sender (cmd_vel then quiet
  for longer than silence_timeout: the heartbeat keeps the standby silent), idle - the standby
  publishes nothing.
- kill -9: a zero on cmd_vel within STOP_DEADLINE (0.5 s of wall time) of the kill, then only
  the standby's zeros, at its rate, until the respawned watchdog publishes; then the standby falls
  silent.
- SIGSTOP: the same; after SIGCONT the standby falls silent once the watchdog publishes.

Who published a message: the caller id of its connection header. Everything is timed on the wall
clock, at arrival; the delays are printed at the end (STANDBY LATENCY).
"""
import math
import os
import signal
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist

from scenario import node_pid
from wall_wait import wait_until

STOP_DEADLINE = 0.5      # s of wall time, the fault -> zero on cmd_vel
SPEED = 0.2              # m/s, the command of the issue
WATCHDOG, STANDBY = "/cmd_vel_watchdog", "/cmd_vel_standby"
ZERO = (0.0,) * 6
IN_FLIGHT = 0.05         # s: a message the watchdog sent just before the kill may arrive this late
HANDOVER = 0.25          # s after the watchdog's return by which the standby must be silent
ROUNDS = 2               # faults of each kind per run


def values(msg):
    return (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z)


class Feeder:
    """Publishes SPEED on /cmd_vel_mux at ``rate`` Hz of wall time, from a thread of its own."""

    def __init__(self):
        self.pub = rospy.Publisher("/cmd_vel_mux", Twist, queue_size=10, tcp_nodelay=True)
        self.rate = 0.0
        self.stop_event = threading.Event()
        threading.Thread(target=self.run, daemon=True).start()

    def run(self):
        due = time.monotonic()
        while not self.stop_event.is_set() and not rospy.is_shutdown():
            rate = self.rate
            if rate > 0:
                msg = Twist()
                msg.linear.x = SPEED
                self.pub.publish(msg)
            due += 1.0 / rate if rate > 0 else 0.05
            time.sleep(max(0.0, due - time.monotonic()))
            due = max(due, time.monotonic() - 0.05)


class StandbyFaults(unittest.TestCase):
    latencies = []           # (fault, zero after the fault, s; standby messages after the watchdog's return)

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.received = []    # (wall time of arrival, caller id, the six components)
        cls.silence_timeout = float(rospy.get_param(STANDBY + "/silence_timeout"))
        cls.rate = float(rospy.get_param(STANDBY + "/rate"))
        cls.feeder = Feeder()
        cls.sub = rospy.Subscriber("/cmd_vel", Twist, cls.on_cmd_vel, queue_size=200, tcp_nodelay=True)
        wait_until(lambda: cls.feeder.pub.get_num_connections() > 0, "the watchdog subscribing cmd_vel_mux", 30.0)
        wait_until(lambda: cls.sub.get_num_connections() >= 2, "the watchdog and the standby publishing cmd_vel", 30.0)
        wait_until(lambda: cls.since(time.monotonic() - 0.5, caller=WATCHDOG), "the watchdog on cmd_vel", 30.0)
        # Before the watchdog was up the standby may have stood in: wait for its silence.
        wait_until(lambda: not cls.since(time.monotonic() - 1.0, caller=STANDBY), "the standby falling silent", 10.0)

    @classmethod
    def on_cmd_vel(cls, msg):
        caller = msg._connection_header.get("callerid", "")
        with cls.lock:
            cls.received.append((time.monotonic(), caller, values(msg)))

    @classmethod
    def since(cls, t0, t1=math.inf, caller=None):
        with cls.lock:
            return [(t, c, v) for t, c, v in cls.received if t0 <= t < t1 and caller in (None, c)]

    @classmethod
    def tearDownClass(cls):
        cls.feeder.stop_event.set()
        for fault, delay, back, after in cls.latencies:
            line = (f"STANDBY LATENCY {fault}: zero on /cmd_vel {delay:.3f} s of wall time after the "
                    f"fault; watchdog back {back:.2f} s after it; standby messages after its return: {after}")
            print(line, flush=True)
            rospy.loginfo(line)

    def setUp(self):
        self.stopped = []

    def tearDown(self):
        for pid in self.stopped:
            try:
                os.kill(pid, signal.SIGCONT)
            except OSError:
                pass
        self.feeder.rate = 0.0

    # -- helpers -------------------------------------------------------------------------------
    def first_zero_after(self, t0):
        return next((t for t, _, v in self.since(t0) if v == ZERO), None)

    def wait_watchdog_forwarding(self):
        wait_until(lambda: any(v[0] == SPEED for _, _, v in self.since(time.monotonic() - 0.3, caller=WATCHDOG)),
                   "the watchdog forwarding the feed", 10.0)

    def assert_zero_in_time(self, t_fault):
        """The first zero after the fault: the standby's, within STOP_DEADLINE; before it only
        the watchdog's messages still in flight. Returns its time."""
        wait_until(lambda: self.first_zero_after(t_fault) is not None, "a zero on /cmd_vel after the fault", 5.0)
        t_zero = self.first_zero_after(t_fault)
        callers = {c for t, c, v in self.since(t_zero, t_zero + 1e-6) if v == ZERO}
        self.assertIn(STANDBY, callers, f"the first zero after the fault came from {callers}")
        early = [(t - t_fault, c) for t, c, v in self.since(t_fault, t_zero) if v != ZERO]
        self.assertTrue(all(c == WATCHDOG and dt <= IN_FLIGHT for dt, c in early),
                        f"non-zero commands after the fault: {early}")
        self.assertLessEqual(t_zero - t_fault, STOP_DEADLINE,
                             f"zero {t_zero - t_fault:.3f} s of wall time after the fault")
        return t_zero

    def assert_only_standby_zeros(self, t0, t1):
        """In [t0, t1): the standby's zeros, at its rate, and nothing else."""
        got = self.since(t0, t1)
        other = [(round(t - t0, 3), c, v) for t, c, v in got if c != STANDBY or v != ZERO]
        self.assertEqual(other, [], "something but the standby's zeros on /cmd_vel")
        self.assertGreaterEqual(len(got), 0.5 * self.rate * (t1 - t0) - 1,
                                f"{len(got)} zeros in {t1 - t0:.2f} s: not repeated at {self.rate:g} Hz")

    def assert_standby_falls_silent(self, t_back):
        """The standby stops once the watchdog is back (at most one zero of its own in flight) and
        the watchdog forwards the feed again; returns the standby's messages after t_back."""
        wait_until(lambda: any(v[0] == SPEED for _, _, v in self.since(t_back, caller=WATCHDOG)),
                   "the watchdog forwarding the feed again", 10.0)
        # What must not happen can only be watched for: 1.5 s of wall time from the return.
        time.sleep(max(0.0, t_back + 1.5 - time.monotonic()))
        after = self.since(t_back, caller=STANDBY)
        self.assertLessEqual(len(after), 1, f"the standby spoke {len(after)} times after the watchdog's return")
        self.assertEqual([t for t, _, _ in after if t > t_back + HANDOVER], [],
                         f"the standby still speaking {HANDOVER} s after the watchdog's return")
        self.assertTrue(any(v[0] == SPEED for _, _, v in self.since(t_back, caller=WATCHDOG)),
                        "the watchdog does not forward the feed again")
        return len(after)

    # -- tests ---------------------------------------------------------------------------------
    def test_1_standby_is_silent_while_the_watchdog_lives(self):
        t0 = time.monotonic()
        self.feeder.rate = 10.0
        time.sleep(3.0)
        t_slow = time.monotonic()
        self.feeder.rate = 3.5       # 0.29 s between commands: fresh for the watchdog (0.3 s)
        time.sleep(3.0)
        t_idle = time.monotonic()
        self.feeder.rate = 0.0
        time.sleep(2.0)
        t1 = time.monotonic()
        standby = self.since(t0, t1, caller=STANDBY)
        self.assertEqual(standby, [], "the standby spoke while the watchdog lived")
        slow = [t for t, _, _ in self.since(t_slow + 0.5, t_idle, caller=WATCHDOG)]
        gap = max(b - a for a, b in zip(slow, slow[1:]))
        print(f"command_watchdog_standby: longest gap between the watchdog's cmd_vel messages "
              f"forwarding 3.5 Hz: {gap:.3f} s (silence_timeout {self.silence_timeout:g} s)", flush=True)
        self.assertGreater(gap, self.silence_timeout, "cmd_vel alone was never quiet: the heartbeat untested")
        self.assertTrue(self.since(t_idle + 0.5, t1, caller=WATCHDOG), "the idle watchdog's zeros")

    def test_2_watchdog_killed(self):
        for n in range(ROUNDS):
            self.feeder.rate = 10.0
            self.wait_watchdog_forwarding()
            old = node_pid(WATCHDOG, required=True)
            t_kill = time.monotonic()
            os.kill(old, signal.SIGKILL)
            t_zero = self.assert_zero_in_time(t_kill)
            wait_until(lambda: self.since(t_zero, caller=WATCHDOG), "the respawned watchdog on cmd_vel", 30.0)
            t_back = self.since(t_zero, caller=WATCHDOG)[0][0]
            self.assertNotIn(node_pid(WATCHDOG), (None, old), "not a new watchdog")
            self.assertGreater(t_back - t_kill, 2.5, "back before its respawn delay?")
            self.assert_only_standby_zeros(t_zero, t_back)
            after = self.assert_standby_falls_silent(t_back)
            type(self).latencies.append((f"kill -9 #{n + 1}", t_zero - t_kill, t_back - t_kill, after))

    def test_3_watchdog_hung(self):
        for n in range(ROUNDS):
            self.feeder.rate = 10.0
            self.wait_watchdog_forwarding()
            pid = node_pid(WATCHDOG, required=True)
            t_stop = time.monotonic()
            os.kill(pid, signal.SIGSTOP)
            self.stopped.append(pid)
            t_zero = self.assert_zero_in_time(t_stop)
            time.sleep(max(0.0, t_stop + 2.0 - time.monotonic()))
            t_cont = time.monotonic()
            os.kill(pid, signal.SIGCONT)
            self.stopped.remove(pid)
            wait_until(lambda: self.since(t_cont, caller=WATCHDOG), "the resumed watchdog on cmd_vel", 10.0)
            t_back = self.since(t_cont, caller=WATCHDOG)[0][0]
            self.assert_only_standby_zeros(t_zero, t_cont)
            after = self.assert_standby_falls_silent(t_back)
            self.assertEqual(node_pid(WATCHDOG), pid, "the hung watchdog was replaced")
            type(self).latencies.append((f"SIGSTOP #{n + 1}", t_zero - t_stop, t_back - t_stop, after))


if __name__ == "__main__":
    rospy.init_node("test_command_watchdog_standby")
    rostest.rosrun("leela_docking", "command_watchdog_standby", StandbyFaults, sys.argv)
