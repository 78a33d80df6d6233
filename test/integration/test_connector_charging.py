#!/usr/bin/env python3
"""rostest node (connector_charging.test): the charge current through dock_connector.

The emulator runs the battery and charger model (leela_docking.sim.battery) in wall time; each
test starts it at 50 % (constant current: 2.0 A out of the charger, 0.5 A to the robot, +1.5 A
into the battery) without contact. dock_connector polls at 20 Hz (docking_state MATING) with
config/dock_connector.yaml (charging_current_threshold 0.1 A). Every wait is for a condition.
"""
import sys
import threading
import unittest

import rospy
import rostest
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Float32, Int32

from wall_wait import wait_until
from leela_docking.sim.emulator_control import emulator_request, wait_for_emulator

WAIT = 15.0                        # s, upper bound for anything to happen
AMP_LSB = 5.0 / 1024 / 0.185       # A per count with the default scaling
LOAD = 0.5                         # A, the robot's load (BatteryParams.load_current)
CC = 2.0 - LOAD                    # A into the battery in constant current
THRESHOLD = 0.1                    # A, dock_connector's charging_current_threshold
S = BatteryState


class ConnectorCharging(unittest.TestCase):
    lock = threading.Lock()
    battery = []
    currents = []

    @classmethod
    def setUpClass(cls):
        cls.control_path = rospy.get_param("~control")
        rospy.Subscriber("battery_state", BatteryState, cls.on_battery, queue_size=100)
        rospy.Subscriber("battery_current", Float32, cls.on_current, queue_size=100)
        cls.state_pub = rospy.Publisher("docking_state", Int32, queue_size=1, latch=True)
        cls.state_pub.publish(Int32(3))    # MATING: fast polling
        wait_for_emulator(cls.control_path, WAIT)

    @classmethod
    def on_battery(cls, msg):
        with cls.lock:
            cls.battery.append(msg)
            del cls.battery[:-1000]

    @classmethod
    def on_current(cls, msg):
        with cls.lock:
            cls.currents.append(msg.data)
            del cls.currents[:-1000]

    @classmethod
    def control(cls, msg):
        return emulator_request(cls.control_path, msg)

    def wait_for(self, predicate, what):
        wait_until(predicate, what, WAIT)

    def mark(self):
        with self.lock:
            return len(self.battery)

    def messages_since(self, mark):
        with self.lock:
            return list(self.battery[mark:])

    def wait_battery(self, what, predicate, count=1):
        """The first ``count`` battery_state messages after the first one (published from now
        on) that satisfies ``predicate``."""
        start = self.mark()
        found = []

        def seen():
            msgs = self.messages_since(start)
            for i, m in enumerate(msgs):
                if predicate(m):
                    found[:] = msgs[i:i + count]
                    return len(found) == count
            return False
        self.wait_for(seen, what)
        return found

    def setUp(self):
        self.control({"cmd": "set", "contact": False, "relay": 0, "errors": 0})
        self.control({"cmd": "model", "soc": 0.5, "charger": True, "relay_gates_charging": False})
        self.state_pub.publish(Int32(3))
        self.wait_battery("a fresh DISCHARGING reading", lambda m: m.present
                          and m.power_supply_status == S.POWER_SUPPLY_STATUS_DISCHARGING)

    # -- the tests -------------------------------------------------------------------------
    def test_contact_makes_the_reported_current_rise_to_the_charge_current(self):
        before = self.wait_battery("discharging", lambda m: m.present)[0]
        self.assertAlmostEqual(before.current, -LOAD, delta=AMP_LSB)
        with self.lock:
            self.currents.clear()
        self.control({"cmd": "set", "contact": True})
        msgs = self.wait_battery("CHARGING after contact", lambda m: m.power_supply_status
                                 == S.POWER_SUPPLY_STATUS_CHARGING, count=5)
        for m in msgs:
            self.assertEqual(m.power_supply_status, S.POWER_SUPPLY_STATUS_CHARGING)
            self.assertAlmostEqual(m.current, CC, delta=AMP_LSB)
            self.assertGreater(m.current, THRESHOLD)
            self.assertGreater(m.voltage, before.voltage + 0.3)   # the charger's voltage
            self.assertLess(m.voltage, 14.4 + 0.03)
        with self.lock:
            self.assertTrue(any(abs(a - CC) <= AMP_LSB for a in self.currents),
                            "battery_current never showed the charge current")
        # The model charges in wall time: the emulator's state of charge rises.
        soc = self.control({"cmd": "stats"})["model"]["soc"]
        self.wait_for(lambda: self.control({"cmd": "stats"})["model"]["soc"] > soc, "soc rising")
        self.control({"cmd": "set", "contact": False})
        m = self.wait_battery("DISCHARGING after contact ends", lambda m: m.power_supply_status
                              == S.POWER_SUPPLY_STATUS_DISCHARGING)[0]
        self.assertAlmostEqual(m.current, -LOAD, delta=AMP_LSB)

    def test_an_explicit_current_holds_until_released(self):
        self.control({"cmd": "set", "contact": True, "current": 0.0})
        msgs = self.wait_battery("NOT_CHARGING with the current held at 0", lambda m:
                                 m.power_supply_status == S.POWER_SUPPLY_STATUS_NOT_CHARGING,
                                 count=20)
        for m in msgs:   # one second of fast polling: the hold does not drift to the model
            self.assertEqual(m.power_supply_status, S.POWER_SUPPLY_STATUS_NOT_CHARGING)
            self.assertAlmostEqual(m.current, 0.0, delta=AMP_LSB)
        self.control({"cmd": "set", "current": None})
        m = self.wait_battery("CHARGING once released", lambda m: m.power_supply_status
                              == S.POWER_SUPPLY_STATUS_CHARGING)[0]
        self.assertAlmostEqual(m.current, CC, delta=AMP_LSB)

    def test_contact_without_charge(self):
        self.control({"cmd": "model", "charger": False})
        self.control({"cmd": "set", "contact": True})
        m = self.wait_battery("NOT_CHARGING with the charger off", lambda m: m.power_supply_status
                              == S.POWER_SUPPLY_STATUS_NOT_CHARGING)[0]
        self.assertAlmostEqual(m.current, -LOAD, delta=AMP_LSB)
        self.control({"cmd": "model", "charger": True})
        self.wait_battery("CHARGING with the charger on", lambda m: m.power_supply_status
                          == S.POWER_SUPPLY_STATUS_CHARGING)

    def test_the_relay_gates_the_charge_when_asked(self):
        self.control({"cmd": "model", "relay_gates_charging": True})
        self.control({"cmd": "set", "contact": True, "relay": 0})
        self.wait_battery("NOT_CHARGING with the relay open", lambda m: m.power_supply_status
                          == S.POWER_SUPPLY_STATUS_NOT_CHARGING)
        self.control({"cmd": "set", "relay": 1})
        m = self.wait_battery("CHARGING with the relay closed", lambda m: m.power_supply_status
                              == S.POWER_SUPPLY_STATUS_CHARGING)[0]
        self.assertAlmostEqual(m.current, CC, delta=AMP_LSB)


if __name__ == "__main__":
    rospy.init_node("test_connector_charging")
    rostest.rosrun("leela_docking", "connector_charging", ConnectorCharging, sys.argv)
