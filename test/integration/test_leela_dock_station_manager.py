#!/usr/bin/env python3
"""rostest node (leela_dock_station_manager.test): leela_dock asks the station manager."""
import os
import subprocess
import sys
import threading

import rospy
import roslib.packages
from geometry_msgs.msg import Pose2D

from scenario import Scenario, run_scenarios
from wall_wait import wait_until
from leela_docking.msg import StationReservations
from leela_docking.srv import ReserveStation, StationLease


def manager(name, srv):
    rospy.wait_for_service(f"/station_manager/{name}", timeout=30.0)
    return rospy.ServiceProxy(f"/station_manager/{name}", srv)


class LeelaDockStationManager(Scenario):

    @classmethod
    def setUpClass(cls):
        cls.reserve = manager("reserve", ReserveStation)
        cls.release = manager("release", StationLease)
        cls.renew = manager("renew", StationLease)
        cls.holders = {}
        rospy.Subscriber("/station_manager/reservations", StationReservations, cls.on_reservations)

    @classmethod
    def on_reservations(cls, msg):
        cls.holders = {s.station: s.robot for s in msg.stations}

    def client(self, name, *args):
        node = roslib.packages.find_node("leela_docking", name)
        return subprocess.Popen([node[0], f"__name:={name}", *args], env=os.environ.copy(),
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def running_client(self, name, *args):
        """``client`` whose output is read as it comes: (process, its lines so far, the reader)."""
        process = self.client(name, *args)
        lines = []
        reader = threading.Thread(target=lambda: lines.extend(iter(process.stdout.readline, "")), daemon=True)
        reader.start()
        return process, lines, reader

    def take_every_station(self):
        here = Pose2D(1.0, -0.5, 0.0)
        self.assertEqual(self.reserve("other1", here, "room301").code, 0)
        self.assertEqual(self.reserve("other2", here, "room301_middle").code, 0)

    def keep_renewing(self, stop, pairs):
        while not stop.wait(1.0):
            for robot, station in pairs:
                self.renew(robot, station)

    def test_1_every_station_taken_fail_at_once_with_the_code(self):
        self.start_at(self.world.approach_pose())
        self.take_every_station()
        try:
            out, _ = self.client("leela_dock", "_no_free_station:=fail").communicate(timeout=120.0)
        finally:
            self.release("other1", "room301")
            self.release("other2", "room301_middle")
        self.assertIn("NO_FREE_STATION", out)
        self.assertIn("other1", out)
        self.assert_still()

    def test_2_wait_for_a_station_dock_there_and_the_undock_releases_it(self):
        w = self.world
        self.start_at(w.approach_pose())
        self.take_every_station()
        stop = threading.Event()
        renewer = threading.Thread(target=self.keep_renewing, args=(stop, [("other2", "room301_middle")]))
        renewer.start()
        try:
            dock, lines, reader = self.running_client("leela_dock", "_no_free_station:=wait", "_retry_period:=1.0")
            # Refused and waiting (not failed, not gone): it said so and is still running.
            wait_until(lambda: any("waiting for a free station" in line for line in lines) or dock.poll() is not None,
                       "leela_dock waiting for a free station", 60.0)
            self.assertIsNone(dock.poll(), "leela_dock did not wait for a free station:\n" + "".join(lines)[-3000:])
            self.assertEqual(self.release("other1", "room301").code, 0)
            dock.wait(timeout=150.0)
            reader.join(timeout=10.0)
            out = "".join(lines)
            self.assertEqual(dock.returncode, 0, out[-3000:])
            self.assertIn("reserved station 'room301'", out)
            self.assertIn("docked at station 'room301'", out)
            self.assert_docked()
            self.assertTrue(w.delivered(lambda: self.holders.get("room301") == "leela"), self.holders)
            # leela_dock stopped renewing once docked: its last renewal lapses within lease_timeout
            # (sim s), so still holding the station after that means the docking core renews it.
            w.sleep(float(rospy.get_param("/station_manager/lease_timeout")) + 2.0)
            self.assertEqual(self.holders.get("room301"), "leela")
            undock_out, _ = self.client("leela_undock").communicate(timeout=120.0)
            self.assertTrue(w.delivered(lambda: self.holders.get("room301") == ""),
                            f"room301 still held: {self.holders}\n{undock_out}")
        finally:
            stop.set()
            renewer.join()
            self.release("other2", "room301_middle")


if __name__ == "__main__":
    run_scenarios("test_leela_dock_station_manager", "leela_dock_station_manager", LeelaDockStationManager,
                  sys.argv)
