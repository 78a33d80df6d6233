#!/usr/bin/env python3
"""rostest node (session_equivalence.test): the node's DockingSession and a fresh one given the
same inputs compute the same commands. Docks from the approach point and undocks, then replays
leela_docking_core's session_log into a DockingSession made from the node's own parameters."""
import sys

import rospy
from actionlib_msgs.msg import GoalStatus

from scenario import Scenario, run_scenarios
from leela_docking.core.errors import DockingCommand, DockingResult
from leela_docking.ros.params import default_stations_file
from leela_docking.core.session import DockingSession, read_core_params
from leela_docking.core.session_log import read_log, replay
from leela_docking.core.station import StationDatabase

CORE = "/leela_docking_core"


class SessionEquivalence(Scenario):

    def test_replayed_session_commands_what_the_node_commanded(self):
        w = self.world
        self.start_at(w.approach_pose())
        self.run_goal(DockingCommand.DOCK, 150.0, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        self.run_goal(DockingCommand.UNDOCK, 60.0, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        params = rospy.get_param(CORE)
        path = params["session_log"]
        with open(path) as f:
            calls = read_log(f)
        node, session_params, machine_params = read_core_params(params, CORE + "/")
        stations = StationDatabase.from_yaml_file(node.stations_file or default_stations_file())
        fresh = DockingSession(machine_params, session_params, stations.get(node.station), stations)
        compared, mismatches = replay(calls, fresh)
        steps = [c for c in calls if c["call"] == "step"]
        moving = [c for c in steps if any(abs(v) > 1e-6 for v in c["out"]["command"])]
        kinds = {c["call"] for c in calls}
        self.assertGreater(compared, 100, "too few control periods logged")
        self.assertGreater(len(moving), 50, "the logged goal never drove")
        self.assertTrue({"on_odometry", "on_markers", "on_obstacle", "on_endstop", "start", "step"} <= kinds,
                        f"inputs missing from the log: {sorted(kinds)}")
        self.assertEqual([c["out"]["result"] for c in steps if c["out"]["result"] is not None],
                         [int(DockingResult.SUCCESS)] * 2)
        self.assertEqual(mismatches, [], f"{len(mismatches)} of {compared} outputs differ, first: "
                                         f"{mismatches[:1]}")


if __name__ == "__main__":
    run_scenarios("test_session_equivalence", "session_equivalence", SessionEquivalence, sys.argv)
