#!/usr/bin/env python3
"""rostest node (docking_station_moved.test): a dock to a station that stands 11 cm off
its stations file pose (slid along its wall). The robot starts on the file's normal; it docks on the markers with
the usual precision, docking_station_observed puts the station where it really stands, the
result's message and the core's diagnostics say that it moved, and lidarSafety masks it where the
markers put it."""
import math
import sys
import threading

import rospy
from actionlib_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray

from scenario import Recorder, Scenario, run_scenarios
from leela_docking.core.errors import DockingCommand, DockingResult
from leela_docking.core.geometry import Pose2D
from leela_docking.msg import DockingStationObserved
from leela_docking.ros.params import default_stations_file
from leela_docking.core.station import StationDatabase

DOCK_TIMEOUT = 150.0       # sim s
LATERAL_LIMIT = 0.010      # m at contact, as the other ROS-graph docks
OBSERVED_TOLERANCE = 0.02  # m: the markers' (and the simulation's perfect localisation's) view of
                           #   the station against where it stands: camera noise at 0.3-1 m
ANGLE_TOLERANCE = math.radians(1.5)


class StationMoved(Scenario):

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.file_station = StationDatabase.from_yaml_file(default_stations_file()).get("room301")
        cls.observed = Recorder("docking_station_observed", DockingStationObserved, lambda m: m)
        cls.diagnostics = {}
        cls.diagnostics_lock = threading.Lock()
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics, queue_size=20)

    @classmethod
    def on_diagnostics(cls, msg):
        with cls.diagnostics_lock:
            for status in msg.status:
                cls.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def diagnostic(self, name_part: str, key: str) -> str:
        with self.diagnostics_lock:
            for name, values in self.diagnostics.items():
                if name_part in name and key in values:
                    return values[key]
        return ""

    def test_dock_to_a_moved_station(self):
        w = self.world
        true_station = w.station                       # from the world's file (the test's param)
        self.assertGreater(true_station.pose.distance_to(self.file_station.pose.x, self.file_station.pose.y), 0.1)
        # 0.9 m out on the normal of the station as the file has it, facing it: where move_base
        # would leave the robot.
        self.start_at(self.file_station.pose.compose(Pose2D(0.9, 0.0, math.pi)))
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.assert_docked()
        a = w.alignment()
        self.assertLess(abs(a.lateral_m), LATERAL_LIMIT, f"lateral offset at contact: {a}")
        message = w.client.get_result().message
        self.assertIn("room301 seen", message)
        self.assertIn("from its stations file pose", message)
        # Where the markers put it: where it stands (the simulation localises perfectly).
        seen = [m for _, m in self.observed.since()]
        self.assertGreater(len(seen), 10, "docking_station_observed was not published during the goal")
        last = seen[-1]
        self.assertEqual(last.station, "room301")
        self.assertTrue(last.moved)
        self.assertLess(math.hypot(last.pose.x - true_station.pose.x, last.pose.y - true_station.pose.y),
                        OBSERVED_TOLERANCE, f"observed at {last.pose}, the station stands at {true_station.pose}")
        self.assertLess(abs(last.pose.theta - true_station.pose.yaw), ANGLE_TOLERANCE)
        self.assertAlmostEqual(last.offset_distance, 0.11, delta=OBSERVED_TOLERANCE)
        # Diagnostics (at 1 Hz): the core names the offset, lidarSafety masks where the markers say.
        self.assertTrue(w.delivered(lambda: "moved" in self.diagnostic(
            "Docking core", "station off its stations file pose"), timeout=10.0),
            self.diagnostic("Docking core", "station off its stations file pose"))
        self.assertTrue(w.delivered(lambda: "markers put it" in self.diagnostic(
            "lidar safety", "masked station at"), timeout=10.0),
            self.diagnostic("lidar safety", "masked station at"))
        self.assert_mux_released()


if __name__ == "__main__":
    run_scenarios("test_docking_station_moved", "docking_station_moved", StationMoved, sys.argv)
