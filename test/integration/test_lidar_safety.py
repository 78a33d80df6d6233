#!/usr/bin/env python3
"""rostest node: lidarSafety end to end.

The lidar is mounted turned round (tf base_link -> laser, yaw pi, from this node's
StaticTransformBroadcaster); this node also stands in for localisation, broadcasting map ->
base_link at 20 Hz for the robot's pose of the scene (config/stations.yaml's room301 station is in
the world at its pose in the map). Scans are RPLidar-A1-like (angle_min -pi .. angle_max pi, 355..362
beams so they never fall on whole degrees, range_min 0.15, range_max 12, every 13th beam NaN and
every 29th +inf) of a room with small round obstacles placed in base_link. Checked on
/obstacle_detected: dock zone only -> 1, undock zone only -> 2, both -> 3, a box 0.25 m ahead
-> 1 (the front is watched), none -> 0, also docked (the station face against the contact plates,
aligned or turned by 5 deg: masked); without the map transform the station is not masked
(docked turned 5 deg -> 3) and /diagnostics say so; NaN/inf-heavy, -inf and below-range_min scans; a
wide NaN sector behind the robot -> 3, warned about and in /diagnostics ("unknown sector"); a
720-beam scan with a negative increment; zero-beam and wrong-length scans leave the output
unchanged and are warned about and counted in /diagnostics; silence and scans without a
transform give 3 after scan_timeout, and scans coming back give their code again. A wrong
parameter stops a second instance, naming it.
"""
import math
import subprocess
import sys
import threading
import time
import unittest

import roslib.packages
import rospy
import rostest
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import LaserScan
from std_msgs.msg import UInt8

from leela_docking.core.geometry import Pose2D, quaternion_from_yaw, wrap_angle
from leela_docking.core.robot_model import load_robot_geometry
from leela_docking.ros.params import default_stations_file
from leela_docking.core.station import StationDatabase

INF = float("inf")
NAN = float("nan")
MOUNT_YAW = math.pi                 # lidar turned round on the robot
SCAN_RATE = 7.0                     # Hz, the RPLidar A1 scans at 5.5-10 Hz
ROOM = (1.6, -1.2, 1.0, -0.9)       # m, walls ahead, behind, left, right of the lidar (base_link)
CONNECTOR_X = load_robot_geometry().connector_x   # m, the robot's plates ahead of base_link (URDF)
STATION = StationDatabase.from_yaml_file(default_stations_file()).get("room301")
AWAY = Pose2D(1.5, 0.5, 0.3)        # map: the robot far from the station


def docked(turned=0.0):
    """base_link in the map with the plates on the face's centre, heading turned by ``turned``."""
    yaw = math.pi + turned
    return STATION.pose.compose(Pose2D(STATION.connector_offset - CONNECTOR_X * math.cos(yaw),
                                       -CONNECTOR_X * math.sin(yaw), wrap_angle(yaw)))


def station_sides(robot):
    """The station body's four sides as base_link segments ((x1, y1), (x2, y2)), robot in map."""
    x0, x1, y0, y1 = STATION.body()
    corners = [(x1, y1), (x0, y1), (x0, y0), (x1, y0)]
    base_T_station = STATION.pose.relative_to(robot)
    pts = [base_T_station.transform_point(x, y) for x, y in corners]
    return [(pts[i], pts[(i + 1) % 4]) for i in range(4)]


# Obstacles: (x, y, radius) in base_link, metres (lidar at the origin).
DOCK_ONLY = [(0.29, 0.10, 0.015)]        # ahead and aside: in aD 0.35, not in aU 0.17, 0.29 m from
                                         #   base_link: outside the turning circle (0.258 m)
UNDOCK_ONLY = [(-0.35, 0.0, 0.02)]       # behind: in cU 0.45, not in cD 0.17 nor the turning circle
BOTH = DOCK_ONLY + UNDOCK_ONLY
AHEAD = [(0.30, 0.0, 0.02)]              # 10 cm ahead of the body: in aD 0.35, not in aU 0.17, nor
                                         #   in the turning circle
BESIDE = [(0.0, 0.19, 0.005)]            # 5 cm beside the body: both rectangles and the turning circle
TURN = 4                                 # the turning circle's bit
ALL = 7                                  # every zone: a body all round (a real reading)
UNKNOWN = 15                             # every zone and the unknown bit: what a silent or blind
                                         #   lidar gives (fail safe)


def ray_distance(direction, obstacles, segments=()):
    """Distance along a base_link direction to the nearest wall, obstacle or segment."""
    c, s = math.cos(direction), math.sin(direction)
    hits = []
    front, back, left, right = ROOM
    if c > 0:
        hits.append(front / c)
    if c < 0:
        hits.append(back / c)
    if s > 0:
        hits.append(left / s)
    if s < 0:
        hits.append(right / s)
    for (ax, ay), (bx, by) in segments:
        ex, ey = bx - ax, by - ay
        den = ex * s - ey * c
        if abs(den) > 1e-12:
            t = (ex * ay - ey * ax) / den         # along the ray
            u = (c * ay - s * ax) / den           # along the segment
            if t > 0 and 0.0 <= u <= 1.0:
                hits.append(t)
    for x, y, radius in obstacles:
        along = x * c + y * s
        off = x * s - y * c
        if along > 0 and abs(off) < radius:
            hits.append(along - math.sqrt(radius * radius - off * off))
    return min(hits)


def rplidar_scan(obstacles=(), robot=None, n=357, every_nan=13, every_inf=29, override=None):
    """A scan of the room and the ``obstacles`` (base_link) and, with the robot's map pose
    ``robot``, of the station; ``robot`` is also broadcast as map -> base_link (``localise``)."""
    segments = station_sides(robot) if robot is not None else ()
    scan = LaserScan()
    # Stamped at the start of the turn, as rplidar_ros does: tf has map -> base_link there.
    scan.header.stamp = rospy.Time.now() - rospy.Duration(1.0 / SCAN_RATE)
    scan.header.frame_id = "laser"
    scan.angle_min, scan.angle_max = -math.pi, math.pi
    scan.angle_increment = 2 * math.pi / (n - 1)
    scan.scan_time = 1.0 / SCAN_RATE
    scan.time_increment = scan.scan_time / n
    scan.range_min, scan.range_max = 0.15, 12.0
    ranges = []
    for j in range(n):
        theta = scan.angle_min + j * scan.angle_increment
        r = ray_distance(theta + MOUNT_YAW, obstacles, segments)
        if override is not None:
            r = override(j, r)
        elif every_nan and j % every_nan == 0:
            r = NAN
        elif every_inf and j % every_inf == 0:
            r = INF
        ranges.append(r)
    scan.ranges = ranges
    return scan


def reversed_720_scan(obstacles=()):
    """A different scanner: 720 beams from +pi downwards (negative increment)."""
    scan = LaserScan()
    scan.header.stamp = rospy.Time.now()
    scan.header.frame_id = "laser"
    scan.angle_increment = -math.pi / 360
    scan.angle_min = math.pi
    scan.angle_max = math.pi + 719 * scan.angle_increment
    scan.range_min, scan.range_max = 0.1, 30.0
    scan.ranges = [ray_distance(scan.angle_min + j * scan.angle_increment + MOUNT_YAW, obstacles)
                   for j in range(720)]
    return scan


class LidarSafetyTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.codes = []                      # (arrival time, code)
        cls.logs = []
        cls.diagnostics = []
        cls.lock = threading.Lock()
        rospy.Subscriber("obstacle_detected", UInt8, cls.on_code)
        rospy.Subscriber("/rosout", Log, cls.on_log)
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics)
        cls.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)
        cls.tf = tf2_ros.StaticTransformBroadcaster()
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id, t.child_frame_id = "base_link", "laser"
        t.transform.translation.z = 0.21
        t.transform.rotation.z, t.transform.rotation.w = math.sin(MOUNT_YAW / 2), math.cos(MOUNT_YAW / 2)
        cls.tf.sendTransform(t)
        cls.robot = AWAY                     # map -> base_link broadcast, None: no localisation
        cls.map_tf = tf2_ros.TransformBroadcaster()
        cls.make_scan = None                 # () -> LaserScan, or None for a silent lidar
        cls.sent = 0
        threading.Thread(target=cls.publish_scans, daemon=True).start()
        threading.Thread(target=cls.publish_localisation, daemon=True).start()

    @classmethod
    def publish_localisation(cls):
        rate = rospy.Rate(20.0)
        while not rospy.is_shutdown():
            robot = cls.robot
            if robot is not None:
                t = TransformStamped()
                t.header.stamp = rospy.Time.now()
                t.header.frame_id, t.child_frame_id = "map", "base_link"
                t.transform.translation.x, t.transform.translation.y = robot.x, robot.y
                r = t.transform.rotation
                r.x, r.y, r.z, r.w = quaternion_from_yaw(robot.yaw)
                cls.map_tf.sendTransform(t)
            rate.sleep()

    @classmethod
    def on_code(cls, msg):
        with cls.lock:
            cls.codes.append((time.monotonic(), msg.data))

    @classmethod
    def on_log(cls, msg):
        if msg.name.endswith("lidarSafety"):
            with cls.lock:
                cls.logs.append((msg.level, msg.msg))

    @classmethod
    def on_diagnostics(cls, msg):
        for status in msg.status:
            if status.name.startswith("lidarSafety"):
                with cls.lock:
                    cls.diagnostics.append(status)

    @classmethod
    def publish_scans(cls):
        beams = [357, 360, 355, 362, 358]   # the A1's beam count changes from scan to scan
        rate = rospy.Rate(SCAN_RATE)
        while not rospy.is_shutdown():
            make = cls.make_scan
            if make is not None:
                scan = make(beams[cls.sent % len(beams)])
                cls.scan_pub.publish(scan)
                cls.sent += 1
            rate.sleep()

    # -- helpers ---------------------------------------------------------------------------
    def send(self, make, robot=AWAY):
        """Scans from ``make(n)``; the robot localised at ``robot`` (map), or not (None)."""
        type(self).robot = robot
        type(self).make_scan = make

    def wait_for_code(self, code, timeout=20.0, stable=3):
        """Wait until ``stable`` codes in a row, received after this call, equal ``code``."""
        with self.lock:
            start = len(self.codes)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                recent = [c for _, c in self.codes[start:]]
            if len(recent) >= stable and all(c == code for c in recent[-stable:]):
                return
            time.sleep(0.02)
        self.fail(f"/obstacle_detected never settled on {code}: last {recent[-10:]}")

    def codes_since(self, index):
        with self.lock:
            return [c for _, c in self.codes[index:]]

    def log_mark(self):
        """The position in the lidarSafety log now: pass it to ``wait_for_log``."""
        with self.lock:
            return len(self.logs)

    def wait_for_log(self, words, since, timeout=10.0):
        """Wait for a lidarSafety log message with ``words`` that arrived after ``since``
        (``log_mark()`` taken before the step under test): messages of earlier steps and tests do
        not count."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if any(words in text for _, text in self.logs[since:]):
                    return
            time.sleep(0.05)
        with self.lock:
            recent = [t for _, t in self.logs[since:]][-5:]
        self.fail(f"no lidarSafety log message with {words!r} since the step began: {recent}")

    def wait_for_diagnostics(self, check, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                statuses = list(self.diagnostics)
            for status in reversed(statuses):
                values = {kv.key: kv.value for kv in status.values}
                if check(status, values):
                    return values
            time.sleep(0.05)
        self.fail(f"no matching diagnostics; last: {statuses[-1] if statuses else None}")

    # -- the cases -------------------------------------------------------------------------
    def test_1_zones(self):
        # (obstacles, robot pose in the map if the station is in the scan, code)
        # Docked, ahead is the station's body: the dock-only obstacle stands in its mask.
        for obstacles, robot, code in ((DOCK_ONLY, None, 1), (UNDOCK_ONLY, None, 2), (BOTH, None, 3),
                                       (AHEAD, None, 1), (BESIDE, None, ALL), ((), docked(), 0),
                                       (BOTH, docked(), 2), (BESIDE, docked(), ALL),
                                       ((), docked(math.radians(5.0)), 0),
                                       ((), docked(math.radians(-5.0)), 0),
                                       (UNDOCK_ONLY, docked(math.radians(5.0)), 2),
                                       ((), None, 0)):
            self.send(lambda n, o=obstacles, r=robot: rplidar_scan(o, r, n),
                      robot if robot is not None else AWAY)
            self.wait_for_code(code)

    def test_1b_front_is_watched_away_from_the_station(self):
        # Approaching the station, 0.6 m from its face, a box 0.25 m ahead of the lidar: 1.
        robot = STATION.pose.compose(Pose2D(0.6, 0.0, math.pi))
        self.send(lambda n: rplidar_scan((), robot, n), robot)
        self.wait_for_code(0)
        self.send(lambda n: rplidar_scan(AHEAD, robot, n), robot)
        self.wait_for_code(1)
        # Far from the station, the same.
        self.send(lambda n: rplidar_scan(AHEAD, n=n))
        self.wait_for_code(1)

    def test_8_no_localisation_no_mask(self):
        robot = docked(math.radians(5.0))
        self.send(lambda n: rplidar_scan((), robot, n), robot)
        self.wait_for_code(0)
        values = self.wait_for_diagnostics(
            lambda s, v: v.get("station mask active") == "True"
            and int(v.get("returns masked in the last scan", "0")) > 0)
        self.assertIn("at the scan's stamp", values["station mask"])
        # Localisation stops: after mask_tf_max_age the face's edge is in both zones and the
        # turning circle.
        mark = self.log_mark()
        self.send(lambda n: rplidar_scan((), robot, n), None)
        self.wait_for_code(ALL)
        self.wait_for_log("station mask off", mark)
        values = self.wait_for_diagnostics(
            lambda s, v: s.level == DiagnosticStatus.WARN and v.get("station mask active") == "False")
        self.assertEqual(values["returns masked in the last scan"], "0")
        # Aligned, without the mask, the face is in the dock zone (aD 0.35) and the turning circle.
        robot = docked()
        self.send(lambda n: rplidar_scan((), robot, n), None)
        self.wait_for_code(1 | TURN)
        # Localised again: masked.
        self.send(lambda n: rplidar_scan((), robot, n), robot)
        self.wait_for_code(0)
        self.wait_for_diagnostics(lambda s, v: s.level == DiagnosticStatus.OK
                                  and v.get("station mask active") == "True")

    def test_2_invalid_readings(self):
        # Every other beam NaN, the rest +inf, the obstacle still seen: NaN ignored, inf free (the
        # single-beam NaN gaps are narrower than max_unknown_gap, so no unknown sector).
        def nan_heavy(n, obstacles):
            return rplidar_scan(obstacles, n=n, override=lambda j, r: (
                r if r < 0.5 else INF if j % 2 == 0 else NAN))
        self.send(lambda n: nan_heavy(n, DOCK_ONLY))
        self.wait_for_code(1)
        self.send(lambda n: nan_heavy(n, ()))
        self.wait_for_code(0)
        # A finite reading below range_min is invalid (REP-117): ignored.
        self.send(lambda n: rplidar_scan(n=n, override=lambda j, r: 0.05 if j % 4 == 0 else r))
        self.wait_for_code(0)
        # -inf: too close to measure: an obstacle in every zone (fail safe).
        self.send(lambda n: rplidar_scan(n=n, override=lambda j, r: -INF if j == 40 else r))
        self.wait_for_code(ALL)
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)

    def test_3_other_scan_shape(self):
        self.send(lambda n: reversed_720_scan(UNDOCK_ONLY))
        self.wait_for_code(2)
        self.send(lambda n: reversed_720_scan(BOTH))
        self.wait_for_code(3)
        self.send(lambda n: reversed_720_scan())
        self.wait_for_code(0)

    def test_4_rejected_scans_leave_the_output_unchanged(self):
        self.send(lambda n: rplidar_scan(DOCK_ONLY, n=n))
        self.wait_for_code(1)
        with self.lock:
            start = len(self.codes)

        def zero_beams(n):
            scan = rplidar_scan(n=n)
            scan.ranges = []
            return scan

        def wrong_length(n):
            scan = rplidar_scan(n=n)
            scan.ranges = scan.ranges[:300]
            return scan
        mark = self.log_mark()
        self.send(zero_beams)
        self.wait_for_log("zero beams", mark)
        mark = self.log_mark()
        self.send(wrong_length)
        self.wait_for_log("imply", mark)
        self.send(lambda n: rplidar_scan(DOCK_ONLY, n=n))
        self.wait_for_code(1)
        # Whatever came between (the timeout is 1.5 s, the bad scans ~1 s), it was the old code.
        self.assertEqual(set(self.codes_since(start)), {1})
        values = self.wait_for_diagnostics(lambda s, v: int(v.get("scans rejected", "0")) >= 2)
        self.assertIn(values["last rejection"].split(" ")[0], ("scan", "none"))
        # Only unusable scans for longer than scan_timeout: as silent as no scans at all.
        self.send(zero_beams)
        self.wait_for_code(UNKNOWN)
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)

    def test_5_silence(self):
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)
        mark = self.log_mark()     # test_4 logged "no usable scan" too: only this silence's counts
        self.send(None)
        self.wait_for_code(UNKNOWN)
        self.wait_for_log("no usable scan", mark)
        values = self.wait_for_diagnostics(lambda s, v: s.level == DiagnosticStatus.ERROR)
        self.assertEqual(values["silent"], "True")
        self.send(lambda n: rplidar_scan(UNDOCK_ONLY, n=n))
        self.wait_for_code(2)
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)
        values = self.wait_for_diagnostics(lambda s, v: s.level == DiagnosticStatus.OK)
        self.assertEqual(values["silent"], "False")
        self.assertGreater(float(values["scan rate (Hz)"]), 0.0)

    def test_6_missing_transform(self):
        # Scans of a frame tf does not know: ignored with a warning, 7 after scan_timeout.
        def unknown_frame(n):
            scan = rplidar_scan(n=n)
            scan.header.frame_id = "laser_nowhere"
            return scan
        mark = self.log_mark()
        self.send(unknown_frame)
        self.wait_for_code(UNKNOWN)
        self.wait_for_log("no transform base_link -> laser_nowhere", mark)
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)

    def test_9_unknown_rear_sector(self):
        # Backing out towards someone the lidar reads as NaN over 40 degrees behind the robot
        # (base_link direction pi; the lidar is turned round, so its beams near angle 0): not
        # clear but both zones, with the reason logged and in /diagnostics.
        def rear_nan(n):
            scan = rplidar_scan(n=n)
            scan.ranges = [NAN if abs(wrap_angle(scan.angle_min + j * scan.angle_increment + MOUNT_YAW
                                                 - math.pi)) <= math.radians(20.0) else r
                           for j, r in enumerate(scan.ranges)]
            return scan
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)
        mark = self.log_mark()
        self.send(rear_nan)
        self.wait_for_code(UNKNOWN)
        self.wait_for_log("unknown sector", mark)
        values = self.wait_for_diagnostics(
            lambda s, v: s.level == DiagnosticStatus.WARN and "unknown sector" in s.message
            and v.get("unknown sector", "none") != "none")
        self.assertIn("every zone treated as blocked", values["unknown sector"])
        self.assertGreater(int(values["scans with an unknown sector"]), 0)
        # Readings back: clear again, and the diagnostics say so.
        self.send(lambda n: rplidar_scan(n=n))
        self.wait_for_code(0)
        self.wait_for_diagnostics(lambda s, v: s.level == DiagnosticStatus.OK
                                  and v.get("unknown sector") == "none")

    def test_7_wrong_parameter_stops_the_node(self):
        executable = roslib.packages.find_node("leela_docking", "lidarSubscriber")[0]
        for i, (arg, name) in enumerate((("_aD:=-0.1", "/bad_lidar_0/aD"),
                                         ("_c_U:=0.4", "/bad_lidar_1/c_U"))):
            proc = subprocess.run([executable, f"__name:=bad_lidar_{i}", arg], stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, timeout=60)
            output = proc.stdout.decode(errors="replace")
            self.assertEqual(proc.returncode, 1, output)
            self.assertIn(f"parameter '{name}'", output)


if __name__ == "__main__":
    rospy.init_node("test_lidar_safety")
    rostest.rosrun("leela_docking", "lidar_safety", LidarSafetyTest, sys.argv)
