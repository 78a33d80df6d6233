#!/usr/bin/env python3
"""rostest node (simulated_battery.test): the simulator's /battery_state on sim time.

leela_simulator with config/simulation.yaml (battery_rate 5 Hz, the 12 V 7.2 Ah battery, here
starting at 50 %: the charger is in constant current, 2.0 A out, 0.5 A load, so +1.5 A into the
battery), no lidar. The robot starts at the approach point; the tests teleport it onto the
station's plates and away, and switch the charger with /simulator/charger_enabled. Every wait
is for a condition (sim or wall time bounds only to fail instead of hanging).
"""
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Pose2D as Pose2DMsg
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool

from wall_wait import wait_until
from leela_docking.core.geometry import wrap_angle
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.ros.conversions import pose2d_from_pose
from leela_docking.ros.params import default_stations_file
from leela_docking.core.station import StationDatabase

CONNECTOR_X = load_robot_geometry().connector_x   # m, the robot's plates ahead of base_link (URDF)
WAIT = 60.0            # s (wall), upper bound for anything to happen
LOAD = 0.5             # A, battery/load_current
CC = 2.0 - LOAD        # A into the battery in constant current
S = BatteryState


class SimulatedBattery(unittest.TestCase):
    lock = threading.Lock()
    messages = []        # BatteryState
    endstop = None
    truth = None

    @classmethod
    def setUpClass(cls):
        cls.station = StationDatabase.from_yaml_file(default_stations_file()).get("room301")
        cls.pose_pub = rospy.Publisher("/simulator/set_pose", Pose2DMsg, queue_size=5)
        cls.charger_pub = rospy.Publisher("/simulator/charger_enabled", Bool, queue_size=5, latch=True)
        rospy.Subscriber("/battery_state", BatteryState, cls.on_battery, queue_size=50)
        rospy.Subscriber("/dock_endstop", Bool, cls.on_endstop, queue_size=5)
        rospy.Subscriber("/base_pose_ground_truth", Odometry, cls.on_truth, queue_size=5)
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline and (cls.truth is None or not cls.messages):
            time.sleep(0.05)
        assert cls.truth is not None and cls.messages, "no ground truth or no battery_state"

    @classmethod
    def on_battery(cls, msg):
        with cls.lock:
            cls.messages.append(msg)
            del cls.messages[:-500]

    @classmethod
    def on_endstop(cls, msg):
        cls.endstop = msg.data

    @classmethod
    def on_truth(cls, msg):
        cls.truth = pose2d_from_pose(msg.pose.pose)

    # -- helpers --------------------------------------------------------------------------
    def wait_for(self, predicate, what):
        wait_until(predicate, what, WAIT)

    def since(self, stamp):
        with self.lock:
            return [m for m in self.messages if m.header.stamp.to_sec() > stamp]

    def next_messages(self, n, what):
        """The next ``n`` battery_state messages, all published after now (sim time)."""
        t0 = rospy.get_time()
        self.wait_for(lambda: len(self.since(t0)) >= n, f"{n} battery_state messages ({what})")
        return self.since(t0)[:n]

    def wait_status(self, status, t0, what):
        """The first battery_state stamped after ``t0`` (sim s) with ``status``."""
        found = []

        def seen():
            found[:] = [m for m in self.since(t0) if m.power_supply_status == status]
            return bool(found)
        self.wait_for(seen, what)
        return found[0]

    def teleport(self, pose, endstop):
        self.pose_pub.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))

        def there():
            p = self.truth
            if math.hypot(p.x - pose.x, p.y - pose.y) > 1e-3 or abs(wrap_angle(p.yaw - pose.yaw)) > 1e-3:
                self.pose_pub.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))
                return False
            return self.endstop is endstop
        self.wait_for(there, f"the robot at {pose} with the endstop {endstop}")

    def mating_pose(self):
        return self.station.pose.compose(self.station.mating_pose(CONNECTOR_X))

    def set_charger(self, enabled):
        self.charger_pub.publish(Bool(enabled))

    def setUp(self):
        self.set_charger(True)

    def tearDown(self):
        self.teleport(self.station.approach_pose(), False)

    # -- the tests -------------------------------------------------------------------------
    def test_away_from_the_station_the_battery_discharges(self):
        msgs = self.next_messages(5, "at the approach point")
        for m in msgs:
            self.assertTrue(m.present)
            self.assertEqual(m.power_supply_status, S.POWER_SUPPLY_STATUS_DISCHARGING)
            self.assertAlmostEqual(m.current, -LOAD, places=5)
            self.assertTrue(11.8 < m.voltage < 12.8, m.voltage)
            self.assertTrue(0.0 < m.percentage < 1.0)
            self.assertAlmostEqual(m.charge, m.percentage * 7.2, places=4)
            self.assertAlmostEqual(m.capacity, 7.2, places=5)
            self.assertAlmostEqual(m.design_capacity, 7.2, places=5)
            self.assertEqual(m.header.frame_id, "base_link")
            self.assertEqual(m.power_supply_health, S.POWER_SUPPLY_HEALTH_GOOD)
        # Discharging: the state of charge falls.
        self.assertLess(msgs[-1].percentage, msgs[0].percentage)
        # 5 Hz of sim time: consecutive stamps 0.2 s apart (one 20 ms physics step of slack).
        gaps = [b.header.stamp.to_sec() - a.header.stamp.to_sec() for a, b in zip(msgs, msgs[1:])]
        for gap in gaps:
            self.assertAlmostEqual(gap, 0.2, delta=0.021)

    def test_docked_the_battery_charges(self):
        before = self.next_messages(1, "before docking")[0]
        self.teleport(self.mating_pose(), True)
        msgs = self.next_messages(5, "docked")
        for m in msgs:
            self.assertEqual(m.power_supply_status, S.POWER_SUPPLY_STATUS_CHARGING)
            self.assertTrue(m.present)
            self.assertAlmostEqual(m.current, CC, places=4)   # constant current at ~50 %
            self.assertGreater(m.voltage, before.voltage)
            self.assertLess(m.voltage, 14.4 + 1e-4)
        percentages = [m.percentage for m in msgs]
        self.assertEqual(percentages, sorted(percentages))
        self.assertGreater(percentages[-1], percentages[0])
        self.assertGreater(percentages[0], before.percentage)

    def test_contact_without_charge_when_the_charger_is_disabled(self):
        self.teleport(self.mating_pose(), True)
        self.wait_status(S.POWER_SUPPLY_STATUS_CHARGING, rospy.get_time(), "docked, CHARGING")
        t0 = rospy.get_time()
        self.set_charger(False)
        self.wait_status(S.POWER_SUPPLY_STATUS_NOT_CHARGING, t0, "NOT_CHARGING")
        for m in self.next_messages(3, "charger disabled"):
            self.assertEqual(m.power_supply_status, S.POWER_SUPPLY_STATUS_NOT_CHARGING)
            self.assertAlmostEqual(m.current, -LOAD, places=5)
        t0 = rospy.get_time()
        self.set_charger(True)
        m = self.wait_status(S.POWER_SUPPLY_STATUS_CHARGING, t0, "CHARGING again")
        self.assertAlmostEqual(m.current, CC, places=4)

    def test_leaving_the_station_ends_the_charge(self):
        self.teleport(self.mating_pose(), True)
        self.wait_status(S.POWER_SUPPLY_STATUS_CHARGING, rospy.get_time(), "docked, CHARGING")
        t0 = rospy.get_time()
        self.teleport(self.station.approach_pose(), False)
        m = self.wait_status(S.POWER_SUPPLY_STATUS_DISCHARGING, t0, "DISCHARGING")
        self.assertAlmostEqual(m.current, -LOAD, places=5)


def main():
    rospy.init_node("test_simulated_battery")
    rostest.rosrun("leela_docking", "simulated_battery", SimulatedBattery, sys.argv)


if __name__ == "__main__":
    main()
