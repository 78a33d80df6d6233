#!/usr/bin/env python3
"""rostest node (simulated_lidar.test): the simulator's lidar on /scan read by lidarSafety.

The simulated world (use_sim_time) with lidarSafety and config/lidar_safety.yaml (dock zone
a 0.35, b 0.25, c 0.25 m; undock zone a 0.17, b 0.20, c 0.45 m around the lidar; the stations of
config/stations.yaml masked, placed by the simulator's map -> odom -> base_link), no docking core.
Each test teleports the robot, clears the run-time obstacles and checks /obstacle_detected:
0 at the approach point and docked (the station face against the plates, aligned or turned by
4 deg: masked), 1 for a box 0.25 m ahead of the robot at the approach point, 2 for a box or a
person's legs just behind the robot, 1 for a box beside it, 3 for both, 0 once removed; and the
scan itself (frame, beam counts, angles, the range to the face and the rate in sim time). The
same obstacles reach the camera (simulator/bodies, fake_marker): a box in front of the station
hides its markers on /ar_pose_marker, until it is removed.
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
from sensor_msgs.msg import LaserScan
from std_msgs.msg import UInt8
from visualization_msgs.msg import Marker

from leela_docking.core.geometry import Pose2D, quaternion_from_yaw, wrap_angle
from leela_docking.msg import ArMarkers
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.ros.conversions import pose2d_from_pose
from leela_docking.ros.params import default_stations_file
from leela_docking.core.station import StationDatabase

CONNECTOR_X = load_robot_geometry().connector_x   # m, the robot's plates ahead of base_link (URDF)
SETTLE = 1.0             # sim s after a change: a few scans (10 Hz) pass through lidarSafety
HOLD = 2.0               # sim s over which the expected code must hold in every message
SETTLE_LIMIT = 5.0       # sim s for a change to show: a limit for what never comes, not a measurement
STABLE = 3               # messages in a row that show it
BOX_IDS = {"behind": 1, "beside": 2, "ahead": 3, "screen": 4}


class SimulatedLidar(unittest.TestCase):
    lock = threading.Lock()
    codes = []            # (sim time, code) of /obstacle_detected
    scans = []            # (sim time, LaserScan)
    seen = []             # (sim time, marker ids) of /ar_pose_marker
    truth = None

    @classmethod
    def setUpClass(cls):
        stations = StationDatabase.from_yaml_file(default_stations_file())
        cls.station = stations.get("room301")
        cls.rtf = float(rospy.get_param("/leela_simulator/real_time_factor", 1.0))
        cls.pose_pub = rospy.Publisher("/simulator/set_pose", Pose2DMsg, queue_size=5)
        cls.obstacle_pub = rospy.Publisher("/simulator/obstacles", Marker, queue_size=20)
        rospy.Subscriber("/obstacle_detected", UInt8, cls.on_code, queue_size=50)
        rospy.Subscriber("/scan", LaserScan, cls.on_scan, queue_size=50)
        rospy.Subscriber("/base_pose_ground_truth", Odometry, cls.on_truth, queue_size=5)
        rospy.Subscriber("/ar_pose_marker", ArMarkers, cls.on_markers, queue_size=50)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and (cls.truth is None or not cls.codes):
            time.sleep(0.1)
        assert cls.truth is not None and cls.codes, "no ground truth or no obstacle_detected"

    @classmethod
    def on_code(cls, msg):
        with cls.lock:
            cls.codes.append((rospy.get_time(), msg.data))

    @classmethod
    def on_scan(cls, msg):
        with cls.lock:
            cls.scans.append((rospy.get_time(), msg))
            del cls.scans[:-200]

    @classmethod
    def on_markers(cls, msg):
        with cls.lock:
            cls.seen.append((rospy.get_time(), sorted(m.id for m in msg.markers)))
            del cls.seen[:-200]

    @classmethod
    def on_truth(cls, msg):
        cls.truth = pose2d_from_pose(msg.pose.pose)

    # -- helpers --------------------------------------------------------------------------
    def sleep(self, sim_seconds):
        start, wall_end = rospy.get_time(), time.monotonic() + 20.0 + 3.0 * sim_seconds / self.rtf
        while rospy.get_time() - start < sim_seconds:
            self.assertLess(time.monotonic(), wall_end, "the sim clock stopped")
            time.sleep(0.01)

    def wait_sim(self, predicate, what, sim_limit, detail=lambda: ""):
        """Poll until ``predicate()``; fails naming ``what`` (and ``detail()``) after ``sim_limit`` sim s."""
        start, wall_end = rospy.get_time(), time.monotonic() + 20.0 + 3.0 * sim_limit / self.rtf
        while not predicate():
            if rospy.get_time() - start > sim_limit or time.monotonic() > wall_end:
                self.fail(f"not within {sim_limit:g} sim s: {what}; {detail()}")
            time.sleep(0.01)

    def station_pose(self, distance, turned=0.0):
        """base_link ``distance`` m in front of the face, facing it (turned by ``turned`` rad)."""
        return self.station.pose.compose(Pose2D(distance, 0.0, wrap_angle(math.pi + turned)))

    def mating_pose(self, turned=0.0):
        """The plates (0.18 m ahead of base_link) on the face's centre, heading turned by ``turned``."""
        yaw = math.pi + turned
        return self.station.pose.compose(Pose2D(-CONNECTOR_X * math.cos(yaw),
                                                -CONNECTOR_X * math.sin(yaw), yaw))

    def start_at(self, pose):
        """Remove every run-time obstacle and teleport to ``pose`` (map)."""
        m = Marker()
        m.action = Marker.DELETEALL
        self.obstacle_pub.publish(m)
        for _ in range(5):
            self.pose_pub.publish(Pose2DMsg(pose.x, pose.y, pose.yaw))
            end = time.monotonic() + 3.0
            while time.monotonic() < end:
                p = self.truth
                if (math.hypot(p.x - pose.x, p.y - pose.y) < 1e-3
                        and abs(wrap_angle(p.yaw - pose.yaw)) < 1e-3):
                    self.sleep(SETTLE)
                    return
                time.sleep(0.02)
        self.fail(f"teleport to {pose} did not happen")

    def box(self, name, x, y, length, width, frame="base_link", yaw=0.0):
        m = Marker()
        m.header.frame_id = frame
        m.ns, m.id = "test", BOX_IDS[name]
        m.type, m.action = Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y = x, y
        q = quaternion_from_yaw(yaw)
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q
        m.scale.x, m.scale.y, m.scale.z = length, width, 1.0
        self.obstacle_pub.publish(m)
        return m

    def leg(self, ident, x, y, diameter=0.08):
        m = Marker()
        m.header.frame_id = "base_link"
        m.ns, m.id = "legs", ident
        m.type, m.action = Marker.CYLINDER, Marker.ADD
        m.pose.position.x, m.pose.position.y = x, y
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = diameter
        self.obstacle_pub.publish(m)

    def remove(self, marker):
        m = Marker()
        m.ns, m.id, m.action = marker.ns, marker.id, Marker.DELETE
        self.obstacle_pub.publish(m)

    def codes_since(self, t0):
        with self.lock:
            return [c for t, c in self.codes if t >= t0]

    def assert_code(self, expected, what):
        """Once STABLE /obstacle_detected in a row equal ``expected`` (within SETTLE_LIMIT sim s),
        every one over the next HOLD sim s does too."""
        t_change = rospy.get_time()

        def settled():
            codes = self.codes_since(t_change)
            return len(codes) >= STABLE and set(codes[-STABLE:]) == {expected}
        self.wait_sim(settled, f"{what}: obstacle_detected settling on {expected}", SETTLE_LIMIT,
                      lambda: f"last codes {self.codes_since(t_change)[-10:]}")
        t0 = rospy.get_time()
        self.sleep(HOLD)
        codes = self.codes_since(t0)
        self.assertGreaterEqual(len(codes), int(HOLD * 10 * 0.7), f"{what}: too few messages")
        self.assertEqual(set(codes), {expected}, f"{what}: obstacle_detected {codes}")

    # -- tests ----------------------------------------------------------------------------
    def test_approach_point_is_clear(self):
        self.start_at(self.station.approach_pose())
        self.assert_code(0, "at the approach point")

    def test_box_behind_is_in_the_undock_zone_then_removed(self):
        # 0.35 m behind the lidar: inside cU 0.45, beyond cD 0.17 and the turning circle (0.258 m).
        # Placed in the map frame.
        start = self.station.approach_pose()
        self.start_at(start)
        x, y = start.transform_point(-0.35, 0.0)
        box = self.box("behind", x, y, 0.06, 0.06, frame="map", yaw=start.yaw)
        self.assert_code(2, "box behind")
        self.remove(box)
        self.assert_code(0, "box behind removed")

    def test_box_ahead_is_in_the_dock_zone_then_removed(self):
        # 0.30 m ahead of the lidar (10 cm ahead of the body) at the approach point, 0.5 m from
        # the station's face: inside aD 0.35 (the front is watched), beyond aU 0.17 and the
        # turning circle (0.258 m).
        self.start_at(self.station.approach_pose())
        box = self.box("ahead", 0.30, 0.0, 0.04, 0.06)
        self.assert_code(1, "box ahead")
        self.remove(box)
        self.assert_code(0, "box ahead removed")

    def test_box_beside_is_in_the_turning_circle_then_removed(self):
        # 0.225 m to the left of the lidar: beyond bD and bU 0.20, inside the circle the body
        # sweeps turning in place (0.228 m + turn_clearance 0.03): bit 4 alone.
        self.start_at(self.station.approach_pose())
        box = self.box("beside", 0.0, 0.225, 0.08, 0.02)
        self.assert_code(4, "box beside")
        self.remove(box)
        self.assert_code(0, "box beside removed")

    def test_boxes_behind_ahead_and_beside_are_in_every_zone(self):
        self.start_at(self.station.approach_pose())
        self.box("behind", -0.35, 0.0, 0.06, 0.06)
        self.box("ahead", 0.30, 0.0, 0.04, 0.06)
        self.assert_code(3, "boxes behind and ahead")
        self.box("beside", 0.0, -0.225, 0.08, 0.02)
        self.assert_code(7, "boxes behind, ahead and beside")
        m = Marker()
        m.action = Marker.DELETEALL
        self.obstacle_pub.publish(m)
        self.assert_code(0, "all obstacles removed")

    def test_legs_behind_while_docked(self):
        # A person stands 0.3 m behind the docked robot: the undock zone only; the face in front
        # stays out of both zones.
        self.start_at(self.mating_pose())
        self.leg(0, -0.32, 0.09)
        self.leg(1, -0.32, -0.09)
        self.assert_code(2, "legs behind the docked robot")

    def test_mating_pose_is_clear(self):
        # Plates on the face, aligned: the face is 0.18 m ahead of the lidar, inside aD 0.35 m:
        # masked (just outside aU 0.17 m).
        pose = self.mating_pose()
        self.assertAlmostEqual(pose.relative_to(self.station.pose).x, CONNECTOR_X)
        self.start_at(pose)
        self.assert_code(0, "docked, aligned")

    def test_mating_turned_4_deg_is_clear(self):
        # Without the station mask, turned by more than ~2.3 deg at contact (the endstop closes up
        # to 8 deg) the face's edge, 0.2 m to the side, came within 0.17 m of the lidar, inside
        # both zones' sides (test_sim_lidar.py): 3. The mask (station body + 6 cm) removes it.
        self.start_at(self.mating_pose(math.radians(4.0)))
        self.assert_code(0, "docked, 4 deg off")

    def test_mating_turned_8_deg_is_clear(self):
        # contact_yaw_tolerance, the most the endstop still closes at.
        self.start_at(self.mating_pose(-math.radians(8.0)))
        self.assert_code(0, "docked, 8 deg off")

    def test_a_box_before_the_station_hides_its_markers_from_the_camera(self):
        # 0.3 m ahead of the camera, 0.5 m wide and 1 m tall: fake_marker sees it on
        # simulator/bodies and reports no marker behind it; removed, the three again.
        self.start_at(self.station.approach_pose())
        ids = sorted(self.station.marker_ids)

        def seen_since(t0):
            with self.lock:
                return [m for t, m in self.seen if t >= t0]

        def wait_seen(check, what):
            t0 = rospy.get_time()
            self.wait_sim(lambda: check(seen_since(t0)), what, SETTLE_LIMIT, lambda: f"seen {seen_since(t0)[-5:]}")
        wait_seen(lambda seen: ids in seen, f"markers {ids} seen from the approach point")
        screen = self.box("screen", 0.45, 0.0, 0.04, 0.5)
        wait_seen(lambda seen: len(seen) >= STABLE and not any(seen[-STABLE:]), "no marker seen with the box placed")
        t0 = rospy.get_time()
        self.sleep(HOLD)
        seen = seen_since(t0)
        self.assertGreater(len(seen), 10)
        self.assertEqual([m for m in seen if m], [], "markers seen through the box")
        self.remove(screen)
        wait_seen(lambda seen: ids in seen, f"markers {ids} seen again with the box removed")

    def test_scan_messages(self):
        self.start_at(self.station.approach_pose())
        t0 = rospy.get_time()
        self.sleep(3.0)
        with self.lock:
            scans = [(t, s) for t, s in self.scans if t >= t0]
        # From the scans' stamps (sim time of the measurement), not from when they arrived here:
        # on a loaded machine the arrival of the first and last scan may lag by different amounts.
        stamps = [s.header.stamp.to_sec() for _, s in scans]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        self.assertAlmostEqual(rate, 10.0, delta=1.0)
        counts = set()
        ahead = []
        for _, s in scans:
            n = len(s.ranges)
            counts.add(n)
            self.assertEqual(s.header.frame_id, "laser")
            self.assertAlmostEqual(s.angle_min, -math.pi, places=5)
            self.assertAlmostEqual(s.angle_max, math.pi, places=5)
            self.assertAlmostEqual(s.angle_increment, 2 * math.pi / (n - 1), places=6)
            self.assertTrue(355 <= n <= 362, n)
            self.assertAlmostEqual(s.range_min, 0.15, places=6)   # float32 in the message
            self.assertAlmostEqual(s.range_max, 12.0, places=6)
            self.assertFalse(any(math.isnan(r) for r in s.ranges))
            # The lidar is not turned (leela.urdf): beam angle 0 looks ahead, at the face 0.8 m away.
            ahead.append(s.ranges[int(round(math.pi / s.angle_increment))])
        self.assertGreater(len(counts), 1, "the beam count never varied")
        finite = [r for r in ahead if math.isfinite(r)]
        self.assertGreater(len(finite), 0.8 * len(ahead))
        self.assertAlmostEqual(sum(finite) / len(finite), self.station.approach_distance, delta=0.01)


def main():
    rospy.init_node("test_simulated_lidar")
    rostest.rosrun("leela_docking", "simulated_lidar", SimulatedLidar, sys.argv)


if __name__ == "__main__":
    main()
