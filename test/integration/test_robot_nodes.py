#!/usr/bin/env python3
"""rostest node: the robot-side nodes of the shared include working together.

- Connector chain: emulator contact and charging current -> pty -> dock_connector ->
  /dock_endstop and battery_state -> the docking core: a dock goal with the robot already in
  contact succeeds ("already docked and charging") once the current flows; with the station's
  supply off it ends NOT_CHARGING.
- Lidar chain: a scan with something behind the robot -> lidarSafety -> obstacle_detected 2 ->
  an undock goal waits for it (feedback waiting_for_obstacle, zero commands) until cancelled.
- The mux is back on cmd_vel_nav after each goal.
"""
import math
import sys
import threading
import unittest

import actionlib
import rospy
import rostest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool, String, UInt8

from wall_wait import wait_until
from leela_docking.sim.emulator_control import emulator_request, wait_for_emulator
from leela_docking.core.errors import DockingResult
from leela_docking.msg import leela_dockingAction, leela_dockingGoal

WAIT = 30.0


def control(path, msg):
    return emulator_request(path, msg, check=False)


def wait_for(predicate, what, timeout=WAIT):
    wait_until(predicate, what, timeout, period=0.05)


class RobotNodesTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.control_path = rospy.get_param("~control")
        wait_for_emulator(cls.control_path, WAIT)
        cls.latest = {}
        cls.received = {}        # topic -> how many messages so far
        for topic, kind in (("dock_endstop", Bool), ("obstacle_detected", UInt8),
                            ("mux_cmdvel/selected", String), ("cmd_vel_docking", Twist)):
            rospy.Subscriber(topic, kind, cls._on_msg, topic)
        cls.behind = False       # put an obstacle 0.3 m behind the robot in the scans
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=1)
        cls.odom_pub = rospy.Publisher("odom", Odometry, queue_size=1)
        threading.Thread(target=cls._play_sensors, daemon=True).start()
        cls.client = actionlib.SimpleActionClient("leela_docking", leela_dockingAction)
        assert cls.client.wait_for_server(rospy.Duration(WAIT)), "no leela_docking server"

    @classmethod
    def _on_msg(cls, msg, topic):
        cls.received[topic] = cls.received.get(topic, 0) + 1
        cls.latest[topic] = msg

    @classmethod
    def _play_sensors(cls):
        """An RPLidar-like 360-beam scan (frame laser, 10 Hz) in a free room, plus still odometry."""
        rate = rospy.Rate(10.0)
        while not rospy.is_shutdown():
            scan = LaserScan()
            scan.header.stamp = rospy.Time.now()
            scan.header.frame_id = "laser"
            scan.angle_min, scan.angle_max = -math.pi, math.pi - 2 * math.pi / 360
            scan.angle_increment = 2 * math.pi / 360
            scan.range_min, scan.range_max = 0.15, 12.0
            scan.ranges = [2.0] * 360
            if cls.behind:   # beams within +-10 deg of straight back hit something at 0.3 m
                for i in list(range(0, 10)) + list(range(350, 360)):
                    scan.ranges[i] = 0.3
            cls.scan_pub.publish(scan)
            odom = Odometry()
            odom.header.stamp = scan.header.stamp
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            odom.pose.pose.orientation.w = 1.0
            cls.odom_pub.publish(odom)
            rate.sleep()

    def value(self, topic):
        msg = self.latest.get(topic)
        return None if msg is None else msg.data

    def assert_mux_released(self):
        wait_for(lambda: self.value("mux_cmdvel/selected") == "/cmd_vel_nav", "the mux back on /cmd_vel_nav")

    def dock_in_contact(self, charger: bool):
        """Contact set on the emulator (its charger on or off), then a dock goal; its result."""
        self.assertTrue(control(self.control_path, {"cmd": "model", "charger": charger})["ok"])
        self.assertTrue(control(self.control_path, {"cmd": "set", "contact": False})["ok"])
        wait_for(lambda: self.value("dock_endstop") is False, "endstop false from the emulator")
        self.assertTrue(control(self.control_path, {"cmd": "set", "contact": True})["ok"])
        wait_for(lambda: self.value("dock_endstop") is True, "endstop true from the emulator")
        self.client.send_goal(leela_dockingGoal(docking_command=leela_dockingGoal.DOCK))
        self.assertTrue(self.client.wait_for_result(rospy.Duration(WAIT)))
        self.addCleanup(control, self.control_path, {"cmd": "set", "contact": False})
        return self.client.get_result()

    def test_connector_contact_reaches_the_docking_core(self):
        """Contact with the charger on: no station estimate here, so the closure counts after
        contact_debounce; the emulator's charging current then confirms "already docked and
        charging"."""
        result = self.dock_in_contact(charger=True)
        self.assertEqual(result.docking_result, DockingResult.SUCCESS, result.message)
        self.assertIn("already docked and charging", result.message)
        self.assert_mux_released()

    def test_contact_without_charging_current_is_not_charging(self):
        """Contact, but the station's supply delivers nothing: NOT_CHARGING after charge_timeout,
        never SUCCESS."""
        result = self.dock_in_contact(charger=False)
        self.assertEqual(result.docking_result, DockingResult.NOT_CHARGING, result.message)
        self.assert_mux_released()

    def test_lidar_obstacle_holds_the_undock(self):
        """Docked (contact on the emulator), something behind the robot: the undock waits for it
        with a zero command until cancelled (PREEMPTED)."""
        # Open first, then closed: a True left over from the previous test proves nothing.
        self.assertTrue(control(self.control_path, {"cmd": "set", "contact": False})["ok"])
        wait_for(lambda: self.value("dock_endstop") is False, "endstop false from the emulator")
        self.assertTrue(control(self.control_path, {"cmd": "set", "contact": True})["ok"])
        self.addCleanup(control, self.control_path, {"cmd": "set", "contact": False})
        wait_for(lambda: self.value("dock_endstop") is True, "endstop true from the emulator")
        type(self).behind = False
        wait_for(lambda: self.value("obstacle_detected") == 0, "a free scan -> 0")
        type(self).behind = True
        wait_for(lambda: self.value("obstacle_detected") == 2, "something behind -> undock zone (2)")
        feedback = []
        self.client.send_goal(leela_dockingGoal(docking_command=leela_dockingGoal.UNDOCK),
                              feedback_cb=feedback.append)
        wait_for(lambda: any(f.waiting_for_obstacle for f in feedback), "the undock waiting for the obstacle")
        # It goes on waiting, with zero commands: several more control steps and commands.
        first = next(i for i, f in enumerate(feedback) if f.waiting_for_obstacle)
        commands = self.received.get("cmd_vel_docking", 0)
        wait_for(lambda: len(feedback) >= first + 6 and self.received.get("cmd_vel_docking", 0) >= commands + 3,
                 "five more control steps and three more commands on cmd_vel_docking")
        self.assertTrue(all(f.waiting_for_obstacle for f in feedback[first:]), "stopped waiting for the obstacle")
        cmd = self.latest.get("cmd_vel_docking")
        self.assertIsNotNone(cmd)
        self.assertEqual((cmd.linear.x, cmd.angular.z), (0.0, 0.0))
        self.client.cancel_goal()
        self.assertTrue(self.client.wait_for_result(rospy.Duration(WAIT)))
        self.assertEqual(self.client.get_result().docking_result, DockingResult.PREEMPTED)
        type(self).behind = False
        wait_for(lambda: self.value("obstacle_detected") == 0, "the obstacle gone -> 0")
        self.assert_mux_released()


if __name__ == "__main__":
    rospy.init_node("test_robot_nodes")
    rostest.rosrun("leela_docking", "robot_nodes", RobotNodesTest, sys.argv)
