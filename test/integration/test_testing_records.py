#!/usr/bin/env python3
"""rostest node (testing_records.test): leela_docking_testing in the ROS simulation appends one
valid bench/verify record per cycle, and on a docked cycle the alignment at contact measured on
the ground truth and on the docking core's station estimate (what the robot's records carry)
agree within a few millimetres: a cross-check of the estimate path the robot will use."""
import os
import sys
import time
import unittest

import rospy
import rostest

from leela_docking.core.geometry import Pose2D
from leela_docking.ros.params import default_stations_file, load_robot_geometry_param
from leela_docking.core.station import StationDatabase
from leela_docking.cycles.records import read_records

DOCKED = 2                 # docked cycles to check
MOST = 4                   # cycles to wait for at most
WALL_LIMIT = 240.0         # s: a cycle takes about 10 s of wall time at real_time_factor 4
# Estimate against ground truth at contact: the fake camera's per-run mount error (2 mm, 0.5 deg
# sigma) and the marker noise are what separates them. Yaw: at contact the markers are ~0.25 m
# away, 1.75 deg of rotation noise per marker and frame (config/simulation.yaml), ~1 deg fused
# over three, ~0.5 deg after the tracker's smoothing (0.4): 2 deg is four sigmas (1.15 deg seen).
LATERAL_MM = 5.0
# Longitudinal: the last ~0.15 m to the face are driven on the odometry-carried estimate (the
# markers are too near to be seen), whose slip is 2 % of the distance (sigma, simulation.yaml):
# 3 mm there, and the wheels' gain errors add to it; 12 mm is four sigmas (5.3 mm seen).
LONGITUDINAL_MM = 12.0
YAW_DEG = 2.0


class TestingRecords(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.path = rospy.get_param("~records")
        cls.station = StationDatabase.from_yaml_file(
            rospy.get_param("/leela_docking_testing/stations_file", "") or default_stations_file()).get(
            rospy.get_param("/leela_docking_testing/station"))
        cls.connector_x = load_robot_geometry_param().connector_x   # the URDF (robot_description)
        cls.charge_time = rospy.get_param("/leela_docking_testing/charge_time")
        cls.records = []
        deadline = time.monotonic() + WALL_LIMIT
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if os.path.exists(cls.path) and os.path.getsize(cls.path) > 0:
                cls.records = read_records(cls.path)    # every line checked (RecordError names it)
                if sum(r["success"] for r in cls.records) >= DOCKED or len(cls.records) >= MOST:
                    break
            time.sleep(0.5)

    def test_each_cycle_is_a_valid_record_of_the_ros_simulation(self):
        self.assertTrue(self.records, f"no record in {self.path} after {WALL_LIMIT:g} s")
        ids = [r["run_id"] for r in self.records]
        self.assertEqual(len(set(ids)), len(ids))
        for n, r in enumerate(self.records, start=1):
            self.assertTrue(r["run_id"].startswith("ros-") and r["run_id"].endswith(f"-{n:05d}"), r["run_id"])
            self.assertEqual((r["source"], r["suite"], r["group"]), ("ros", "thesis", "station1_B"))
            self.assertEqual(r["alignment_source"], "ground_truth")
            self.assertEqual(r["config"]["start"], [1.6, 0.4, 0.0])
            self.assertEqual(r["config"]["docking"], {"guidance": "graceful"})   # the core's default
            far = Pose2D(1.6, 0.4, 0.0).relative_to(self.station.pose)
            for a, b in zip(r["start_station_frame"], far):
                self.assertAlmostEqual(a, b, places=3)
            self.assertGreater(r["wall_time_s"], 0.0)

    def test_a_docked_cycle_measures_the_same_alignment_on_the_estimate_and_the_ground_truth(self):
        docked = [r for r in self.records if r["success"]]
        failed = [f"{r['run_id']}: {r['failure']} {r['message']}" for r in self.records if not r["success"]]
        self.assertGreaterEqual(len(docked), DOCKED, f"docked {len(docked)} of {len(self.records)}: {failed}")
        mating_x = self.station.mating_pose(self.connector_x).x
        for r in docked:
            truth, estimate = r["alignment"]["ground_truth"], r["alignment"]["station_estimate"]
            self.assertIsNotNone(estimate, f"{r['run_id']}: no station estimate at contact")
            rospy.loginfo("%s: ground truth %s, station estimate %s", r["run_id"], truth, estimate)
            self.assertEqual(truth["lateral_mm"], r["lateral_mm"])
            self.assertLess(abs(truth["lateral_mm"] - estimate["lateral_mm"]), LATERAL_MM, r["alignment"])
            self.assertLess(abs(truth["longitudinal_mm"] - estimate["longitudinal_mm"]), LONGITUDINAL_MM,
                            r["alignment"])
            self.assertLess(abs(truth["yaw_deg"] - estimate["yaw_deg"]), YAW_DEG, r["alignment"])
            self.assertLess(abs(r["lateral_mm"]), 1000.0 * self.station.contact_lateral_tolerance)
            self.assertEqual((r["result"], r["result_name"], r["undock_result"]), (0, "SUCCESS", 0))
            self.assertGreater(r["dock_time_s"], 1.0)
            self.assertGreater(r["sim_time_s"], r["dock_time_s"] + self.charge_time)
            self.assertGreater(r["charge"]["charge_current_a"], 0.0)
            # The dock goal's path in the station frame, from move_base's stop to the mating point.
            self.assertGreater(len(r["path"]), 10)
            start, end = r["path"][0], r["path"][-1]
            self.assertAlmostEqual(start[0], self.station.approach_distance, delta=0.15)
            self.assertAlmostEqual(end[0], mating_x, delta=0.02)
            self.assertLess(abs(end[1]), 0.03)


if __name__ == "__main__":
    rospy.init_node("test_testing_records")
    rostest.rosrun("leela_docking", "testing_records", TestingRecords, sys.argv)
