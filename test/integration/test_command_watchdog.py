#!/usr/bin/env python3
"""rostest node (command_watchdog.test, command_watchdog_core_killed.test): the command watchdog
against faults, in the simulated world with the shared include (mux_cmdvel -> cmd_vel_mux ->
cmd_vel_watchdog -> cmd_vel -> leela_simulator, whose motor model repeats the last command;
cmd_vel_standby beside the watchdog).

Whatever stops publishing mid-motion - the docking core killed (kill -9) or hung (SIGSTOP), the
mux killed, a client on cmd_vel_nav going quiet - /cmd_vel must carry zero within 0.5 sim s of the
last command and the ground truth must stop (allowing the motor lag); live 10 Hz commands on
cmd_vel_nav must all be forwarded with no zero between them. Nodes are found through the master
(rosnode.get_api_uri + getPid) and signalled with os.kill. Time is sim time (rospy follows
/clock); every wait has a wall guard (World.wait).

The private parameter ``~case`` picks the tests: ``faults`` (every node survives or respawns)
or ``core_killed`` (kill -9 of leela_docking_core, which does not respawn: alone in its file).
"""
import math
import os
import signal
import sys
import threading

import rospy
from actionlib_msgs.msg import GoalStatus
from geometry_msgs.msg import Twist

from scenario import NAV_INPUT, Recorder, Scenario, node_pid, run_scenarios
from leela_docking.core.errors import DockingResult
from leela_docking.core.geometry import wrap_angle

STOP_DEADLINE = 0.5      # sim s, last command -> zero on /cmd_vel
TELEOP_RATE = 10.0       # Hz (sim), the teleop-like client


def twist6(msg):
    return (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y, msg.angular.z)


class Teleop:
    """A teleop-like client: publishes on /cmd_vel_nav at TELEOP_RATE (sim) from its own thread;
    ``sent`` holds (sim time, command) of every message."""

    def __init__(self):
        self.pub = rospy.Publisher(NAV_INPUT, Twist, queue_size=10)
        self.sent = []
        self.stop_event = threading.Event()
        self.thread = None

    def connected(self, world) -> bool:
        return world.wait(lambda: self.pub.get_num_connections() > 0, 10.0)

    def start(self, linear, angular, duration):
        """Publish for ``duration`` sim s; linear.x rises by 1e-4 per message so each one can be
        told apart on /cmd_vel."""
        self.sent = []
        self.stop_event.clear()
        t_end = rospy.get_time() + duration

        def run():
            rate = rospy.Rate(TELEOP_RATE)
            i = 0
            while not self.stop_event.is_set() and not rospy.is_shutdown() and rospy.get_time() < t_end:
                msg = Twist()
                msg.linear.x = linear + 1e-4 * i
                msg.angular.z = angular
                self.pub.publish(msg)
                self.sent.append((rospy.get_time(), twist6(msg)))
                i += 1
                try:
                    rate.sleep()
                except rospy.ROSInterruptException:
                    break
        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def stop(self):
        self.stop_event.set()
        if self.thread is not None:
            self.thread.join(10.0)

    def wait_done(self, world, timeout):
        world.wait(lambda: not self.thread.is_alive(), timeout)
        self.stop()

    def max_gap(self):
        times = [t for t, _ in self.sent]
        return max((b - a for a, b in zip(times, times[1:])), default=math.inf)


class WatchdogScenario(Scenario):
    """Helpers shared by both test files; latencies are collected per test and printed at the end."""

    latencies = {}
    teleop: Teleop = None
    cmd_full: Recorder = None    # /cmd_vel with all six components

    def setUp(self):
        super().setUp()
        self.stopped_pids = []

    def tearDown(self):
        for pid in self.stopped_pids:   # a hung node resumes before the goal is cancelled
            try:
                os.kill(pid, signal.SIGCONT)
            except OSError:
                pass
        if self.teleop is not None:
            self.teleop.stop()
        super().tearDown()

    @classmethod
    def tearDownClass(cls):
        for name, (from_fault, from_last) in sorted(cls.latencies.items()):
            line = (f"WATCHDOG LATENCY {name}: zero on /cmd_vel {from_fault:.3f} sim s after the fault, "
                    f"{from_last:.3f} sim s after the last non-zero command")
            print(line, flush=True)
            rospy.loginfo(line)

    # -- measuring ------------------------------------------------------------------------
    def speed(self, t0, t1):
        """Mean ground-truth speed (m/s) and turn rate (rad/s) over [t0, t1] (sim s)."""
        poses = self.world.truth.since(t0, t1)
        if len(poses) < 2 or poses[-1][0] - poses[0][0] <= 0:
            return 0.0, 0.0
        (ta, a), (tb, b) = poses[0], poses[-1]
        return math.hypot(b.x - a.x, b.y - a.y) / (tb - ta), abs(wrap_angle(b.yaw - a.yaw)) / (tb - ta)

    def wait_moving(self, min_speed=0.02, min_turn=math.inf):
        w = self.world

        def moving():
            now = rospy.get_time()
            v, omega = self.speed(now - 0.3, now)
            return v > min_speed or omega > min_turn
        self.assertTrue(w.wait(moving, 10.0), "the robot is not moving before the fault")

    def first_zero_after(self, t0):
        for t, c in self.world.cmd_vel.since(t0):
            if c == (0.0, 0.0):
                return t
        return None

    def assert_zero_in_time(self, name, t_fault):
        """/cmd_vel: a zero within STOP_DEADLINE of the fault and of the last non-zero command
        before it; returns the zero's time."""
        w = self.world
        self.assertTrue(w.wait(lambda: self.first_zero_after(t_fault) is not None, 5.0),
                        "no zero on /cmd_vel after the fault")
        t_zero = self.first_zero_after(t_fault)
        before = [t for t, c in w.cmd_vel.since(t_fault - 5.0, t_zero) if c != (0.0, 0.0)]
        self.assertTrue(before, "no non-zero command on /cmd_vel before the fault")
        from_fault, from_last = t_zero - t_fault, t_zero - max(before)
        type(self).latencies[name] = (from_fault, from_last)
        self.assertLessEqual(from_last, STOP_DEADLINE,
                             f"zero {from_last:.3f} sim s after the last command (> {STOP_DEADLINE} s)")
        self.assertLessEqual(from_fault, STOP_DEADLINE,
                             f"zero {from_fault:.3f} sim s after the fault (> {STOP_DEADLINE} s)")
        return t_zero

    def assert_stays_stopped(self, t_zero, duration=1.5):
        """Only zeros on /cmd_vel for ``duration`` sim s after ``t_zero``, repeated at the
        watchdog's check rate; the ground truth coasts a little (motor lag) and stands still."""
        w = self.world
        rate = float(rospy.get_param("/cmd_vel_watchdog/check_rate"))
        w.sleep(t_zero + duration - rospy.get_time())
        commands = w.cmd_vel.since(t_zero, t_zero + duration)
        self.assertEqual([c for _, c in commands if c != (0.0, 0.0)], [],
                         "a non-zero command on /cmd_vel after the zero")
        self.assertGreaterEqual(len(commands), 0.5 * rate * duration,
                                f"the zero is not repeated at {rate:g} Hz: {len(commands)} in {duration} s")
        poses = w.truth.since(t_zero)
        self.assertGreater(len(poses), 10, "no ground truth after the zero")
        start = poses[0][1]
        coast = max(math.hypot(p.x - start.x, p.y - start.y) for _, p in poses)
        limit = self.coast_limit(t_zero)
        self.assertLess(coast, limit, f"the robot coasted {coast:.3f} m after the zero (> {limit:.3f} m)")
        still = [p for t, p in poses if t >= t_zero + 0.75]   # 5 motor time constants (0.15 s)
        self.assertGreater(len(still), 5)
        moved = max(math.hypot(p.x - still[0].x, p.y - still[0].y) for p in still)
        turned = max(abs(wrap_angle(p.yaw - still[0].yaw)) for p in still)
        self.assertLess(moved, self.pose_tolerance_still, f"still moving: {moved:.4f} m")
        self.assertLess(turned, self.yaw_tolerance_still, f"still turning: {turned:.4f} rad")

    def coast_limit(self, t_zero):
        """m a robot may still roll after the zero at ``t_zero``: the fastest command of the 2 s
        before it, decaying through the motors' first-order lag (distance v * time_constant),
        delivered up to a physics step and a watchdog check late, with the slip noise's margin."""
        tau = float(rospy.get_param("/leela_simulator/motor/time_constant"))
        step = float(rospy.get_param("/leela_simulator/sim_step"))
        check = 1.0 / float(rospy.get_param("/cmd_vel_watchdog/check_rate"))
        fastest = max(abs(c[0]) for _, c in self.world.cmd_vel.since(t_zero - 2.0, t_zero))
        return 1.2 * fastest * (tau + step + check) + 0.005

    def assert_mux_handed_back_and_teleop_drives(self, t_fault):
        """Within release_after (+ a check) of the fault the watchdog hands the mux back to
        cmd_vel_nav, and teleop there moves the robot: the dead input masks nothing."""
        w = self.world
        release_after = rospy.get_param("/cmd_vel_watchdog/release_after")
        self.assertTrue(w.wait(lambda: w.selected.latest == w.nav_input, release_after + 3.0),
                        f"the mux still selects {w.selected.latest!r}")
        handed = next(t for t, v in w.selected.since(t_fault) if v == w.nav_input)
        self.assertGreaterEqual(handed - t_fault, release_after - 0.1, "handed back too early")
        start = w.pose()
        self.teleop.start(0.0, 0.3, duration=1.5)
        self.teleop.wait_done(w, 5.0)
        self.assertGreater(abs(wrap_angle(w.pose().yaw - start.yaw)), 0.2, "teleop does not reach the robot")

    def signal_mid_approach(self, node, sig):
        """Dock from the approach point; once the robot drives, send ``sig`` to ``node``."""
        self.start_approach()
        self.wait_moving()
        pid = node_pid(node)
        self.assertIsNotNone(pid, f"no pid for {node}")
        if sig == signal.SIGSTOP:
            self.stopped_pids.append(pid)
        os.kill(pid, sig)
        return pid, rospy.get_time()


class CommandWatchdogFaults(WatchdogScenario):

    def test_b_core_hung_mid_approach(self):
        """SIGSTOP of leela_docking_core mid-approach: /cmd_vel zero within 0.5 sim s, repeated
        while it hangs; the robot stops. After release_after the watchdog hands the mux back
        and teleop drives. After SIGCONT the core ends its goal on what it finds first - the
        mux gone (MUX_UNAVAILABLE) or its odometry seconds old (ODOMETRY_LOST) - never a
        success, and the robot stays stopped."""
        w = self.world
        pid, t_fault = self.signal_mid_approach("/leela_docking_core", signal.SIGSTOP)
        t_zero = self.assert_zero_in_time("core SIGSTOP", t_fault)
        self.assert_stays_stopped(t_zero)
        self.assert_mux_handed_back_and_teleop_drives(t_fault)
        os.kill(pid, signal.SIGCONT)
        self.stopped_pids.remove(pid)
        status, result = w.wait_result(10.0)
        self.assertEqual(status, GoalStatus.ABORTED)
        self.assertIn(result, (DockingResult.MUX_UNAVAILABLE, DockingResult.ODOMETRY_LOST),
                      w.client.get_result().message if w.client.get_result() else "")
        self.assert_still(settle=1.5)  # the teleop's turn dies away first (watchdog zero + motor lag)

    def test_c_mux_killed_mid_approach(self):
        """kill -9 of mux_cmdvel mid-approach: /cmd_vel zero within 0.5 sim s; the robot stops;
        the mux respawns on cmd_vel_nav and nothing non-zero reaches /cmd_vel."""
        w = self.world
        old, t_fault = self.signal_mid_approach("/mux_cmdvel", signal.SIGKILL)
        t_zero = self.assert_zero_in_time("mux kill -9", t_fault)
        self.assert_stays_stopped(t_zero)
        self.assertTrue(w.wait(lambda: node_pid("/mux_cmdvel") not in (None, old), 30.0),
                        "mux_cmdvel did not respawn")
        self.assertTrue(w.wait(lambda: w.selected.latest == w.nav_input, 10.0),
                        "the respawned mux does not select cmd_vel_nav")
        # The core notices that its input is no longer selected: no false success later.
        self.assert_result(10.0, GoalStatus.ABORTED, DockingResult.MUX_UNAVAILABLE)
        self.assert_still()

    def test_c2_mux_hung_briefly_mid_approach(self):
        """SIGSTOP of mux_cmdvel mid-approach for ~1.4 sim s (shorter than the watchdog's
        release_after): /cmd_vel zero within 0.5 sim s and only zeros while it hangs; after
        SIGCONT the core, which still holds the mux, drives on and docks for real. (A longer hang
        makes the watchdog hand the mux back, and the core ends MUX_UNAVAILABLE.)"""
        w = self.world
        pid, t_fault = self.signal_mid_approach("/mux_cmdvel", signal.SIGSTOP)
        t_zero = self.assert_zero_in_time("mux SIGSTOP", t_fault)
        self.assert_stays_stopped(t_zero, duration=1.0)
        os.kill(pid, signal.SIGCONT)
        hung = rospy.get_time() - t_fault
        self.stopped_pids.remove(pid)
        release_after = rospy.get_param("/cmd_vel_watchdog/release_after")
        status, result = w.wait_result(150.0)
        if hung < release_after - 0.2:
            self.assertEqual((status, result), (GoalStatus.SUCCEEDED, DockingResult.SUCCESS),
                             f"hung {hung:.2f} s: {w.client.get_result()}")
            self.assert_docked()
        else:   # the test itself was slow to resume the mux: the watchdog may have handed it back
            self.assertIn(result, (DockingResult.SUCCESS, DockingResult.MUX_UNAVAILABLE), f"hung {hung:.2f} s")
            if result == DockingResult.SUCCESS:
                self.assert_docked()

    def test_d_client_stops_publishing(self):
        """A client on cmd_vel_nav driving at 10 Hz goes quiet: /cmd_vel zero within 0.5 sim s
        of its last command; the robot stops."""
        w = self.world
        self.start_at(w.station_pose(1.6))
        self.assertTrue(self.teleop.connected(w), "nobody subscribes cmd_vel_nav")
        self.teleop.start(0.1, 0.0, duration=1.5)
        self.wait_moving()
        self.teleop.wait_done(w, 5.0)
        t_last = self.teleop.sent[-1][0]
        t_zero = self.assert_zero_in_time("client quiet", t_last)
        self.assert_stays_stopped(t_zero)

    def test_e_live_teleop_is_forwarded_without_zeros(self):
        """Teleop-like commands on cmd_vel_nav at 10 Hz for 3 sim s: every one reaches /cmd_vel
        unchanged and in order, with no zero between them, and the robot drives; zero after."""
        w = self.world
        for attempt in range(3):
            self.start_at(w.station_pose(1.6))
            self.assertTrue(self.teleop.connected(w), "nobody subscribes cmd_vel_nav")
            start = w.pose()
            self.teleop.start(0.08, 0.0, duration=3.0)
            self.teleop.wait_done(w, 10.0)
            sent = list(self.teleop.sent)
            # The precondition is a live sender: if this test's own thread was starved for most of
            # the watchdog's timeout, a zero would be right; measure again.
            if self.teleop.max_gap() < 0.2:
                break
            rospy.logwarn(f"teleop stalled {self.teleop.max_gap():.3f} sim s (attempt {attempt + 1}): again")
        else:
            self.fail(f"the test's teleop could not publish at {TELEOP_RATE:g} Hz (gaps up to "
                      f"{self.teleop.max_gap():.3f} sim s)")
        t_first, t_last = sent[0][0], sent[-1][0]
        self.assertTrue(w.wait(lambda: self.first_zero_after(t_last) is not None, 5.0), "no zero after the teleop")
        t_zero = self.first_zero_after(t_last)
        received = self.cmd_full.since(t_first, t_zero)
        forwarded = [(t, c) for t, c in received if any(c)]
        self.assertEqual([c for _, c in forwarded], [c for _, c in sent],
                         "not every teleop command reached /cmd_vel unchanged and in order")
        # In the order of arrival: the sim clock is coarse, a zero sent before the first teleop
        # command can arrive with the same time stamp.
        moving = [i for i, (_, c) in enumerate(received) if any(c)]
        between = [t for t, c in received[moving[0]:moving[-1]] if not any(c)]
        self.assertEqual(between, [], "a zero reached /cmd_vel between live teleop commands")
        self.assertLessEqual(t_zero - t_last, STOP_DEADLINE, "no zero within 0.5 s after the teleop stopped")
        end = w.pose()
        self.assertGreater(math.hypot(end.x - start.x, end.y - start.y), 0.15, "the robot did not drive")

    def test_f_watchdog_killed_respawns_and_stops(self):
        """kill -9 of cmd_vel_watchdog itself while the robot turns: cmd_vel_standby commands
        zero within 0.5 s (the motor board would repeat the last command until the respawn); the
        respawned watchdog takes over, the robot stays stopped, and teleop works through it
        again. (The wall-clock bound is command_watchdog_standby.test's.)"""
        w = self.world
        self.start_at(w.station_pose(1.6))
        self.assertTrue(self.teleop.connected(w))
        self.teleop.start(0.0, 0.3, duration=30.0)
        self.wait_moving(min_speed=math.inf, min_turn=0.1)
        old = node_pid("/cmd_vel_watchdog")
        self.assertIsNotNone(old)
        os.kill(old, signal.SIGKILL)
        t_fault = rospy.get_time()
        t_zero = self.assert_zero_in_time("watchdog kill -9 (standby)", t_fault)
        self.teleop.stop()
        self.assertTrue(w.wait(lambda: node_pid("/cmd_vel_watchdog") not in (None, old), 30.0),
                        "cmd_vel_watchdog did not respawn")
        self.assert_stays_stopped(t_zero)
        start = w.pose()
        self.teleop.start(0.0, 0.3, duration=1.5)
        self.teleop.wait_done(w, 5.0)
        self.assertGreater(abs(wrap_angle(w.pose().yaw - start.yaw)), 0.2, "teleop does not reach the robot")


class CoreKilled(WatchdogScenario):

    def test_a_core_killed_mid_approach(self):
        """kill -9 of leela_docking_core mid-approach (it does not respawn): /cmd_vel zero within
        0.5 sim s, repeated; the robot stops; after release_after the watchdog hands the mux
        back to cmd_vel_nav and teleop drives; the client sees the server go silent."""
        _, t_fault = self.signal_mid_approach("/leela_docking_core", signal.SIGKILL)
        t_zero = self.assert_zero_in_time("core kill -9", t_fault)
        self.assert_stays_stopped(t_zero, duration=2.0)
        self.assertTrue(self.world.wait(lambda: node_pid("/leela_docking_core") is None, 10.0),
                        "leela_docking_core still answers")
        self.assert_mux_handed_back_and_teleop_drives(t_fault)


# ~case -> (test case, test-name of its .test file)
CASES = {"faults": (CommandWatchdogFaults, "command_watchdog"),
         "core_killed": (CoreKilled, "command_watchdog_core_killed")}

if __name__ == "__main__":
    rospy.init_node("test_command_watchdog")
    case, test_name = CASES[rospy.get_param("~case", "faults")]
    WatchdogScenario.teleop = Teleop()
    WatchdogScenario.cmd_full = Recorder("/cmd_vel", Twist, twist6)
    run_scenarios("test_command_watchdog", test_name, case, sys.argv)
