#!/usr/bin/env python3
"""rostest node (station_manager.test): the station manager's services against a real node."""
import math
import random
import subprocess
import sys
import threading
import time
import unittest

import rosnode
import rospy
import rostest
from geometry_msgs.msg import Pose2D
from leela_docking.msg import StationReservations
from leela_docking.srv import ReserveStation, SetStationEnabled, StationLease
from visualization_msgs.msg import MarkerArray

CODES = ReserveStation._response_class
NEAR_STATION_1 = Pose2D(0.9, -0.4, 0.0)      # room301's approach point is at (0.66, -0.69)
NEAR_STATION_2 = Pose2D(2.8, -0.3, 0.0)      # room301_middle's is at (2.46, -0.5)
# Behind Station 2 (its back at x = 1.46): its approach point C (2.46, -0.5) is 1.16 m away in a
# straight line through the station; the path goes round the station's body.
BEHIND_STATION_2 = Pose2D(1.3, -0.5, 0.0)


def call(name, srv, *args):
    rospy.wait_for_service(f"/station_manager/{name}", timeout=30.0)
    return rospy.ServiceProxy(f"/station_manager/{name}", srv)(*args)


def reserve(robot, pose, station=""):
    return call("reserve", ReserveStation, robot, pose, station)


def release(robot, station):
    return call("release", StationLease, robot, station)


def renew(robot, station):
    return call("renew", StationLease, robot, station)


class StationManagerTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.latest = None
        cls.markers = None
        rospy.Subscriber("/station_manager/reservations", StationReservations, cls.on_reservations)
        rospy.Subscriber("/station_manager/visualization", MarkerArray, cls.on_markers)

    @classmethod
    def on_reservations(cls, msg):
        cls.latest = msg

    @classmethod
    def on_markers(cls, msg):
        cls.markers = msg

    def setUp(self):
        for s in ("room301", "room301_middle"):
            call("set_enabled", SetStationEnabled, s, True, "")
        for robot in (f"leela{i}" for i in range(1, 9)):
            for s in ("room301", "room301_middle"):
                release(robot, s)

    def holders(self, timeout=10.0, want=None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.latest is not None:
                got = {s.station: s.robot for s in self.latest.stations}
                if want is None or got == want:
                    return got
            time.sleep(0.05)
        return {s.station: s.robot for s in self.latest.stations} if self.latest else None

    def test_nearest_free_station_by_path_two_robots_never_share(self):
        a = reserve("leela1", NEAR_STATION_1)
        self.assertEqual((a.code, a.station), (0, "room301"), a.message)
        self.assertAlmostEqual(a.approach.x, 0.66, places=2)
        self.assertAlmostEqual(a.lease_timeout, 4.0)
        b = reserve("leela2", NEAR_STATION_1)          # nearest is taken: the other one
        self.assertEqual((b.code, b.station), (0, "room301_middle"), b.message)
        self.assertGreater(b.distance, a.distance)
        again = reserve("leela1", NEAR_STATION_2)      # it holds one: the same lease, renewed
        self.assertEqual((again.code, again.station), (0, "room301"))
        c = reserve("leela3", NEAR_STATION_2)
        self.assertEqual(c.code, CODES.NO_FREE_STATION)
        self.assertIn("leela1", c.message)
        self.assertIn("leela2", c.message)
        self.assertEqual(self.holders(want={"room301": "leela1", "room301_middle": "leela2"}),
                         {"room301": "leela1", "room301_middle": "leela2"})
        texts = [m.text for m in self.markers.markers if m.text]
        self.assertIn("room301: leela1", texts)

    def test_distances_are_path_lengths_on_the_map(self):
        r = reserve("leela1", BEHIND_STATION_2, "room301_middle")
        self.assertEqual(r.code, 0, r.message)
        self.assertGreater(r.distance, 1.16 + 0.25, "the path to Station 2's approach point goes round it")

    def test_refusals_are_named(self):
        self.assertEqual(reserve("robocop", NEAR_STATION_1).code, CODES.UNKNOWN_ROBOT)
        self.assertEqual(reserve("leela1", NEAR_STATION_1, "room999").code, CODES.UNKNOWN_STATION)
        self.assertEqual(reserve("leela1", Pose2D(math.nan, 0.0, 0.0)).code, CODES.INVALID_REQUEST)
        self.assertEqual(reserve("leela1", NEAR_STATION_1, "room301").code, 0)
        taken = reserve("leela2", NEAR_STATION_1, "room301")
        self.assertEqual(taken.code, CODES.STATION_TAKEN)
        self.assertIn("leela1", taken.message)
        not_holder = release("leela2", "room301")
        self.assertEqual(not_holder.code, CODES.NOT_HOLDER)
        self.assertEqual(renew("leela2", "room301").code, CODES.NOT_HOLDER)
        self.assertEqual(release("ghost", "room301").code, CODES.UNKNOWN_ROBOT)
        self.assertEqual(call("set_enabled", SetStationEnabled, "room999", False, "").code, CODES.UNKNOWN_STATION)
        self.assertEqual(self.holders()["room301"], "leela1")   # nothing refused changed anything

    def test_a_lease_not_renewed_expires_a_renewed_one_stays(self):
        self.assertEqual(reserve("leela1", NEAR_STATION_1).code, 0)
        self.assertEqual(reserve("leela2", NEAR_STATION_1).code, 0)
        self.assertEqual(self.holders(want={"room301": "leela1", "room301_middle": "leela2"}),
                         {"room301": "leela1", "room301_middle": "leela2"})
        # leela1 renews every second, leela2 is silent: until leela2's lease (4 s) has lapsed,
        # leela1's, granted just before it, lasts only by being renewed - room301 never free.
        room301 = []
        sub = rospy.Subscriber("/station_manager/reservations", StationReservations,
                               lambda m: room301.extend(s.robot for s in m.stations if s.station == "room301"))
        self.addCleanup(sub.unregister)
        expired = {"room301": "leela1", "room301_middle": ""}
        deadline = time.monotonic() + 30.0
        while self.holders(timeout=1.0, want=expired) != expired:
            self.assertLess(time.monotonic(), deadline, f"leela2's lease never lapsed: {self.holders()}")
            self.assertEqual(renew("leela1", "room301").code, 0)
        self.assertTrue(room301, "no reservations message while renewing")
        self.assertEqual(set(room301), {"leela1"}, "leela1's renewed lease lapsed")

    def test_a_disabled_station_is_never_granted(self):
        self.assertEqual(call("set_enabled", SetStationEnabled, "room301", False, "connector repair").code, 0)
        r = reserve("leela1", NEAR_STATION_1)
        self.assertEqual((r.code, r.station), (0, "room301_middle"))
        r = reserve("leela2", NEAR_STATION_1)
        self.assertEqual(r.code, CODES.NO_FREE_STATION)
        self.assertIn("connector repair", r.message)
        self.assertEqual(reserve("leela2", NEAR_STATION_1, "room301").code, CODES.STATION_DISABLED)
        st = {s.station: s for s in self.latest.stations}
        self.assertFalse(st["room301"].enabled)

    def test_restart_keeps_the_leases(self):
        self.assertEqual(reserve("leela4", NEAR_STATION_2).code, 0)
        self.assertEqual(self.holders(want={"room301": "", "room301_middle": "leela4"})["room301_middle"], "leela4")
        uri_before = rosnode.get_api_uri(rospy.get_master(), "/station_manager", skip_cache=True)
        subprocess.run(["rosnode", "kill", "/station_manager"], check=True, capture_output=True)
        deadline = time.monotonic() + 60.0       # roslaunch respawns it (a new process, a new URI)
        while rosnode.get_api_uri(rospy.get_master(), "/station_manager", skip_cache=True) in (None, uri_before):
            self.assertLess(time.monotonic(), deadline, "the station manager did not come back")
            time.sleep(0.2)
        rospy.wait_for_service("/station_manager/reserve", timeout=60.0)
        self.assertEqual(reserve("leela5", NEAR_STATION_2, "room301_middle").code, CODES.STATION_TAKEN)
        self.assertEqual(renew("leela4", "room301_middle").code, 0)

    def test_8_robots_reserving_at_once_never_get_a_station_twice(self):
        """8 robots at once, each 6 reserves and a release after each grant (at most 96 calls)."""
        grants = []          # (station, robot, granted by, released from) monotonic seconds
        lock = threading.Lock()
        errors = []

        def robot(name):
            try:
                for _ in range(6):
                    r = reserve(name, NEAR_STATION_1)
                    t_granted = time.monotonic()
                    if r.code == 0:
                        time.sleep(random.uniform(0.0, 0.05))      # hold it a moment
                        t_release = time.monotonic()
                        self.assertEqual(release(name, r.station).code, 0)
                        with lock:
                            grants.append((r.station, name, t_granted, t_release))
                    elif r.code != CODES.NO_FREE_STATION:
                        errors.append(r.message)
            except Exception as error:  # reported below
                errors.append(repr(error))

        threads = [threading.Thread(target=robot, args=(f"leela{i}",)) for i in range(1, 9)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120.0)
        self.assertEqual(errors, [])
        self.assertGreater(len(grants), 8)
        # [granted, release sent] lies inside the time the manager let the robot hold the station:
        # two of them that overlap would be two holders at once.
        for station in ("room301", "room301_middle"):
            spans = sorted((a, b, r) for s, r, a, b in grants if s == station)
            for (a1, b1, r1), (a2, b2, r2) in zip(spans, spans[1:]):
                self.assertGreaterEqual(a2, b1, f"{station} held by {r1} and {r2} at once")
        self.assertEqual(self.holders(want={"room301": "", "room301_middle": ""}),
                         {"room301": "", "room301_middle": ""})


if __name__ == "__main__":
    rospy.init_node("test_station_manager")
    rostest.rosrun("leela_docking", "station_manager_services", StationManagerTest, sys.argv)
