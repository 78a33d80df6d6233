#!/usr/bin/env python3
"""rostest node (docking_wide.test): docking goals from starts beyond the thesis' funnel, sent
straight to the action with no move_base leg, as they were tried from outside (all failed
with the thesis' behaviour). Each must dock with the precision of the approach-point dock and
leave the mux released."""
import math
import sys

from actionlib_msgs.msg import GoalStatus

from scenario import Scenario, run_scenarios
from leela_docking.core.errors import DockingCommand, DockingResult, DockingState
from leela_docking.core.geometry import Pose2D

DOCK_TIMEOUT = 200.0      # sim s: blind legs, a re-acquire turn and up to two retries, with a margin
LATERAL_LIMIT = 0.010     # m at contact (p99 <= 10 mm over the wide suite)
YAW_LIMIT = math.radians(2.0)   # at contact (the wide suite's p99 is 1.5 deg; one run gets a margin)


class WideDocking(Scenario):

    def start_facing_station(self, distance: float, bearing_deg: float, heading_off_deg: float = 0.0) -> None:
        """Teleport ``distance`` m from the station origin, ``bearing_deg`` off the normal, facing the
        station origin turned by ``heading_off_deg``."""
        w = self.world
        b = math.radians(bearing_deg)
        x, y = distance * math.cos(b), distance * math.sin(b)
        yaw = math.atan2(-y, -x) + math.radians(heading_off_deg)
        self.start_at(w.station.pose.compose(Pose2D(x, y, yaw)))

    def dock_and_check(self) -> None:
        w = self.world
        self.run_goal(DockingCommand.DOCK, DOCK_TIMEOUT, GoalStatus.SUCCEEDED, DockingResult.SUCCESS)
        states = w.feedback_states()
        self.assertIn(DockingState.DOCKING_STATION, states)
        self.assertIn(DockingState.MATING, states)
        self.assert_docked()
        a = w.alignment()
        self.assertLess(abs(a.lateral_m), LATERAL_LIMIT, f"lateral offset at contact: {a}")
        self.assertLess(abs(a.yaw_error_rad), YAW_LIMIT, f"yaw error at contact: {a}")
        self.assert_still()
        self.assert_mux_released()

    def test_dock_from_a_wide_start(self):
        # 1.2 m out, 50 deg off the normal, heading 20 deg off the station: 2a turned toward its
        # target point here and lost the markers.
        self.start_facing_station(1.2, 50.0, 20.0)
        self.dock_and_check()

    def test_dock_from_beside_the_normal(self):
        # 0.8 m out and 0.4 m to the right of the normal, facing the station.
        self.start_facing_station(math.hypot(0.8, 0.4), -math.degrees(math.atan2(0.4, 0.8)))
        self.dock_and_check()

    def test_dock_from_close_to_the_face_off_the_normal(self):
        # 0.45 m from the station origin, 55 deg off the normal (0.26 m from the face, 0.37 m to its
        # left): 2a drove straight in from here and arrived misaligned (MATING_TIMEOUT).
        self.start_facing_station(0.45, 55.0)
        self.dock_and_check()


if __name__ == "__main__":
    run_scenarios("test_docking_wide", "docking_wide", WideDocking, sys.argv)
