#!/usr/bin/env python3
"""rostest node: dock_connector talking to dock_connector_emulator over a real pty.

The emulator is driven through its JSON-lines control socket (~control). The node runs with
slow_rate 2 Hz, fast_rate 20 Hz, silence_timeout 1 s and reconnect_interval 0.5 s.
"""
import math
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
import unittest

import roslib.packages
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool, Float32, Int32

from wall_wait import wait_until
from leela_docking.sim.emulator_control import emulator_request, wait_for_emulator

WAIT = 15.0        # s, upper bound for anything to happen (never a timing assertion)
VOLT_LSB = 5.0 / 1024 * 4.0       # V per count with the default scaling
AMP_LSB = 5.0 / 1024 / 0.185      # A per count


class Latest:
    """The last message of a topic, and every message since ``clear`` (with its arrival time
    here: time.monotonic(), the clock of the emulator's request_times)."""

    def __init__(self, topic, cls):
        self.lock = threading.Lock()
        self.msg = None
        self.history = []
        self.arrivals = []
        rospy.Subscriber(topic, cls, self._cb, queue_size=100)

    def _cb(self, msg):
        arrival = time.monotonic()
        with self.lock:
            self.msg = msg
            self.history.append(msg)
            self.arrivals.append((arrival, msg))

    def clear(self):
        with self.lock:
            self.msg = None
            self.history = []
            self.arrivals = []

    def since_clear(self):
        with self.lock:
            return list(self.history)

    def arrived_since_clear(self):
        """(monotonic arrival time, message) of each message since ``clear``."""
        with self.lock:
            return list(self.arrivals)


class DockConnectorTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.control_path = rospy.get_param("~control")
        cls.slow_rate = rospy.get_param("/dock_connector/slow_rate")     # Hz
        cls.fast_rate = rospy.get_param("/dock_connector/fast_rate")
        cls.silence_timeout = rospy.get_param("/dock_connector/silence_timeout")   # s
        cls.endstop = Latest("dock_endstop", Bool)
        cls.voltage = Latest("battery_voltage", Float32)
        cls.current = Latest("battery_current", Float32)
        cls.battery = Latest("battery_state", BatteryState)
        cls.diag = Latest("diagnostics", DiagnosticArray)
        cls.state_pub = rospy.Publisher("docking_state", Int32, queue_size=1, latch=True)
        wait_for_emulator(cls.control_path, WAIT)

    @classmethod
    def control(cls, msg):
        return emulator_request(cls.control_path, msg)

    def setUp(self):
        # A healthy device, polled fast (MATING) so that each test gets answers quickly.
        self.control({"cmd": "silence", "on": False})
        for fault in ("bad_checksum", "bad_length", "truncate"):
            self.control({"cmd": fault, "count": 0})
        self.control({"cmd": "set", "contact": False, "voltage": 12.6, "current": 0.0,
                      "relay": 0, "errors": 0})
        self.set_docking_state(3)
        self.wait_for(lambda: self.endstop.msg is not None and not self.endstop.msg.data
                      and self.battery.msg is not None and self.battery.msg.present,
                      "a fresh no-contact reading at the start of the test")

    def set_docking_state(self, state):
        self.state_pub.publish(Int32(state))

    def wait_for(self, predicate, what, timeout=WAIT):
        wait_until(predicate, what, timeout)

    def wait_endstop(self, value):
        self.endstop.clear()
        self.wait_for(lambda: self.endstop.msg is not None and self.endstop.msg.data == value,
                      f"dock_endstop {value}")

    def diagnostics(self):
        """The node's diagnostic status (level, message, values) from the next /diagnostics."""
        self.diag.clear()
        found = []

        def ready():
            for array in self.diag.since_clear():
                for status in array.status:
                    if status.name == "dock_connector: Docking connector":
                        found.append(status)
                        return True
            return False

        self.wait_for(ready, "a Docking connector diagnostic status")
        status = found[-1]
        return status.level, status.message, {kv.key: kv.value for kv in status.values}

    def polling_period(self, state, switched, count):
        """Set ``docking_state`` to ``state``; once an interval between two requests the emulator
        receives satisfies ``switched`` (the node polls at the rate for the new state), the median
        of the ``count`` intervals after it (s, the emulator's monotonic clock)."""
        self.set_docking_state(state)
        self.control({"cmd": "reset_stats"})
        window = []

        def collected():
            times = self.control({"cmd": "stats"})["request_times"]
            intervals = [b - a for a, b in zip(times, times[1:])]
            k = next((i for i, dt in enumerate(intervals) if switched(dt)), None)
            if k is None or len(intervals) - k - 1 < count:
                return False
            window[:] = intervals[k + 1:k + 1 + count]
            return True

        self.wait_for(collected, f"{count} request intervals after the switch to docking_state {state}",
                      timeout=WAIT + 2 * count / self.slow_rate)
        return statistics.median(window)

    # -- the tests -------------------------------------------------------------------------
    def test_endstop_round_trip(self):
        self.control({"cmd": "set", "contact": True})
        self.wait_endstop(True)
        self.control({"cmd": "set", "contact": False})
        self.wait_endstop(False)
        self.control({"cmd": "set", "contact": True})
        self.wait_endstop(True)

    def test_battery_values_in_volts_and_amperes(self):
        self.control({"cmd": "set", "voltage": 13.8, "current": 1.5, "contact": True})
        self.voltage.clear()
        self.current.clear()
        self.wait_for(lambda: self.voltage.msg is not None and abs(self.voltage.msg.data - 13.8) <= VOLT_LSB
                      and self.current.msg is not None and abs(self.current.msg.data - 1.5) <= AMP_LSB,
                      "battery_voltage 13.8 V and battery_current 1.5 A")
        self.battery.clear()
        self.wait_for(lambda: self.battery.msg is not None
                      and self.battery.msg.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_CHARGING,
                      "battery_state CHARGING")
        msg = self.battery.msg
        self.assertTrue(msg.present)
        self.assertAlmostEqual(msg.voltage, 13.8, delta=VOLT_LSB)
        self.assertAlmostEqual(msg.current, 1.5, delta=AMP_LSB)
        self.assertAlmostEqual(msg.design_capacity, 7.2, places=4)
        self.assertEqual(msg.power_supply_health, BatteryState.POWER_SUPPLY_HEALTH_GOOD)
        # discharging: no contact, current out of the battery
        self.control({"cmd": "set", "voltage": 12.2, "current": -0.8, "contact": False})
        self.battery.clear()
        self.wait_for(lambda: self.battery.msg is not None
                      and self.battery.msg.power_supply_status == BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
                      and abs(self.battery.msg.current + 0.8) <= AMP_LSB
                      and abs(self.battery.msg.voltage - 12.2) <= VOLT_LSB,
                      "battery_state DISCHARGING at 12.2 V, -0.8 A")
        # raw values go through the same scaling
        self.control({"cmd": "set", "voltage_raw": 512, "current_raw": 512})
        self.voltage.clear()
        self.wait_for(lambda: self.voltage.msg is not None and abs(self.voltage.msg.data - 10.0) < 1e-3
                      and self.current.msg is not None and abs(self.current.msg.data) < 1e-3,
                      "raw 512/512 -> 10.0 V, 0.0 A")

    def test_relay_and_error_bits_in_diagnostics(self):
        self.control({"cmd": "set", "relay": 2, "errors": 0b0101, "contact": True})
        self.wait_endstop(True)  # contact is reported; the fault goes to diagnostics

        def faulted():
            level, _, values = self.diagnostics()
            return level == 2 and values.get("error bits (4-7)") == "4,6"

        self.wait_for(faulted, "diagnostics ERROR with error bits 4,6")
        _, message, values = self.diagnostics()
        self.assertIn("error bits", message)
        self.assertEqual(values["relay state (bits 0-1)"], "2")
        self.battery.clear()
        self.wait_for(lambda: self.battery.msg is not None and self.battery.msg.power_supply_health
                      == BatteryState.POWER_SUPPLY_HEALTH_UNSPEC_FAILURE, "battery health failure")

    def test_polling_rate_follows_docking_state(self):
        # The configured periods are 1/slow_rate = 0.5 s and 1/fast_rate = 0.05 s. A mode is told
        # by the median interval between requests (one late request on a loaded machine shortens
        # the next interval, as the node keeps its phase, and lengthens its own: the median
        # moves by neither) against the geometric mean of the two periods, 0.16 s: a factor
        # sqrt(10) from each, so a loaded node polling at a third of its rate still counts as fast.
        # Each window starts after the first interval that shows the switch, so how soon the
        # node reads the new state does not matter; windows of 6 slow or 40 fast intervals.
        split = math.sqrt(1.0 / (self.slow_rate * self.fast_rate))
        slow_first, fast_first = (lambda dt: dt > split), (lambda dt: dt < split)
        idle = self.polling_period(0, slow_first, 6)          # IDLE: slow (setUp left it fast)
        searching = self.polling_period(1, slow_first, 6)     # SEARCHING_STATION: still slow
        mating = self.polling_period(3, fast_first, 40)       # MATING: fast
        docking = self.polling_period(2, fast_first, 40)      # DOCKING_STATION: fast
        rospy.loginfo("median request intervals (s): idle %.3f, searching %.3f, mating %.3f, docking %.3f "
                      "(split %.3f)", idle, searching, mating, docking, split)
        self.assertGreater(idle, split, "IDLE is not polled slowly")
        self.assertGreater(searching, split, "SEARCHING_STATION is not polled slowly")
        self.assertLess(mating, split, "MATING is not polled fast")
        self.assertLess(docking, split, "DOCKING_STATION is not polled fast")

    def test_recovery_after_noise_and_corrupt_frames(self):
        self.control({"cmd": "set", "contact": True})
        self.wait_endstop(True)
        _, _, before = self.diagnostics()
        for _ in range(5):
            self.control({"cmd": "noise", "bytes": 64})
        self.control({"cmd": "noise", "data": [5, 6, 4, 5, 6]})
        self.control({"cmd": "bad_checksum", "count": 5})
        self.wait_for(self._faults_done, "bad checksums sent")
        self.control({"cmd": "bad_length", "count": 5})
        self.wait_for(self._faults_done, "bad lengths sent")
        self.control({"cmd": "truncate", "count": 5})
        self.wait_for(self._faults_done, "truncated frames sent")
        self.control({"cmd": "set", "voltage": 13.1})
        self.voltage.clear()
        self.wait_for(lambda: self.voltage.msg is not None and abs(self.voltage.msg.data - 13.1) <= VOLT_LSB,
                      "battery_voltage 13.1 V after the noise")
        self.wait_endstop(True)

        def counted():
            _, _, after = self.diagnostics()
            return all(int(after[k]) > int(before[k]) for k in ("bad checksums", "bad lengths", "resyncs"))

        self.wait_for(counted, "bad checksums, bad lengths and resyncs counted in diagnostics")

    def _faults_done(self):
        faults = self.control({"cmd": "stats"})["faults"]
        return not (faults["bad_checksum"] or faults["bad_length"] or faults["truncate"])

    def test_rejected_frames_never_report_contact(self):
        self.wait_endstop(False)
        # contact=1, but every frame corrupt: the endstop must stay False throughout
        self.control({"cmd": "bad_checksum", "count": 1000000})
        self.control({"cmd": "set", "contact": True})
        self.endstop.clear()
        start = self.control({"cmd": "stats"})["requests"]
        self.wait_for(lambda: self.control({"cmd": "stats"})["requests"] >= start + 40,
                      "40 corrupt answers")
        self.assertTrue(self.endstop.since_clear(), "no dock_endstop published meanwhile")
        self.assertFalse(any(m.data for m in self.endstop.since_clear()),
                         "contact reported from a frame with a bad checksum")
        for fault in ("bad_length", "truncate"):
            self.control({"cmd": "bad_checksum", "count": 0})
            self.control({"cmd": fault, "count": 1000000})
            self.endstop.clear()
            start = self.control({"cmd": "stats"})["requests"]
            self.wait_for(lambda: self.control({"cmd": "stats"})["requests"] >= start + 40,
                          f"40 answers with {fault}")
            self.assertFalse(any(m.data for m in self.endstop.since_clear()),
                             f"contact reported from frames with {fault}")
            self.control({"cmd": fault, "count": 0})
        self.wait_endstop(True)  # and back once the frames are good

    def test_silence_timeout_reports_no_contact(self):
        self.control({"cmd": "set", "contact": True})
        self.wait_endstop(True)
        self.control({"cmd": "silence", "on": True})
        self.wait_endstop(False)
        self.battery.clear()
        self.wait_for(lambda: self.battery.msg is not None and not self.battery.msg.present,
                      "battery_state present=False while silent")
        level, message, values = self.diagnostics()
        self.assertEqual(level, 1, message)
        self.assertGreater(int(values["timeouts"]), 0)
        self.control({"cmd": "silence", "on": False})
        self.wait_endstop(True)

    def test_a_silent_connector_s_last_contact_is_not_re_sent(self):
        """The emulator answers with contact (polled fast, MATING), then stops
        answering. dock_endstop True never arrives later than one fast poll period after the
        last frame (a Bool has no stamp: a re-send would look fresh to the core, which ages it
        by arrival); nor does battery_state present=True, which goes present=False only after
        silence_timeout, stamped that much after the last frame's (stamped at its arrival)."""
        self.control({"cmd": "reset_stats"})
        self.control({"cmd": "set", "contact": True, "voltage": 13.0})
        self.wait_endstop(True)
        self.battery.clear()
        self.wait_for(lambda: sum(m.data for m in self.endstop.since_clear()) >= 10,
                      "10 dock_endstop True (contact answered at the fast rate)")
        stats = self.control({"cmd": "silence", "on": True})
        try:
            times, answered = stats["request_times"], stats["responses"]
            self.assertEqual(len(times), stats["requests"], "request_times truncated")
            self.assertGreaterEqual(answered, 10)
            last_frame = times[answered - 1]    # the emulator's last answer (monotonic s)
            self.wait_for(lambda: any(not m.present for m in self.battery.since_clear())
                          and not self.endstop.msg.data,
                          "battery_state present=False and dock_endstop False while silent")
            # and one slow period more: a late re-send would have come by now
            self.wait_for(lambda: time.monotonic() > last_frame + self.silence_timeout + 1.0 / self.slow_rate,
                          "one slow period after the silence timeout")
        finally:
            self.control({"cmd": "silence", "on": False})
        period = 1.0 / self.fast_rate
        contact = [(round(t - last_frame, 3), m.data) for t, m in self.endstop.arrived_since_clear()]
        rospy.loginfo("dock_endstop after the last frame (s, value): %s", contact[-5:])
        late = [t for t, closed in contact if closed and t > period]
        self.assertEqual(late, [], f"dock_endstop True arrived more than {period:g} s after the last "
                                   f"frame (s after it; the last ones: {contact[-5:]})")
        self.assertFalse(contact[-1][1], "the last dock_endstop is not False")
        battery = [(t - last_frame, m) for t, m in self.battery.arrived_since_clear()]
        late = [round(t, 3) for t, m in battery if m.present and t > period]
        self.assertEqual(late, [], f"battery_state present=True arrived more than {period:g} s after the "
                                   f"last frame (s after it)")
        present = [m for _, m in battery if m.present]
        absent = [(t, m) for t, m in battery if not m.present]
        self.assertTrue(present and absent)
        self.assertGreaterEqual(absent[0][0], self.silence_timeout,
                                "battery_state present=False before silence_timeout")
        gap = (absent[0][1].header.stamp - present[-1].header.stamp).to_sec()
        self.assertGreaterEqual(gap, self.silence_timeout - 0.01,
                                "the last frame's battery_state is not stamped with the frame's arrival")

    def test_unplug_and_replug(self):
        self.control({"cmd": "set", "contact": True, "voltage": 13.3})
        self.wait_endstop(True)
        _, _, before = self.diagnostics()
        self.control({"cmd": "unplug", "seconds": 2.0})
        self.wait_endstop(False)

        def port_down():
            level, message, values = self.diagnostics()
            return level == 2 and values["connected"] == "False"

        self.wait_for(port_down, "diagnostics ERROR, port not connected")
        self.voltage.clear()
        self.wait_endstop(True)
        self.wait_for(lambda: self.voltage.msg is not None and abs(self.voltage.msg.data - 13.3) <= VOLT_LSB,
                      "battery_voltage 13.3 V after replugging")
        _, _, after = self.diagnostics()
        self.assertGreater(int(after["reconnects"]), int(before["reconnects"]))
        self.assertEqual(after["connected"], "True")

    def test_wrong_parameter_stops_the_node_naming_it(self):
        for i, (arg, name) in enumerate((("_slow_rate:=0.0", "slow_rate"), ("_baud:=12345", "baud"),
                                          ("_silence_timout:=1.0", "silence_timout"),
                                          ("_silence_timeout:=0.1", "silence_timeout"))):
            proc = subprocess.run([connector_executable(), f"__name:=bad_connector_{i}", arg],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=60)
            output = proc.stdout.decode(errors="replace")
            self.assertEqual(proc.returncode, 1, f"{arg}: output:\n{output}")
            self.assertIn(f"parameter '/bad_connector_{i}/{name}'", output, f"{arg}: output:\n{output}")

    def test_missing_port_is_an_error_naming_it_and_the_node_keeps_retrying(self):
        port = f"/tmp/leela_no_such_port_{os.getpid()}"
        endstop = Latest("lost/dock_endstop", Bool)
        proc = subprocess.Popen([connector_executable(), "__name:=lost_connector", f"_port:={port}",
                                 "_reconnect_interval:=0.2", "_warn_throttle:=0.2", "_slow_rate:=5.0",
                                 "dock_endstop:=lost/dock_endstop", "battery_state:=lost/battery_state",
                                 "battery_voltage:=lost/battery_voltage",
                                 "battery_current:=lost/battery_current", "diagnostics:=lost/diagnostics"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            self.wait_for(lambda: len(endstop.since_clear()) >= 5, "5 dock_endstop messages without a port")
            self.assertFalse(any(m.data for m in endstop.since_clear()))
            self.assertIsNone(proc.poll(), "the node stopped instead of retrying")
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                output = proc.communicate(timeout=20)[0].decode(errors="replace")
            except subprocess.TimeoutExpired:
                proc.kill()
                output = proc.communicate()[0].decode(errors="replace")
        self.assertIn(f"cannot open {port}", output)
        self.assertGreaterEqual(output.count(f"cannot open {port}"), 2, output)  # it retried


def connector_executable():
    return roslib.packages.find_node("leela_docking", "dock_connector")[0]


if __name__ == "__main__":
    rospy.init_node("test_dock_connector")
    rostest.rosrun("leela_docking", "dock_connector", DockConnectorTest, sys.argv)
