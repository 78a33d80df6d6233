#!/usr/bin/env python3
"""rostest node (fleet_simulation.test): two simulated robots, one station manager."""
import subprocess
import sys
import threading
import time
import unittest

import rospy
import rostest
from std_msgs.msg import Bool, Int32, UInt32

from leela_docking.core.errors import DockingState
from leela_docking.msg import StationReservations

LEASE_TIMEOUT_PARAM = "/station_manager/lease_timeout"                # s (sim)
RENEW_PERIOD_PARAM = "/leela1/leela_docking_core/lease_renew_period"  # s (sim)
WALL_LIMIT = 240.0          # s (wall) for what takes a few dozen sim seconds at 4x


class FleetSimulation(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.endstop = {"leela1": False, "leela2": False}
        cls.state = {"leela1": None, "leela2": None}   # each core's docking_state
        cls.docks = {"leela1": 0, "leela2": 0}     # endstop closings seen
        cls.holders = {}
        cls.freed_at = {}                           # station -> sim time it became free
        cls.collisions = None
        cls.lease_timeout = float(rospy.get_param(LEASE_TIMEOUT_PARAM))
        cls.renew_period = float(rospy.get_param(RENEW_PERIOD_PARAM))
        for robot in cls.endstop:
            rospy.Subscriber(f"/{robot}/dock_endstop", Bool, cls.on_endstop, callback_args=robot)
            rospy.Subscriber(f"/{robot}/docking_state", Int32, cls.on_state, callback_args=robot)
        rospy.Subscriber("/station_manager/reservations", StationReservations, cls.on_reservations)
        rospy.Subscriber("/simulator/collisions", UInt32, cls.on_collisions)

    @classmethod
    def on_endstop(cls, msg, robot):
        with cls.lock:
            if msg.data and not cls.endstop[robot]:
                cls.docks[robot] += 1
            cls.endstop[robot] = msg.data

    @classmethod
    def on_state(cls, msg, robot):
        with cls.lock:
            cls.state[robot] = msg.data

    @classmethod
    def on_reservations(cls, msg):
        with cls.lock:
            for s in msg.stations:
                if cls.holders.get(s.station) and not s.robot:
                    cls.freed_at[s.station] = msg.header.stamp.to_sec()
                cls.holders[s.station] = s.robot

    @classmethod
    def on_collisions(cls, msg):
        cls.collisions = msg.data

    def wait(self, predicate, what, limit=WALL_LIMIT):
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                if predicate():
                    return
            time.sleep(0.05)
        self.fail(f"not within {limit:.0f} s (wall): {what}")

    def test_both_dock_at_once_then_a_dead_robot_loses_its_station(self):
        # Docked: in contact, and the dock goal over (charging confirmed: the core is IDLE again),
        # so that the kill below finds no goal to end (a goal ended by a shutdown releases).
        self.wait(lambda: all(self.endstop.values())
                  and all(s == DockingState.IDLE for s in self.state.values()),
                  "both robots docked at the same time")
        with self.lock:
            self.assertEqual(self.holders, {"room301": "leela1", "room301_middle": "leela2"})
        self.assertEqual(self.collisions, 0)

        # leela1 dies in its station: nothing of it renews its lease any more.
        # Its last renewal came at most a renew period (and the core's 0.5 s timer) before the kill,
        # which itself takes a moment: the station is free one lease timeout after that renewal.
        kill_started = rospy.get_time()
        subprocess.run(["rosnode", "kill", "/leela1/leela_docking_core", "/leela1/leela_docking_testing"],
                       check=True, capture_output=True)
        killed = rospy.get_time()
        self.wait(lambda: "room301" in self.freed_at, "room301 freed after leela1 died")
        freed = self.freed_at["room301"]
        self.assertGreater(freed - kill_started, self.lease_timeout - self.renew_period - 0.5,
                           "freed before the lease lapsed")
        self.assertLess(freed - killed, self.lease_timeout + 1.0, "kept past the lease")
        with self.lock:
            self.assertEqual(self.holders["room301"], "")

        # leela2 is not held up: it docks again (a new reservation of its station).
        with self.lock:
            before = self.docks["leela2"]
        self.wait(lambda: self.docks["leela2"] > before and self.holders.get("room301_middle") == "leela2",
                  "leela2 docked again")
        self.assertEqual(self.collisions, 0)


if __name__ == "__main__":
    rospy.init_node("test_fleet_simulation")
    rostest.rosrun("leela_docking", "fleet_simulation", FleetSimulation, sys.argv)
