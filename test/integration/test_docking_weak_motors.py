#!/usr/bin/env python3
"""rostest node (docking_weak_motors.test): docking goals from a wide start and from a start
facing away (a search first) on motors with a 3 cm/s deadband per wheel, straight to the action
with no move_base leg. Each must dock with the wide starts' precision."""
import sys

import rospy

from scenario import run_scenarios
from test_docking_wide import WideDocking


class WeakMotorDocking(WideDocking):

    def test_a_the_simulator_runs_the_weak_motors(self):
        self.assertEqual(rospy.get_param("/leela_simulator/motor/deadband"), 0.03)

    def test_dock_from_a_wide_start(self):
        # 1.2 m out, 50 deg off the normal: with a 2 cm/s deadband the old core lost the markers on
        # its curve and its 0.15 rad/s re-acquire turn never moved the wheels.
        self.start_facing_station(1.2, 50.0, 20.0)
        self.dock_and_check()

    def test_dock_after_a_search_facing_away(self):
        self.start_facing_station(0.9, 20.0, 180.0)
        self.dock_and_check()

    # The wide test's other starts are that file's business.
    test_dock_from_beside_the_normal = None
    test_dock_from_close_to_the_face_off_the_normal = None


if __name__ == "__main__":
    run_scenarios("test_docking_weak_motors", "docking_weak_motors", WeakMotorDocking, sys.argv)
